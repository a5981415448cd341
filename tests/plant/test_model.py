"""The compiled MuJoCo model reproduces eqs 1-6 and 14 (read back from mjModel / mjData).

J, B and G are taken from what MuJoCo computes (mass matrix, dof damping, bias force),
and compared with the closed forms of the paper written here: J = m L^2/3, B = 10,
#: The physics must not depend on the callback backend: every test runs on both.
pytestmark = pytest.mark.usefixtures("twin_backend")


G = L m g/2.
"""

import math

import mujoco
import numpy as np
import pytest

from hurex_mj.physics.params import TwinParams
from hurex_mj.plant.model import compile_model, mass_matrix


def _ids(model):
    hip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "hip")
    knee = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "knee")
    return hip, knee


VARIANTS = [
    ({}, 4.0, 0.45, 10.0, 9.81),
    ({"shank_mass": 6.0, "shank_length": 0.5}, 6.0, 0.5, 10.0, 9.81),
    ({"shank_mass": 2.5, "shank_length": 0.38, "knee_friction": 4.0, "thigh_length": 0.5}, 2.5, 0.38, 4.0, 9.81),
]


@pytest.fixture(scope="module", params=range(len(VARIANTS)), ids=["nominal", "m6_L0.5", "m2.5_L0.38_B4"])
def compiled(request, clean_callbacks_module):
    overrides, m, length, b, g = VARIANTS[request.param]
    model, _ = compile_model(TwinParams(**overrides))
    return model, m, length, b, g


@pytest.fixture(scope="module")
def clean_callbacks_module():
    for setter in (mujoco.set_mjcb_act_dyn, mujoco.set_mjcb_act_gain, mujoco.set_mjcb_act_bias,
                   mujoco.set_mjcb_control):
        setter(None)
    yield


def test_inertia_J_from_mass_matrix(compiled):
    model, m, length, _, _ = compiled
    data = mujoco.MjData(model)
    hip, knee = _ids(model)
    for qh, qk in [(0.0, 0.0), (0.4, -0.7), (-0.3, 1.2)]:
        data.qpos[model.jnt_qposadr[hip]] = qh
        data.qpos[model.jnt_qposadr[knee]] = qk
        mujoco.mj_forward(model, data)
        dense = np.zeros((model.nv, model.nv))
        # MuJoCo 4.0 signature: mj_fullM(m, d, dst) (3.x took (m, dst, d.M))
        mujoco.mj_fullM(model, data, dense)
        kd = model.jnt_dofadr[knee]
        assert dense[kd, kd] == pytest.approx(m * length**2 / 3.0, rel=1e-9)


def test_mass_matrix_helper(compiled):
    """hurex_mj.plant.model.mass_matrix gives the dense M whose knee entry is J = m L^2/3 (eq 2)."""
    model, m, length, _, _ = compiled
    data = mujoco.MjData(model)
    _, knee = _ids(model)
    mujoco.mj_forward(model, data)
    dense = mass_matrix(model, data)
    kd = model.jnt_dofadr[knee]
    assert dense.shape == (model.nv, model.nv)
    assert dense[kd, kd] == pytest.approx(m * length**2 / 3.0, rel=1e-9)


def test_friction_B_from_dof_damping(compiled):
    model, _, _, b, _ = compiled
    _, knee = _ids(model)
    assert model.dof_damping[model.jnt_dofadr[knee]] == pytest.approx(b, rel=1e-12)


def test_gravity_G_from_bias_force(compiled):
    model, m, length, _, g = compiled
    data = mujoco.MjData(model)
    hip, knee = _ids(model)
    kd = model.jnt_dofadr[knee]
    G = 0.5 * length * m * g
    # theta_k + theta_h = pi/2: the shank horizontal, full gravity torque G
    for qh in (0.0, 0.5, -0.3):
        data.qpos[model.jnt_qposadr[hip]] = qh
        data.qpos[model.jnt_qposadr[knee]] = math.pi / 2 - qh
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        assert data.qfrc_bias[kd] == pytest.approx(G, rel=1e-9)
    # and the sign/shape of eq 1's G sin(theta_k + theta_h) elsewhere
    for qh, qk in [(0.2, 0.4), (0.0, -0.9), (-0.6, 0.1)]:
        data.qpos[model.jnt_qposadr[hip]] = qh
        data.qpos[model.jnt_qposadr[knee]] = qk
        mujoco.mj_forward(model, data)
        assert data.qfrc_bias[kd] == pytest.approx(G * math.sin(qh + qk), rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("thigh", [0.42, 0.5])
def test_thigh_length_places_the_knee(thigh):
    """Not in eq 1, but it sets the hip-knee coupling m c l_t; the thigh hangs along -z."""
    model, _ = compile_model(TwinParams(thigh_length=thigh))
    shank = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "shank")
    np.testing.assert_allclose(model.body_pos[shank], [0.0, 0.0, -thigh], atol=1e-12)


@pytest.mark.parametrize("radius", [0.02, 0.03])
def test_tendon_moment_arm_and_signs(radius, clean_callbacks):
    """Cable lengths have slope -r (flexor) and +r (extensor) in theta_k, so contraction follows
    eq 14; a pull (tension F > 0, i.e. actuator force -F) of the flexor gives +r F at the knee
    (eq 5: tau = (F0 - F1) r)."""
    model, _ = compile_model(TwinParams(pulley_radius=radius, knee_limit=1.2))
    data = mujoco.MjData(model)
    hip, knee = _ids(model)
    kq, kd = model.jnt_qposadr[knee], model.jnt_dofadr[knee]
    flex = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, "flexor_cable")
    ext = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, "extensor_cable")
    lengths = []
    for q in (-0.5, 0.5):
        data.qpos[kq] = q
        mujoco.mj_forward(model, data)
        lengths.append((data.ten_length[flex], data.ten_length[ext]))
    lengths = np.array(lengths)
    assert (lengths[1, 0] - lengths[0, 0]) / 1.0 == pytest.approx(-radius, rel=1e-12)
    assert (lengths[1, 1] - lengths[0, 1]) / 1.0 == pytest.approx(radius, rel=1e-12)
    # Generalised force of a known cable tension. No callbacks are installed, so a user
    # actuator has gain 1 and bias 0: its force is its last act element (clamped to [-1e5, 0]).
    a_flex = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "flexor_pma")
    a_ext = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "extensor_pma")
    tension0, tension1 = 1000.0, 250.0
    data.qpos[kq] = 0.1
    data.act[model.actuator_actadr[a_flex] + model.actuator_actnum[a_flex] - 1] = -tension0
    data.act[model.actuator_actadr[a_ext] + model.actuator_actnum[a_ext] - 1] = -tension1
    mujoco.mj_forward(model, data)
    assert data.actuator_force[a_flex] == pytest.approx(-tension0)
    assert data.qfrc_actuator[kd] == pytest.approx((tension0 - tension1) * radius, rel=1e-12)
    assert data.qfrc_actuator[model.jnt_dofadr[hip]] == pytest.approx(0.0, abs=1e-12)
    # A cable cannot push: a positive actuator force is clamped to 0.
    data.act[model.actuator_actadr[a_flex] + 2] = +500.0
    data.act[model.actuator_actadr[a_ext] + 2] = 0.0
    mujoco.mj_forward(model, data)
    assert data.actuator_force[a_flex] == 0.0


def test_compiler_angle_radian():
    model, _ = compile_model(TwinParams())
    _, knee = _ids(model)
    # with degrees, "1.5" would compile to 0.0262 rad
    np.testing.assert_allclose(model.jnt_range[knee], [-1.5, 1.5], rtol=1e-12)
    assert model.jnt_limited[knee] == 1
    model2, _ = compile_model(TwinParams(knee_limit=1.2))
    np.testing.assert_allclose(model2.jnt_range[knee], [-1.2, 1.2], rtol=1e-12)


def test_pma_actuators_are_user_with_three_states_and_pull_only():
    model, _ = compile_model(TwinParams())
    for name in ("flexor_pma", "extensor_pma"):
        a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        assert model.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_USER
        assert model.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_USER
        assert model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_USER
        assert model.actuator_actnum[a] == 3
        assert model.actuator_forcelimited[a]
        assert model.actuator_forcerange[a][1] == 0.0 and model.actuator_forcerange[a][0] < -6000.0


def test_timestep_and_gravity_overrides():
    model, _ = compile_model(TwinParams(timestep=0.0005, gravity=9.0))
    assert model.opt.timestep == pytest.approx(0.0005)
    np.testing.assert_allclose(model.opt.gravity, [0, 0, -9.0])
