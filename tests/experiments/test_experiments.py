"""The experiment sets and the report's extended section, on synthetic records (no runs)."""

from __future__ import annotations

import json

import pytest

from hurex_mj.analysis import report
from hurex_mj.analysis.targets import PAPER_CONTROLLERS
from hurex_mj.experiments import (
    SET_CHOICES,
    PaperResult,
    extended_set,
    paper_set,
    select_scenarios,
    set_of,
    set_scenarios,
)
from hurex_mj.sim.scenario import load_scenario

PAPER = [e.scenario for e in paper_set()]


def test_sets_and_their_order():
    assert set_scenarios("paper") == PAPER
    assert set_scenarios("extended") == list(extended_set())
    assert set_scenarios("all") == PAPER + list(extended_set())  # the paper set first
    assert select_scenarios() == set_scenarios("all")
    assert set(extended_set()).isdisjoint(PAPER)
    assert set_of("nominal_sine") == "paper" and set_of("gait_walking") == "extended" and set_of("mine") == "extended"


def test_every_extended_scenario_is_shipped():
    for name in extended_set():
        assert load_scenario(name, check_components=False).name == name


def test_bad_set_names_the_allowed_values():
    with pytest.raises(ValueError) as info:
        set_scenarios("gait")
    for fragment in ("set = 'gait'", *SET_CHOICES):
        assert fragment in str(info.value)


def test_scenario_filter_within_a_set():
    assert select_scenarios("paper", ["nominal_sine"]) == ["nominal_sine"]
    assert select_scenarios(None, ["gait_walking", "nominal_sine"]) == ["gait_walking", "nominal_sine"]
    assert select_scenarios("extended", ["/somewhere/mine.toml"]) == ["/somewhere/mine.toml"]  # not a shipped one
    with pytest.raises(ValueError, match="'gait_walking' is not in set 'paper'.*nominal_sine"):
        select_scenarios("paper", ["gait_walking"])


# ---- saturation statements ----
def run(saturation: float, peak: float = 2.9, at_supply: float = 0.0, at_zero: float = 0.0, rmse: float = 1.0,
        **extra) -> dict:
    return {"duty_saturation_fraction": saturation, "peak_pressure_bar": peak, "supply_pressure_bar": 6.0,
            "valve_area_max_m2": 2e-6, "pressure_at_supply_fraction": at_supply,
            "pressure_at_atmosphere_fraction": at_zero, "rmse_deg": rmse, **extra}


def test_valve_area_limited_statement():
    text = report.saturation_statement("gait_walking", {"pid": run(0.64), "ff_pid": run(0.86)}, PAPER_CONTROLLERS)
    assert text == ("`gait_walking`: the valves are saturated 64 % (PID) / 86 % (FF+PID) of the ticks; peak pressure "
                    "2.9 bar, far below the 6 bar supply: the limit is the valve area A_max = 2e-06 m^2 (the flow a fully open "
                    "valve passes), not the supply.")


def test_supply_limited_and_exhausted_statement():
    text = report.saturation_statement("fast", {"pid": run(0.3, peak=6.0, at_supply=0.2, at_zero=0.1),
                                                "ff_pid": run(0.02, peak=5.0)}, PAPER_CONTROLLERS)
    assert "30 % (PID) / 2 % (FF+PID)" in text
    assert "at the 6 bar supply up to 20 % of the ticks" in text and "the limit is the supply pressure" in text
    assert "exhausted to 0 bar up to 10 %" in text
    assert "valve area" not in text


def test_no_statement_below_five_percent_unless_asked():
    runs = {"pid": run(0.05), "ff_pid": run(0.0)}
    assert report.saturation_statement("slow", runs, PAPER_CONTROLLERS) is None
    text = report.saturation_statement("slow", runs, PAPER_CONTROLLERS, always=True)
    assert "saturated only 5 % (PID) / 0 % (FF+PID)" in text and "follow" in text
    assert report.saturation_statement("slow", {}, PAPER_CONTROLLERS) is None


def test_spasticity_line():
    records = [{"scenario": s, "controller": c, "rmse_deg": r}
               for s, c, r in (("gait_spastic", "pid", 3.0), ("gait_patient", "pid", 2.0),
                               ("gait_spastic", "ff_pid", 0.5), ("gait_patient", "ff_pid", 0.25))]
    line = report.spasticity_line(records, PAPER_CONTROLLERS)
    assert "Spasticity effect on RMSE" in line and "PID 3.000 / 2.000 deg = 1.50x" in line
    assert "FF+PID 0.500 / 0.250 deg = 2.00x" in line
    assert report.spasticity_line(records[:1], PAPER_CONTROLLERS) is None


# ---- the report with both sets ----
def synthetic_result(tmp_path, names):
    records = []
    for name in names:
        for controller in PAPER_CONTROLLERS:
            saturated = 0.8 if name == "gait_walking" else 0.0
            records.append({"scenario": name, "controller": controller, "set": set_of(name),
                            "folder": f"{name}/{controller}", "files": {},
                            "rmse_deg": 0.2 if controller == "pid" else 0.02, "max_abs_error_deg": 0.5,
                            "phase_lag_s": 0.1, "air_used_g": 2.0 if controller == "pid" else 1.0, "air_used_nl": 1.0,
                            "valve_reversals": 3, "tick_mean_us": 20.0, "tick_median_us": 10.0, "tick_p99_us": 40.0,
                            "min_pressure_bar": 0.5, "peak_cable_force_n": 500.0,
                            **run(saturated, rmse=0.2 if controller == "pid" else 0.02)})
    # an extended run with a slow tick must not count against the (paper-only) targets
    records[-1]["tick_mean_us"] = 5000.0
    result = PaperResult(tmp_path, records=records, sets={n: set_of(n) for n in names})
    return result


def test_report_has_both_sets_and_targets_on_the_paper_set_only(tmp_path):
    names = PAPER + list(extended_set())
    scenarios = [load_scenario(n, check_components=False) for n in names]
    text = report.render_report(tmp_path, scenarios, PAPER_CONTROLLERS, synthetic_result(tmp_path, names))
    assert "## Beyond the paper: gait trainer and patient" in text
    assert text.index("## Targets") < text.index("## Beyond the paper")
    assert "`gait_walking`: the valves are saturated 80 % (PID) / 80 % (FF+PID)" in text
    assert "`gait_slow_16s`: the valves are saturated only" in text  # every gait scenario gets a sentence
    assert "`chirp`: the valves" not in text                        # others only when saturated
    assert "Spasticity effect on RMSE" in text
    targets = text[text.index("## Targets"):text.index("## Beyond the paper")]
    assert "FAIL" not in targets and "gait_" not in targets
    extended_table = text[text.index("## Beyond the paper"):]
    assert "| `gait_walking` | 0.200 | 0.020 |" in extended_table
    assert "valve saturated (%) PID" in extended_table and "peak pressure (bar) FF+PID" in extended_table


def test_report_of_the_extended_set_alone(tmp_path):
    names = list(extended_set())
    scenarios = [load_scenario(n, check_components=False) for n in names]
    text = report.render_report(tmp_path, scenarios, PAPER_CONTROLLERS, synthetic_result(tmp_path, names))
    assert "## Beyond the paper" in text and "## Targets" not in text
    assert "Not run (`--set extended`)" in text


def test_a_subset_run_keeps_the_other_records_of_the_folder(tmp_path):
    """Running one scenario into a folder that holds another's results keeps both in
    metrics.json (the issue: bad input or a later run loses no results already written)."""
    from hurex_mj.experiments import run_paper

    run_paper(tmp_path, duration=0.2, scenarios=["nominal_sine"], figures=False, stream=None)
    run_paper(tmp_path, duration=0.2, scenarios=["friction_plus50"], figures=False, stream=None)
    records = json.loads((tmp_path / "metrics.json").read_text())
    assert sorted({(r["scenario"], r["controller"]) for r in records}) == [
        ("friction_plus50", "ff_pid"), ("friction_plus50", "pid"),
        ("nominal_sine", "ff_pid"), ("nominal_sine", "pid")]
    run_paper(tmp_path, duration=0.3, scenarios=["nominal_sine"], figures=False, stream=None)
    records = json.loads((tmp_path / "metrics.json").read_text())
    assert len(records) == 4                       # rerun replaces, never duplicates
    nominal = [r for r in records if r["scenario"] == "nominal_sine"]
    assert all(r["duration_s"] == pytest.approx(0.3) for r in nominal)
