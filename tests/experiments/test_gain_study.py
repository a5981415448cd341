"""The gain study scales the impedance gains and summarises per scaling."""

from __future__ import annotations

import pytest

from hurex_mj.experiments import gain_study
from hurex_mj.sim.scenario import load_scenario


def test_scaled_options_scale_the_impedance_gains_only():
    scenario = load_scenario("nominal_sine")
    options = gain_study.scaled_options(scenario, "ff_pid", 0.25)
    assert options == {"stiffness": 7.5, "damping": 0.5, "integral_gain": 25.0}


def test_a_short_study_runs_and_summarises(tmp_path):
    names = ("nominal_sine", "sine_position_noise", "shank_mass_plus50")
    roles = {"nominal_sine": "nominal", "sine_position_noise": "noise", "shank_mass_plus50": "robustness"}
    runs = gain_study.run_gain_study([load_scenario(n) for n in names], duration=0.3, scales=(0.5, 1.0))
    assert len(runs) == 2 * 3 * 2
    rows = gain_study.summarise(runs, roles)
    assert [r["scale"] for r in rows] == [0.5, 1.0]
    for row in rows:
        assert row["ff_noise_induced_deg"] == pytest.approx(
            max(0.0, row["ff_noise_deg"] ** 2 - row["ff_nominal_deg"] ** 2) ** 0.5)
        assert row["ff_robust_max_deg"] > 0.0
