"""Sweep specs: the shipped ones load, bad ones are rejected before any case runs, naming the key and the range."""

from __future__ import annotations

from pathlib import Path

import pytest

from hurex_mj.core.fields import InputError
from hurex_mj.experiments.sweep.design import build_cases
from hurex_mj.experiments.sweep.spec import SweepError, load_sweep, parse_sweep, sweep_dir

GOOD = """
base = "nominal_sine"
controllers = ["pid", "ff_pid"]
[design]
kind = "random"
cases = 4
seed = 3
[[axis]]
key = "plant.shank_mass_scale"
low = 0.5
high = 1.5
"""


def _write(tmp_path: Path, text: str, name: str = "spec.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_the_shipped_specs_load_and_every_case_is_a_valid_scenario() -> None:
    robustness = load_sweep("robustness")
    assert robustness.design == "latin_hypercube" and robustness.cases >= 1000
    assert set(robustness.controllers) == {"pid", "ff_pid"}
    assert {"plant.shank_mass_scale", "plant.knee_friction_scale", "sensors.knee_noise_deg", "run.seed"} <= \
        set(robustness.keys)
    valve = load_sweep("valve_sizing")
    areas, strides = (a.values for a in valve.axes)
    assert len(areas) >= 8 and areas[0] == pytest.approx(1e-6) and areas[-1] == pytest.approx(5e-5)
    assert strides == (1.1, 1.5, 2.0, 3.0, 4.0, 8.0, 16.0)
    cases = build_cases(valve)
    assert len(cases) == len(areas) * len(strides)
    # the area is set in [nominal]: the plant and the controllers' model both have it
    assert all(c.scenario.plant.valve_area_max == c.scenario.nominal.valve_area_max
               == c.values["nominal.valve_area_max_m2"] for c in cases)
    assert {c.scenario.reference_options["stride_period_s"] for c in cases} == set(strides)


def test_a_spec_is_found_by_name_and_by_path(tmp_path: Path) -> None:
    assert load_sweep("valve_sizing").source == sweep_dir() / "valve_sizing.toml"
    spec = load_sweep(_write(tmp_path, GOOD))
    assert spec.name == "spec" and spec.cases == 4
    with pytest.raises(InputError, match="not found.*robustness"):
        load_sweep("no_such_sweep")


def test_a_base_path_is_relative_to_the_spec_file(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "mine.toml").write_text('[reference]\nkind = "sine"\namplitude_deg = 5.0\n', encoding="utf-8")
    spec = load_sweep(_write(tmp_path, GOOD.replace('"nominal_sine"', '"sub/mine.toml"')))
    assert spec.base == tmp_path / "sub" / "mine.toml"
    assert build_cases(spec)[0].scenario.reference_options["amplitude_deg"] == 5.0


@pytest.mark.parametrize("change, key, words", [
    (("seed = 3", "seed = 3\nbogus = 1"), "design.bogus", "unknown key 'bogus'"),
    (('kind = "random"', 'kind = "sobol"'), "design.kind", "grid, random, latin_hypercube"),
    (("cases = 4", "cases = 0"), "design.cases", "[1, 100000]"),
    (('key = "plant.shank_mass_scale"', 'key = "disturbance.peak_nm"'), "axis[0].key", "cannot be swept"),
    (('key = "plant.shank_mass_scale"', 'key = "Plant/../x"'), "axis[0].key", "dotted scenario key"),
    (("high = 1.5", "high = 0.4"), "axis[0].high", "must exceed low"),
    (("low = 0.5", "low = 0.5\ndistribution = \"log_uniform\"\nmean = 1.0"), "axis[0].mean", "normal"),
    (('base = "nominal_sine"', 'base = "no_such_scenario"'), "base", "not found"),
    (('controllers = ["pid", "ff_pid"]', 'controllers = ["pid", "mpc"]'), "controllers[1]", "pid, ff_pid"),
])
def test_bad_spec_keys_are_named(tmp_path: Path, change: tuple[str, str], key: str, words: str) -> None:
    with pytest.raises(SweepError) as info:
        load_sweep(_write(tmp_path, GOOD.replace(*change)))
    assert info.value.key == key
    assert words in str(info.value) and str(tmp_path / "spec.toml") in str(info.value)


@pytest.mark.parametrize("axis, key, allowed", [
    # the scenario's own checks, at the axis' bound
    ('key = "plant.shank_mass_scale"\nlow = 0.5\nhigh = 12.0', "plant.shank_mass_scale", "(0, 10]"),
    ('key = "sensors.knee_noise_deg"\nlow = 0.0\nhigh = 20.0', "sensors.knee_noise_deg", "[0, 10] deg"),
    ('key = "nominal.valve_area_max_m2"\nlow = 1e-6\nhigh = 1e-3', "nominal.valve_area_max_m2", "(0, 0.0001] m^2"),
    ('key = "reference.stride_period_s"\nlow = 1.0\nhigh = 2.0', "reference", "unknown key 'stride_period_s'"),
    ('key = "plant.shank_mas_scale"\nlow = 0.5\nhigh = 1.5', "plant.shank_mas_scale", "did you mean 'shank_mass_scale'"),
    ('key = "controller.force_kp"\nlow = -1.0\nhigh = 0.01', "controller.force_kp", "[0, inf)"),
])
def test_an_axis_outside_its_keys_range_is_rejected_at_its_bound(tmp_path: Path, axis: str, key: str,
                                                                  allowed: str) -> None:
    text = GOOD.split("[[axis]]")[0] + "[[axis]]\n" + axis + "\n"
    spec = load_sweep(_write(tmp_path, text))
    with pytest.raises(SweepError) as info:
        build_cases(spec)
    message = str(info.value)
    assert info.value.key.startswith(key.split(".")[0]) and key.split(".")[0] in message
    assert allowed in message and "axis[0]" in message


def test_a_drawn_value_outside_the_range_names_the_case(tmp_path: Path) -> None:
    """A normal axis without truncation can draw beyond a key's range: the case is named."""
    text = GOOD.split("[[axis]]")[0] + '[[axis]]\nkey = "sensors.knee_noise_deg"\ndistribution = "normal"\n' \
                                       'mean = 0.5\nstd = 5.0\n'
    with pytest.raises(SweepError, match=r"case-0000\d \(sensors.knee_noise_deg = .*\): .*\[0, 10\] deg"):
        build_cases(load_sweep(_write(tmp_path, text)))
    truncated = text + "low = 0.0\nhigh = 1.0\n"
    cases = build_cases(load_sweep(_write(tmp_path, truncated)))
    assert all(0.0 <= c.values["sensors.knee_noise_deg"] <= 1.0 for c in cases)


def test_grid_and_answer_checks(tmp_path: Path) -> None:
    grid = ('base = "nominal_sine"\n[design]\nkind = "grid"\n[[axis]]\nkey = "plant.knee_friction_scale"\n'
            'values = [0.5, 1.0]\n')
    assert load_sweep(_write(tmp_path, grid)).axes[0].values == (0.5, 1.0)
    with pytest.raises(SweepError, match="a grid has no cases"):
        load_sweep(_write(tmp_path, grid.replace('"grid"', '"grid"\ncases = 3')))
    with pytest.raises(SweepError, match="answer.axis = 'plant.x' is not an axis"):
        load_sweep(_write(tmp_path, grid + '[answer]\naxis = "plant.x"\ncontroller = "pid"\nat_most = 1.0\n'))
    with pytest.raises(SweepError, match="values = .* distinct"):
        load_sweep(_write(tmp_path, grid.replace("[0.5, 1.0]", "[0.5, 0.5]")))
    with pytest.raises(SweepError, match="low = 0.0 is outside the allowed range \\(0, inf\\) of a log spacing"):
        load_sweep(_write(tmp_path, grid.replace("values = [0.5, 1.0]", 'low = 0.0\nhigh = 1.0\ncount = 3\n'
                                                                          'spacing = "log"')))


def test_parse_names_keys_without_a_file() -> None:
    with pytest.raises(SweepError) as info:
        parse_sweep({"base": "nominal_sine", "design": {"kind": "grid"}})
    assert info.value.key == "axis"


def test_an_answer_metric_that_no_run_measures_is_refused_before_any_case_runs(tmp_path: Path) -> None:
    grid = ('base = "nominal_sine"\n[design]\nkind = "grid"\n[[axis]]\nkey = "plant.knee_friction_scale"\n'
            'values = [0.5, 1.0]\n[answer]\naxis = "plant.knee_friction_scale"\ncontroller = "pid"\n'
            'at_most = 1.0\n')
    with pytest.raises(SweepError, match="answer.metric = 'rmse' is not a metric of a run; metrics: .*rmse_deg") as info:
        load_sweep(_write(tmp_path, grid + 'metric = "rmse"\n'))
    assert info.value.key == "answer.metric"
    assert load_sweep(_write(tmp_path, grid + 'metric = "phase_lag_s"\n')).answer.metric == "phase_lag_s"
    assert load_sweep(_write(tmp_path, grid + 'metric = "event_count"\n')).answer.metric == "event_count"
