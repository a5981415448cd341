"""The twin's callbacks on the native backend: compiled functions reading the model's parameters.

:class:`NativeCallbacks` installs the compiled ``act_dyn``/``act_gain``/``act_bias`` and,
when the hip trajectory and every knee load have a compiled form, the compiled control
callback; otherwise the control callback stays the Python one (same step bookkeeping in
``mjData.userdata``, same hip drive), so user-written loads still work. It writes the
twin's parameter vector into the model (:mod:`hurex_mj.plant.layout`), so each model
carries its own constants and one compiled function serves every twin and thread.
"""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any, Callable, Sequence

import mujoco

from hurex_mj.core.fields import FieldError
from hurex_mj.physics import mckibben
from hurex_mj.physics.mckibben import McKibbenParams
from hurex_mj.physics.params import TwinParams
from hurex_mj.plant import callbacks, layout
from hurex_mj.plant.callbacks import HIP_DRIVE_BANDWIDTH, HIP_DRIVE_DAMPING_RATIO, KneeLoad, PneumaticCallbacks
from hurex_mj.plant.hip import Trajectory
from hurex_mj.plant.model import KneeIndices
from hurex_mj.plant.native import BACKENDS, call_from_python, compiled_callbacks, numba_missing
from hurex_mj.plant.valves import ValveBank


def valve_words(valves: ValveBank) -> dict[str, float] | None:
    """The valve bank's words of the parameter vector, or None when it has no compiled form."""
    if not layout.describes(valves, "areas"):
        return None
    try:
        areas, leaks, stuck = valves.native_record()
    except AttributeError:  # a wrapper around a bank without a compiled form
        return None
    return {"flexor_area": areas[0], "extensor_area": areas[1], "flexor_leak": leaks[0], "extensor_leak": leaks[1],
            "flexor_stuck": stuck[0], "extensor_stuck": stuck[1]}


def parameter_words(params: TwinParams, valves: ValveBank, hip: Trajectory, knee_loads: Sequence[KneeLoad],
                    indices: KneeIndices | None = None, force_min: float = -1.0e5,
                    muscle: McKibbenParams | None = None) -> list[float] | None:
    """The twin's parameter vector (None when the valves have no compiled form).

    Without `indices` (before compiling) the addresses are placeholders: the length is
    what the model must make room for.
    """
    valve = valve_words(valves)
    if valve is None:
        return None
    air = params.pneumatics()
    header: dict[str, float] = {
        "supply_pa": air.supply_pa, "atmosphere_pa": air.atmosphere_pa, "gamma": air.gamma,
        "gas_constant": air.gas_constant, "temperature": air.temperature, "discharge": air.discharge,
        "critical_ratio": air.critical_ratio, "choked": air.choked, "unchoked": air.unchoked,
        "contraction_at_zero_angle": air.contraction_at_zero_angle, "timestep": float(params.timestep),
        "hip_kp": HIP_DRIVE_BANDWIDTH ** 2, "hip_kv": 2.0 * HIP_DRIVE_DAMPING_RATIO * HIP_DRIVE_BANDWIDTH,
        "flexor_coef": -params.pulley_radius, "extensor_coef": params.pulley_radius, "force_min": force_min,
        "muscle": layout.MUSCLE_EQ10 if muscle is None else layout.MUSCLE_PHYSICAL,
        "pressure_offset": layout.ACT_PRESSURE if muscle is None else layout.ACT_HYSTERESIS + mckibben.ELEMENTS,
        **valve}
    if muscle is not None:
        header.update({f"mk_{f.name}": getattr(muscle, f.name) for f in dataclasses.fields(McKibbenParams)})
    addresses = ("flexor_actuator", "extensor_actuator", "flexor_actadr", "extensor_actadr", "hip_qpos",
                 "knee_qpos", "hip_dof", "knee_dof", "hip_actuator", "knee_mass_diag", "hip_mass_diag",
                 "hip_knee_mass")
    if indices is None:
        header.update(dict.fromkeys(addresses, -1.0))
    else:
        header.update({
            "flexor_actuator": indices.pma_actuators[0], "extensor_actuator": indices.pma_actuators[1],
            "flexor_actadr": indices.pma_act_adr[0], "extensor_actadr": indices.pma_act_adr[1],
            "hip_qpos": indices.hip_qpos, "knee_qpos": indices.knee_qpos, "hip_dof": indices.hip_dof,
            "knee_dof": indices.knee_dof, "hip_actuator": indices.hip_actuator,
            "knee_mass_diag": indices.knee_mass_diag, "hip_mass_diag": indices.hip_mass_diag,
            "hip_knee_mass": indices.hip_knee_mass})
    return layout.parameter_vector(header, layout.hip_record(hip), layout.load_records(knee_loads))


class NativeCallbacks(PneumaticCallbacks):
    """The compiled callbacks bound to one compiled model (see the module docstring)."""

    backend = "native"

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, params: TwinParams, indices: KneeIndices,
                 valves: ValveBank, hip: Trajectory, knee_loads: Sequence[KneeLoad] = (),
                 muscle: McKibbenParams | None = None) -> None:
        super().__init__(model, data, params, indices, valves, hip, knee_loads, muscle)
        words = parameter_words(params, valves, hip, knee_loads, indices, self._force_min, muscle)
        if words is None:
            raise ValueError(f"the valve bank {type(valves).__name__} has no compiled form; use backend='python'")
        numeric = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, layout.NUMERIC_NAME)
        adr, size = int(model.numeric_adr[numeric]), int(model.numeric_size[numeric])
        if numeric != 0 or adr != 0 or size != len(words):
            raise RuntimeError(f"the model's {layout.NUMERIC_NAME!r} numeric must be the first, with "
                               f"{len(words)} words (found id {numeric}, address {adr}, size {size})")
        model.numeric_data[:size] = words
        self.native_control = words[layout.W.native_control] == 1.0
        self._compiled = compiled = compiled_callbacks()
        self._native_set = {"dyn": compiled.dyn, "gain": compiled.gain, "bias": compiled.bias,
                            "control": compiled.control if self.native_control else self.control}

    def _own(self) -> dict[str, Any]:
        """The compiled callbacks; the Python ones (same results) while the user's own callbacks
        or a Python twin's are open, since compiled code cannot hand their models over to them."""
        if callbacks.foreign_callbacks_open():
            return super()._own()
        return self._native_set

    def _callable(self, key: str) -> Callable:
        if key == "control" and not self.native_control:
            return self.control
        pointer = self._own()[key]
        return lambda m, d, *index: call_from_python(pointer, m, d, *index)


class BackendFallbackWarning(UserWarning):
    """The native backend was asked for but this twin runs the Python callbacks (slower)."""


def choose_backend(backend: str, valves: ValveBank) -> str:
    """The backend a twin runs: `backend` ("native" or "python"), or "python" with a
    :class:`BackendFallbackWarning` when the native one cannot serve it (numba missing,
    a valve bank without a compiled form)."""
    if backend not in BACKENDS:
        raise FieldError("backend", backend, " or ".join(BACKENDS),
                         f"backend = {backend!r} is not one of {', '.join(BACKENDS)}")
    if backend == "python":
        return backend
    reason = numba_missing()
    if reason is None and valve_words(valves) is None:
        reason = f"the valve bank {type(valves).__name__} has no compiled form"
    if reason is not None:
        warnings.warn(f"backend 'native' is not available ({reason}); this twin runs the Python callbacks, "
                      "which give the same results several times slower", BackendFallbackWarning, stacklevel=3)
        return "python"
    return backend


__all__ = ["NativeCallbacks", "parameter_words", "valve_words", "choose_backend", "BackendFallbackWarning"]
