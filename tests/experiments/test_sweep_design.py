"""Sweep designs: grid sizes and spacing, Latin hypercube strata, seeded reproducibility, values reaching the scenario."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hurex_mj.experiments.sweep.design import build_cases, design_points
from hurex_mj.experiments.sweep.spec import load_sweep
from hurex_mj.physics.params import TwinParams
from hurex_mj.sim.scenario import make_controller


def _spec(tmp_path: Path, design: str, axes: str, name: str = "spec.toml"):
    path = tmp_path / name
    path.write_text(f'base = "nominal_sine"\ncontrollers = ["pid", "ff_pid"]\n[design]\n{design}\n{axes}',
                    encoding="utf-8")
    return load_sweep(path)


UNIFORM = ('[[axis]]\nkey = "plant.shank_mass_scale"\nlow = 0.5\nhigh = 1.5\n'
           '[[axis]]\nkey = "plant.knee_friction_scale"\nlow = 0.5\nhigh = 1.5\n')


def test_a_grid_is_every_combination_the_last_axis_fastest(tmp_path: Path) -> None:
    spec = _spec(tmp_path, 'kind = "grid"', '[[axis]]\nkey = "plant.shank_mass_scale"\nlow = 0.5\nhigh = 1.5\n'
                 'count = 3\n[[axis]]\nkey = "sensors.preset"\nvalues = ["ideal", "realistic"]\n')
    points = design_points(spec)
    assert len(points) == 6
    assert [p["plant.shank_mass_scale"] for p in points] == [0.5, 0.5, 1.0, 1.0, 1.5, 1.5]
    assert [p["sensors.preset"] for p in points] == ["ideal", "realistic"] * 3


def test_log_spacing_is_geometric_with_exact_ends(tmp_path: Path) -> None:
    spec = _spec(tmp_path, 'kind = "grid"', '[[axis]]\nkey = "nominal.valve_area_max_m2"\nlow = 1e-6\nhigh = 5e-5\n'
                 'count = 9\nspacing = "log"\n')
    values = np.array(spec.axes[0].values)
    assert values[0] == 1e-6 and values[-1] == 5e-5 and len(values) == 9
    ratios = values[1:] / values[:-1]
    assert np.allclose(ratios, (50.0) ** (1 / 8), rtol=1e-12)
    linear = _spec(tmp_path, 'kind = "grid"', '[[axis]]\nkey = "plant.shank_mass_scale"\nlow = 0.5\nhigh = 1.5\n'
                   'count = 5\n', "linear.toml")
    assert np.allclose(np.diff(linear.axes[0].values), 0.25)


@pytest.mark.parametrize("cases", [7, 50])
def test_a_latin_hypercube_has_one_point_per_stratum_of_every_axis(tmp_path: Path, cases: int) -> None:
    spec = _spec(tmp_path, f'kind = "latin_hypercube"\ncases = {cases}\nseed = 5', UNIFORM)
    points = design_points(spec)
    for key in spec.keys:
        strata = sorted(int(math.floor((p[key] - 0.5) / 1.0 * cases)) for p in points)
        assert strata == list(range(cases)), key


def test_random_designs_are_reproducible_from_their_seed(tmp_path: Path) -> None:
    for kind in ("random", "latin_hypercube"):
        a = design_points(_spec(tmp_path, f'kind = "{kind}"\ncases = 20\nseed = 11', UNIFORM, "a.toml"))
        b = design_points(_spec(tmp_path, f'kind = "{kind}"\ncases = 20\nseed = 11', UNIFORM, "b.toml"))
        c = design_points(_spec(tmp_path, f'kind = "{kind}"\ncases = 20\nseed = 12', UNIFORM, "c.toml"))
        assert a == b and a != c
        assert all(0.5 <= p[k] <= 1.5 for p in a for k in p)


def test_each_distribution_stays_in_its_bounds(tmp_path: Path) -> None:
    axes = ('[[axis]]\nkey = "run.seed"\ndistribution = "integer"\nlow = 3\nhigh = 6\n'
            '[[axis]]\nkey = "nominal.valve_area_max_m2"\ndistribution = "log_uniform"\nlow = 1e-6\nhigh = 1e-4\n'
            '[[axis]]\nkey = "sensors.knee_noise_deg"\ndistribution = "normal"\nmean = 0.5\nstd = 0.2\nlow = 0.0\n'
            'high = 1.0\n')
    points = design_points(_spec(tmp_path, 'kind = "random"\ncases = 400\nseed = 1', axes))
    seeds = [p["run.seed"] for p in points]
    assert all(isinstance(s, int) for s in seeds) and set(seeds) == {3, 4, 5, 6}
    areas = np.array([p["nominal.valve_area_max_m2"] for p in points])
    assert areas.min() >= 1e-6 and areas.max() <= 1e-4
    # log-uniform: the median near the geometric mean (1e-5), far below the arithmetic one (5e-5)
    assert 5e-6 < np.median(areas) < 2e-5
    noise = np.array([p["sensors.knee_noise_deg"] for p in points])
    assert noise.min() >= 0.0 and noise.max() <= 1.0 and abs(np.mean(noise) - 0.5) < 0.05


def test_swept_values_reach_the_plant_sensors_valves_and_controllers(tmp_path: Path) -> None:
    axes = ('[[axis]]\nkey = "plant.shank_mass_scale"\nvalues = [1.5]\n'
            '[[axis]]\nkey = "sensors.knee_noise_deg"\nvalues = [0.25]\n'
            '[[axis]]\nkey = "valves.area_scale"\nvalues = [0.8]\n'
            '[[axis]]\nkey = "controller.pid.stiffness"\nvalues = [45.0]\n'
            '[[axis]]\nkey = "nominal.valve_area_max_m2"\nvalues = [8e-6]\n')
    (case,) = build_cases(_spec(tmp_path, 'kind = "grid"', axes))
    s = case.scenario
    assert s.plant.shank_mass == pytest.approx(1.5 * TwinParams().shank_mass)
    assert s.nominal.shank_mass == TwinParams().shank_mass  # a plant change is a modelling error
    assert s.sensors.knee.noise_std == pytest.approx(math.radians(0.25))
    assert s.valve_area_scale == (0.8, 0.8)
    assert make_controller(s, "pid").stiffness == 45.0 and make_controller(s, "ff_pid").stiffness != 45.0
    assert s.plant.valve_area_max == s.nominal.valve_area_max == 8e-6
    assert make_controller(s, "ff_pid").valve_gain_factor == pytest.approx(0.25)
    assert s.name == "case-00000" and s.tags == ()


def test_the_identity_follows_the_resolved_scenario(tmp_path: Path) -> None:
    one = build_cases(_spec(tmp_path, 'kind = "grid"', '[[axis]]\nkey = "plant.shank_mass_scale"\n'
                            'values = [0.5, 1.5]\n', "one.toml"))
    two = build_cases(_spec(tmp_path, 'kind = "grid"', '[[axis]]\nkey = "plant.shank_mass_scale"\n'
                            'values = [0.7, 1.5]\n', "two.toml"))
    assert one[1].identity("pid") == two[1].identity("pid")  # unchanged case: reused
    assert one[0].identity("pid") != two[0].identity("pid")  # changed value: run again
    assert one[1].identity("pid") != one[1].identity("ff_pid")
    short = build_cases(_spec(tmp_path, 'kind = "grid"', '[[axis]]\nkey = "plant.shank_mass_scale"\n'
                              'values = [0.5, 1.5]\n', "one.toml"), duration=5.0)
    assert short[1].identity("pid") != one[1].identity("pid")  # --duration is part of the run
    assert build_cases(_spec(tmp_path, 'kind = "grid"', '[[axis]]\nkey = "plant.shank_mass_scale"\n'
                             'values = [0.5, 1.5]\n', "one.toml"), limit=1)[0].case_id == "case-00000"
