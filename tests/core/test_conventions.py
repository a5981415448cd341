"""Anatomical <-> twin angles, checked against the geometry of the twin's MuJoCo model."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from hurex_mj.core import conventions
from hurex_mj.physics.params import TwinParams
from hurex_mj.plant.model import compile_model


def test_signs_and_units():
    theta_h, theta_k = conventions.twin_angles(30.0, 45.0)
    assert theta_h == pytest.approx(-math.radians(30.0))
    assert theta_k == pytest.approx(math.radians(45.0))
    assert conventions.twin_angles(0.5, 0.25, degrees=False) == pytest.approx((-0.5, 0.25))
    assert conventions.hanging_knee(theta_h) == pytest.approx(math.radians(30.0))


def test_round_trip_and_linearity():
    hip = np.array([-10.0, 0.0, 25.0, 49.0])
    knee = np.array([0.0, 10.0, 40.0, 74.0])
    back = conventions.anatomical_angles(*conventions.twin_angles(hip, knee))
    assert np.allclose(back[0], hip) and np.allclose(back[1], knee)
    # linear with no offset, so it may be applied to Fourier coefficients
    assert conventions.hip_from_flexion(0.0) == 0.0 and conventions.knee_from_flexion(0.0) == 0.0
    assert conventions.hip_from_flexion(3.0) + conventions.hip_from_flexion(4.0) == pytest.approx(
        conventions.hip_from_flexion(7.0))


@pytest.fixture(scope="module")
def leg():
    model, _ = compile_model(TwinParams(), scene=False)
    return model, mujoco.MjData(model)


def pose(leg, hip_flexion_deg, knee_flexion_deg):
    """Hip, knee and ankle positions (world: +x anterior, +z up) and the thigh frame, for anatomical angles (deg)."""
    model, data = leg
    theta_h, theta_k = conventions.twin_angles(hip_flexion_deg, knee_flexion_deg)
    data.qpos[model.joint("hip").qposadr[0]] = theta_h
    data.qpos[model.joint("knee").qposadr[0]] = theta_k
    mujoco.mj_kinematics(model, data)
    thigh, shank = data.body("thigh"), data.body("shank")
    length = TwinParams().shank_length
    ankle = shank.xpos + shank.xmat.reshape(3, 3) @ np.array([0.0, 0.0, -length])
    return thigh.xpos.copy(), shank.xpos.copy(), ankle, thigh.xmat.reshape(3, 3).copy()


def test_model_front_is_plus_x(leg):
    """The MJCF's anterior side: the toe and the extensor PMA (knee extensors sit in front) at +x."""
    model, data = leg
    data.qpos[:] = 0.0
    mujoco.mj_kinematics(model, data)
    assert data.geom("foot").xpos[0] > data.body("shank").xpos[0]
    assert data.geom("extensor_pma_visual").xpos[0] > 0.0 > data.geom("flexor_pma_visual").xpos[0]


def test_hip_flexion_puts_the_knee_in_front_of_the_hip(leg):
    hip, knee, _, _ = pose(leg, 30.0, 0.0)
    assert knee[0] > hip[0] + 0.1
    hip, knee, _, _ = pose(leg, -10.0, 0.0)  # extension
    assert knee[0] < hip[0]


def test_knee_flexion_puts_the_ankle_behind_the_knee_line(leg):
    for hip_flexion in (0.0, 30.0, 45.0):
        hip, knee, ankle, thigh_frame = pose(leg, hip_flexion, 60.0)
        in_thigh = thigh_frame.T @ (ankle - hip)
        assert in_thigh[0] < -0.3  # behind the thigh's long axis (its local -x)
        _, _, straight, _ = pose(leg, hip_flexion, 0.0)
        assert (thigh_frame.T @ (straight - hip))[0] == pytest.approx(0.0, abs=1e-9)  # straight knee: on the line


def test_hanging_is_theta_k_plus_theta_h_zero(leg):
    for hip_flexion in (0.0, 20.0, 45.0):
        theta_h = conventions.hip_from_flexion(hip_flexion)
        knee_flexion = conventions.knee_flexion_from_twin(conventions.hanging_knee(theta_h))
        _, knee, ankle, _ = pose(leg, hip_flexion, knee_flexion)
        assert ankle[0] == pytest.approx(knee[0], abs=1e-9)  # the shank hangs vertically
        assert ankle[2] < knee[2]


def test_gait_heel_strike_pose_is_anatomical(leg):
    """At heel strike (phase 2.5 %) the mean hip is flexed ~43 deg and the knee ~13 deg:
    the ankle is in front of the hip and below the knee."""
    from hurex_mj.tasks import gait

    table = gait.load_table()
    hip, knee, ankle, _ = pose(leg, table.hip_mean[0], table.knee_mean[0])
    assert ankle[0] > hip[0] + 0.3 and knee[0] > hip[0]
    assert ankle[2] < knee[2] < hip[2]
