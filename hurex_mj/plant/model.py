"""Build the compiled MuJoCo model of the knee from the MJCF in ``assets/`` and TwinParams.

The MJCF files hold the structure and nominal values; this module writes the
parametrised values (masses, inertias, lengths, friction, limits, pulley radius,
gravity, timestep) into them with ``dm_control.mjcf`` and compiles. Nothing here
installs callbacks: a model compiles with none installed (MuJoCo issue #1014), which
:func:`no_callbacks` guarantees for the block that compiles.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from typing import Callable, Iterator

import mujoco
import numpy as np
from dm_control import mjcf

from hurex_mj.core.resources import asset_path
from hurex_mj.physics.params import TwinParams
from hurex_mj.plant.layout import (
    ACT_AIR_IN,
    ACT_AIR_OUT,
    ACT_HYSTERESIS,
    ACT_PRESSURE,
    HEADER_SIZE,
    NUMERIC_NAME,
    USERDATA_SIZE,
)

#: Radius of the thin-rod model used for the inertia about the shank's long axis, m.
_LIMB_RADIUS_M = 0.05


def _rod_inertia(mass: float, length: float) -> list[float]:
    """Diagonal inertia about the centre of a uniform rod along z, kg m^2.

    I_xx = I_yy = m L^2 / 12 (so J = m L^2/3 about the end, paper eq 2);
    I_zz of a cylinder of radius 0.05 m, small and only there to keep the inertia valid.
    """
    transverse = mass * length ** 2 / 12.0
    axial = 0.5 * mass * _LIMB_RADIUS_M ** 2
    return [transverse, transverse, axial]


def build_mjcf(params: TwinParams, scene: bool = True, parameter_words: int = HEADER_SIZE,
               hysteresis_states: int = 0) -> mjcf.RootElement:
    """The MJCF tree of the knee (with floor, light and cameras if `scene`) for `params`.

    It carries room for the callbacks' parameter vector (a custom numeric of
    `parameter_words` words, filled after compiling) and their per-data step bookkeeping
    (``nuserdata``), see :mod:`hurex_mj.plant.layout`. `hysteresis_states` extra ``act``
    elements per PMA hold the physical muscle's hysteresis (before the pressure, which
    stays last).
    """
    path = asset_path("hurex_knee", "scene.xml" if scene else "hurex_knee.xml")
    root = mjcf.from_path(str(path))
    root.size.nuserdata = USERDATA_SIZE
    root.custom.add("numeric", name=NUMERIC_NAME, size=parameter_words)
    root.option.timestep = params.timestep
    root.option.gravity = [0.0, 0.0, -params.gravity]

    thigh = root.find("body", "thigh")
    thigh.inertial.pos = [0.0, 0.0, -params.thigh_length / 2.0]
    thigh.inertial.mass = params.thigh_mass
    thigh.inertial.diaginertia = _rod_inertia(params.thigh_mass, params.thigh_length)

    shank = root.find("body", "shank")
    shank.pos = [0.0, 0.0, -params.thigh_length]
    shank.inertial.pos = [0.0, 0.0, -params.shank_length / 2.0]
    shank.inertial.mass = params.shank_mass
    shank.inertial.diaginertia = _rod_inertia(params.shank_mass, params.shank_length)

    knee = root.find("joint", "knee")
    knee.damping = params.knee_friction
    knee.range = [-params.knee_limit, params.knee_limit]

    if hysteresis_states:
        for name in ("flexor_pma", "extensor_pma"):
            root.find("actuator", name).actdim = 3 + hysteresis_states
    root.find("tendon", "flexor_cable").joint[0].coef = -params.pulley_radius
    root.find("tendon", "extensor_cable").joint[0].coef = params.pulley_radius
    root.find("geom", "pulley_disc").size = [params.pulley_radius, 0.012]
    _scale_visuals(root, params)
    return root


def _scale_visuals(root: mjcf.RootElement, params: TwinParams) -> None:
    """Keep the limb visuals matching the parametrised lengths (no effect on dynamics)."""
    root.find("geom", "thigh_cuff").fromto = [0, 0, -0.02, 0, 0, -(params.thigh_length - 0.02)]
    shank_len = params.shank_length
    root.find("geom", "shank_cuff").fromto = [0, 0, -0.03, 0, 0, -(shank_len - 0.05)]
    root.find("geom", "shank_frame").pos = [0, 0.07, -shank_len / 2.0 + 0.025]
    root.find("geom", "foot").pos = [0.05, 0, -(shank_len - 0.02)]


@dataclass(frozen=True)
class KneeIndices:
    """Addresses into mjModel/mjData of the named elements, resolved once after compiling."""

    hip_qpos: int
    knee_qpos: int
    hip_dof: int
    knee_dof: int
    pma_actuators: tuple[int, int]
    pma_act_adr: tuple[int, int]
    #: ``act`` index of each PMA's pressure (Pa abs, its last element), air in and air out (kg).
    pma_pressure: tuple[int, int]
    pma_air_in: tuple[int, int]
    pma_air_out: tuple[int, int]
    hip_actuator: int
    knee_mass_diag: int
    hip_mass_diag: int
    hip_knee_mass: int
    #: ``act`` indices of each PMA's hysteresis states (empty with the eq 10 muscle).
    pma_hysteresis: tuple[tuple[int, ...], tuple[int, ...]] = ((), ())


def resolve_indices(model: mujoco.MjModel) -> KneeIndices:
    """Look up every address the twin uses by name (never hard-coded)."""
    def jid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)

    def aid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)

    hip, knee = jid("hip"), jid("knee")
    hip_dof, knee_dof = int(model.jnt_dofadr[hip]), int(model.jnt_dofadr[knee])
    if knee_dof != hip_dof + 1:
        raise RuntimeError("expected the knee dof to follow the hip dof in the kinematic chain")
    pmas = (aid("flexor_pma"), aid("extensor_pma"))
    act_adr = (int(model.actuator_actadr[pmas[0]]), int(model.actuator_actadr[pmas[1]]))
    act_num = int(model.actuator_actnum[pmas[0]])
    hysteresis = tuple(tuple(range(a + ACT_HYSTERESIS, a + act_num - 1)) for a in act_adr)
    # Sparse lower-triangular M (MuJoCo 4: d.M, CSR by rows M_rowadr / M_rownnz / M_colind).
    row = int(model.M_rowadr[knee_dof])
    cols = list(model.M_colind[row: row + model.M_rownnz[knee_dof]])
    hip_row = int(model.M_rowadr[hip_dof])
    hip_cols = list(model.M_colind[hip_row: hip_row + model.M_rownnz[hip_dof]])
    return KneeIndices(
        hip_qpos=int(model.jnt_qposadr[hip]), knee_qpos=int(model.jnt_qposadr[knee]),
        hip_dof=hip_dof, knee_dof=knee_dof, pma_actuators=pmas,
        pma_act_adr=act_adr, pma_pressure=tuple(a + act_num - 1 for a in act_adr), pma_hysteresis=hysteresis,
        pma_air_in=tuple(a + ACT_AIR_IN for a in act_adr), pma_air_out=tuple(a + ACT_AIR_OUT for a in act_adr),
        hip_actuator=aid("hip_drive"),
        knee_mass_diag=row + cols.index(knee_dof), hip_mass_diag=hip_row + hip_cols.index(hip_dof),
        hip_knee_mass=row + cols.index(hip_dof))


def installed_callbacks() -> dict[str, Callable | None]:
    """The four MuJoCo callbacks the twin uses, as installed now (process-wide)."""
    return {"dyn": mujoco.get_mjcb_act_dyn(), "gain": mujoco.get_mjcb_act_gain(),
            "bias": mujoco.get_mjcb_act_bias(), "control": mujoco.get_mjcb_control()}


_ACCESSORS = (("dyn", mujoco.get_mjcb_act_dyn, mujoco.set_mjcb_act_dyn),
              ("gain", mujoco.get_mjcb_act_gain, mujoco.set_mjcb_act_gain),
              ("bias", mujoco.get_mjcb_act_bias, mujoco.set_mjcb_act_bias),
              ("control", mujoco.get_mjcb_control, mujoco.set_mjcb_control))


def install_callbacks(callbacks: dict[str, Callable | None]) -> None:
    """Install (None: remove) the four MuJoCo callbacks the twin uses (a callback already
    in place is left as it is: setting one costs a microsecond)."""
    for key, get, put in _ACCESSORS:
        value = callbacks[key]
        if get() is not value:
            put(value)


@contextlib.contextmanager
def no_callbacks() -> Iterator[None]:
    """No MuJoCo callback during the block, the installed ones back after it: compiling a
    model while a Python callback is installed fails (MuJoCo #1014), e.g. building a twin
    inside another twin's ``with twin.callbacks():``."""
    saved = installed_callbacks()
    install_callbacks(dict.fromkeys(saved))
    try:
        yield
    finally:
        install_callbacks(saved)


def compile_model(params: TwinParams, scene: bool = True) -> tuple[mujoco.MjModel, mjcf.RootElement]:
    """Compile the knee for `params`. Returns the mjModel and the MJCF tree it came from."""
    root = build_mjcf(params, scene=scene)
    with no_callbacks():
        model = mujoco.MjModel.from_xml_string(root.to_xml_string(), assets=root.get_assets())
    return model, root


def mass_matrix(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Dense joint-space inertia matrix, kg m^2 (after mj_forward or mj_step1)."""
    dense = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, dense)
    return dense


__all__ = ["build_mjcf", "compile_model", "no_callbacks", "installed_callbacks", "install_callbacks", "resolve_indices", "KneeIndices", "mass_matrix", "ACT_AIR_IN",
           "ACT_AIR_OUT", "ACT_PRESSURE"]
