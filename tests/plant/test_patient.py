"""The patient knee model: closed-form torques and its effect inside the twin vs scipy."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import hurex_mj
from hurex_mj.plant.disturbances import Spasticity, TorquePulse
from hurex_mj.plant.patient import PatientKnee

#: The physics must not depend on the callback backend: every test runs on both.
pytestmark = pytest.mark.usefixtures("twin_backend")


M, L, B, GRAV = 4.0, 0.45, 10.0, 9.81
J, G = M * L**2 / 3.0, L * M * GRAV / 2.0


def test_passive_torque_by_hand():
    p = PatientKnee(stiffness=3.0, rest_angle=0.2, damping=0.5, extension_stop_torque=2.0,
                    extension_stop_scale=0.1, flexion_stop_angle=2.0, flexion_stop_torque=1.5,
                    flexion_stop_scale=0.2)
    knee, vel = 0.5, -0.4
    expected = (-3.0 * (0.5 - 0.2) - 0.5 * -0.4 + 2.0 * math.exp(-0.5 / 0.1)
                - 1.5 * math.exp((0.5 - 2.0) / 0.2))
    assert p.torque(0.0, knee, vel) == pytest.approx(expected, rel=1e-12)
    # End stops dominate near the ends: hyperextension pushes into flexion, deep flexion back.
    assert p.passive_torque(-0.2, 0.0) > 0.0
    assert p.passive_torque(2.4, 0.0) < 0.0


def test_spasticity_and_pulses_add():
    spastic = Spasticity(gain=4.0, threshold=0.5)
    pulse = TorquePulse(start=1.0, duration=0.2, peak=-6.0, shape="rectangle")
    p = PatientKnee(stiffness=0.0, damping=0.0, extension_stop_torque=0.0, flexion_stop_torque=0.0,
                    spasticity=spastic, pulses=(pulse,))
    assert p.torque(0.0, 0.3, 0.4) == 0.0                       # below the threshold speed
    assert p.torque(0.0, 0.3, 1.5) == pytest.approx(-4.0 * 1.0)  # resists flexion above it
    assert p.torque(0.0, 0.3, -1.5) == pytest.approx(4.0 * 1.0)  # and extension
    assert p.torque(1.1, 0.3, 0.0) == pytest.approx(-6.0)


@pytest.mark.parametrize("field,value", [("stiffness", -1.0), ("damping", float("nan")),
                                         ("extension_stop_scale", 0.0), ("rest_angle", 5.0)])
def test_bad_parameters_are_named(field, value):
    with pytest.raises(ValueError, match=field):
        PatientKnee(**{field: value})


def _released_swing(patient: PatientKnee, start: float, seconds: float = 2.0) -> np.ndarray:
    """Knee angle every 10 ms after release with slack cables (0 bar gauge, valves shut)."""
    twin = hurex_mj.KneeTwin(knee_loads=[patient])
    twin.reset(knee=start, pressures_bar=(0.0, 0.0))
    out = []
    with twin.callbacks():
        for _ in range(int(round(seconds / 0.01))):
            twin.step((0.0, 0.0), 0.01)
            assert np.all(twin.cable_forces == 0.0), "cables must stay slack for the reduced model"
            out.append(twin.knee)
    return np.array(out)


def _reduced(patient_torque, start: float, seconds: float = 2.0) -> np.ndarray:
    def rhs(t, y):
        theta, omega = y
        return [omega, (patient_torque(theta, omega) - B * omega - G * math.sin(theta)) / J]

    t_eval = 0.01 * np.arange(1, int(round(seconds / 0.01)) + 1)
    sol = solve_ivp(rhs, (0.0, seconds), [start, 0.0], method="DOP853", t_eval=t_eval, rtol=1e-10, atol=1e-12)
    assert sol.success
    return sol.y[0]


def test_passive_patient_in_the_twin_matches_scipy():
    k, rest, c = 20.0, 0.3, 0.5
    patient = PatientKnee(stiffness=k, rest_angle=rest, damping=c, extension_stop_torque=0.0,
                          flexion_stop_torque=0.0)
    twin_knee = _released_swing(patient, start=1.0)
    ref = _reduced(lambda th, om: -k * (th - rest) - c * om, start=1.0)
    err = np.degrees(np.abs(twin_knee - ref).max())
    print(f"\npassive patient: max error {err:.4f} deg over a {np.degrees(np.ptp(ref)):.1f} deg swing")
    assert np.degrees(np.ptp(ref)) > 10.0
    assert err < 0.05


def test_spastic_catch_in_the_twin_matches_scipy():
    gain, threshold = 8.0, 0.5
    patient = PatientKnee(stiffness=0.0, damping=0.0, extension_stop_torque=0.0, flexion_stop_torque=0.0,
                          spasticity=Spasticity(gain=gain, threshold=threshold))

    def spastic(th, om):
        excess = abs(om) - threshold
        return 0.0 if excess <= 0 else -math.copysign(gain * excess, om)

    twin_knee = _released_swing(patient, start=1.2)
    ref = _reduced(spastic, start=1.2)
    no_spasm = _reduced(lambda th, om: 0.0, start=1.2)
    err = np.degrees(np.abs(twin_knee - ref).max())
    effect = np.degrees(np.abs(no_spasm - ref).max())
    print(f"\nspastic catch: max error {err:.4f} deg; the catch changes the swing by {effect:.2f} deg")
    assert effect > 1.0          # the catch really acts in this motion
    assert err < 0.05
