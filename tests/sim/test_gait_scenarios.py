"""Gait-trainer scenarios (issue #4): the hip really follows the gait, and the patient's
spasticity shows in the tracking of both controllers."""

import math

import numpy as np
import pytest

from hurex_mj.plant.patient import PatientKnee
from hurex_mj.sim import build as builds
from hurex_mj.sim import scenario as scenarios
from hurex_mj.tasks.trajectories import sample


def _run(name: str, controller: str, duration: float | None = None):
    sc = scenarios.load_scenario(name)
    setup = builds.build(sc, controller, duration=duration)
    hip_error = []

    def on_tick(twin, ref):
        hip_error.append(twin.hip - twin.hip_trajectory.state(twin.time)[0])

    from hurex_mj.sim.runner import run
    log = run(setup.twin, setup.controller, setup.reference, setup.duration,
              initial_mean_force=setup.initial_mean_force, on_tick=on_tick)
    return log, np.array(hip_error), setup


def test_hip_follows_the_walking_gait_hip_trajectory():
    """At a 1.1 s stride (hip swinging ~44 deg), computed torque keeps the hip within 1e-3 rad."""
    log, hip_error, setup = _run("gait_walking", "ff_pid", duration=2.2)
    hip_ref = sample(setup.reference.hip, log.time)[:, 0]
    assert np.degrees(np.ptp(hip_ref)) > 30.0                 # the hip really swings
    assert np.allclose(log.hip, hip_ref, atol=1e-3)
    print(f"\nwalking gait: max hip error {np.abs(hip_error).max():.2e} rad over a "
          f"{np.degrees(np.ptp(hip_ref)):.1f} deg swing")
    assert np.abs(hip_error).max() < 1e-3


def test_gait_reference_is_the_measured_gait_in_twin_angles():
    """The gait scenario's references, converted back to anatomy, are the data's mean gait
    at heel strike (Olshen 1989 means in shared/data/README.md: hip 42.7, knee 13.0 deg at
    2.5 % of the stride; the knee peaks 73.9 deg at 72.5 %)."""
    ref = builds.make_reference(scenarios.load_scenario("gait_slow_16s"))
    stride = ref.stride_period_s
    s = ref.sample(0.025 * stride)
    assert -math.degrees(s.hip_angle) == pytest.approx(42.7, abs=1.0)   # theta_h = -hip flexion
    assert math.degrees(s.angle) == pytest.approx(13.0, abs=1.0)        # theta_k = knee flexion
    assert math.degrees(ref.sample(0.725 * stride).angle) == pytest.approx(73.9, abs=1.5)


def test_patient_table_builds_the_patient_model():
    sc = scenarios.load_scenario("gait_spastic")
    patients = [load for load in sc.disturbances if isinstance(load, PatientKnee)]
    assert len(patients) == 1
    patient = patients[0]
    assert patient.rest_angle == pytest.approx(math.radians(20.0))
    assert patient.spasticity is not None and patient.spasticity.gain == 10.0
    assert patient.spasticity.threshold == pytest.approx(math.radians(5.0))


@pytest.mark.parametrize("key,value,match", [
    ("stiffness_nm_per_rad", -1.0, r"patient\.stiffness_nm_per_rad.*\[0, 500\]"),
    ("spasticity_threshold_deg_s", 2000.0, r"patient\.spasticity_threshold_deg_s.*\[0, 1000\]"),
    ("stiffnes_nm_per_rad", 1.0, r"stiffness_nm_per_rad"),
])
def test_bad_patient_tables_are_rejected(tmp_path, key, value, match):
    path = tmp_path / "bad_patient.toml"
    path.write_text(f'[reference]\nkind = "sine"\n\n[patient]\n{key} = {value}\n')
    with pytest.raises(scenarios.ScenarioError, match=match) as info:
        scenarios.load_scenario(path)
    assert "bad_patient.toml" in str(info.value)


def test_spasticity_degrades_tracking_for_both_controllers(record_property):
    """One 16 s stride with and without the spastic catch and spasm: the catch costs
    tracking for both controllers, and the feed-forward still tracks better."""
    rmse = {}
    for name in ("gait_patient", "gait_spastic"):
        for controller in ("pid", "ff_pid"):
            log, _, _ = _run(name, controller, duration=32.0)
            rmse[name, controller] = float(np.sqrt(np.mean(np.degrees(log.knee - log.reference) ** 2)))
            record_property(f"rmse_deg_{name}_{controller}", rmse[name, controller])
    print("\nRMSE (deg): " + ", ".join(f"{n}/{c} {v:.4f}" for (n, c), v in rmse.items()))
    for controller in ("pid", "ff_pid"):
        assert rmse["gait_spastic", controller] > 1.2 * rmse["gait_patient", controller]
    for name in ("gait_patient", "gait_spastic"):
        assert rmse[name, "ff_pid"] < rmse[name, "pid"]
