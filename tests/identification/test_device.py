"""J, B, G identified from the twin through its sensors, against TwinParams' truth."""

from __future__ import annotations

import pytest

from hurex_mj.identification import device
from hurex_mj.physics.params import TwinParams
from hurex_mj.plant.sensors import SensorSpec

pytest.importorskip("scipy")


def test_gravity_from_static_holds_ideal_and_heavier_shank() -> None:
    for params in (TwinParams(), TwinParams(shank_mass=6.0)):
        g, data = device.identify_gravity(params, SensorSpec.ideal())
        assert g.value == pytest.approx(params.gravity_coefficient, rel=0.005)
        assert data["sin"].size == len(device.HOLD_ANGLES_DEG)


def test_inertia_and_friction_from_a_short_backdrive_realistic_sensors() -> None:
    params = TwinParams(knee_friction=15.0)
    sensors = SensorSpec.realistic()
    log = device.backdrive(params, sensors, params.gravity_coefficient, seed=1, duration=12.0)
    j, b, _ = device.identify_inertia_friction(params, log, params.gravity_coefficient)
    assert abs(j.error) < 0.05 and abs(b.error) < 0.03


def test_nominal_fragment_inverts_j_and_g() -> None:
    p = TwinParams(shank_mass=5.0, shank_length=0.5)
    est = [device.Estimate("J", "", p.knee_inertia, 0, 0, 0), device.Estimate("B", "", 12.0, 0, 0, 0),
           device.Estimate("G", "", p.gravity_coefficient, 0, 0, 0)]
    frag = device.nominal_fragment(est, p)
    assert frag["shank_mass_kg"] == pytest.approx(5.0) and frag["shank_length_m"] == pytest.approx(0.5)
    assert frag["knee_friction_nm_s_per_rad"] == 12.0


@pytest.mark.slow
def test_j_b_g_within_3_percent_over_five_seeds() -> None:
    for seed in range(5):
        for e in device.identify_device(seed=seed):
            assert abs(e.error) < 0.03, (seed, e)
