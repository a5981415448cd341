"""Issue #12's results: supervisor events in the metrics and on the plots, the fault table, the fault set in CI.

Fast: events in a run's metrics.json (with, without, and with no supervisor), the event
marks on a figure, the fault figures and the table's verdicts on synthetic logs and records.
Slow (CI): ``hurex-mj paper --set faults`` (every fault scenario x controller, native
backend, two worker processes, no figures), then every target checked on every run from
its own log, computed here independently of the code that makes the table.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from hurex_mj.analysis import fault_table, plots
from hurex_mj.analysis.metrics import event_metrics
from hurex_mj.core.files import json_safe
from hurex_mj.experiments.fault_checks import fault_figures, safe_state_duties
from hurex_mj.experiments.paper import run_paper
from hurex_mj.experiments.runs import execute
from hurex_mj.experiments.sets import set_scenarios
from hurex_mj.sim.runlog import RunLog
from hurex_mj.sim.scenario import load_scenario
from hurex_mj.sim.supervisor import SafetySettings

DT = 0.01
CONTROLLERS = ("pid", "ff_pid")




def make_log(n: int, *, events=(), duties=None, pressures=None, knee=None, supervised=True) -> RunLog:
    t = np.arange(n) * DT
    return RunLog(time=t, reference=np.zeros(n), knee=np.zeros(n) if knee is None else knee,
                  knee_measured=np.zeros(n), knee_velocity=np.zeros(n), hip=np.zeros(n),
                  pressures_bar=np.full((n, 2), 1.5) if pressures is None else pressures,
                  cable_forces=np.full((n, 2), 300.0), duties=np.full((n, 2), 0.02) if duties is None else duties,
                  air_used=np.zeros(n), compute_time=np.full(n, 1e-5), events=tuple(events), supervised=supervised)


def event(t: float, cause: str = "sensor_nan", reaction: str = "safe state hold", **values) -> dict:
    return {"time_s": t, "cause": cause, "values": values, "reaction": reaction}


# ---- events in the metrics ----
def test_event_fields_tell_no_event_from_no_supervisor():
    nan = event(1.0, knee_rad=math.nan)
    with_events = event_metrics(make_log(200, events=[nan, event(1.2, "encoder_jump", "already in safe state hold")]))
    assert with_events["event_count"] == 2 and with_events["first_event_s"] == 1.0
    assert with_events["first_event_cause"] == "sensor_nan" and with_events["supervised"] is True
    assert [e["cause"] for e in with_events["events"]] == ["sensor_nan", "encoder_jump"]
    text = json.dumps(json_safe(with_events), allow_nan=False)  # the NaN that tripped it is strict JSON: null
    assert json.loads(text)["events"][0]["values"] == {"knee_rad": None}
    silent = event_metrics(make_log(200))
    assert silent["events"] == [] and silent["event_count"] == 0 and silent["supervised"] is True
    assert math.isnan(silent["first_event_s"])
    assert event_metrics(make_log(200, supervised=False))["supervised"] is False


def test_a_fault_run_writes_its_events_and_fault_figures_into_metrics_json(tmp_path):
    record = execute("sine_encoder_spike", "ff_pid", tmp_path, duration=12.3, figures=False)
    written = json.loads((tmp_path / record["folder"] / "metrics.json").read_text())
    assert written["event_count"] == len(written["events"]) >= 1
    first = written["events"][0]
    assert set(first) == {"time_s", "cause", "values", "reaction"}
    assert first["cause"] == "encoder_jump" and first["reaction"].startswith("safe state hold")
    assert 12.0 <= first["time_s"] == written["first_event_s"] <= 12.05 and first["values"]
    figures = written["fault"]
    assert figures["fault"] == "encoder_spike" and figures["fault_start_s"] == 12.0
    assert figures["detection_ms"] == pytest.approx(1e3 * (first["time_s"] - 12.0))
    assert figures["safe_state"] == "hold" and figures["safe_state_ticks_after_detection"] == 0.0
    log = RunLog.load_npz(tmp_path / record["folder"] / "log.npz")  # the safe state, independently: valves closed
    row = int(np.searchsorted(log.time, first["time_s"] - 1e-9))
    assert np.all(log.duties[row:-1] == 0.0) and np.any(log.duties[row - 1] != 0.0)


def test_a_run_without_events_says_so(tmp_path):
    record = execute("nominal_sine", "pid", tmp_path, duration=0.5, figures=False)
    written = json.loads((tmp_path / record["folder"] / "metrics.json").read_text())
    assert written["supervised"] is True and written["events"] == [] and written["event_count"] == 0
    assert written["first_event_s"] is None and "fault" not in written


# ---- events on the plots ----
def test_every_event_is_marked_and_each_cause_has_one_legend_entry():
    events = [event(1.0, "pressure_rise", "safe state brace"), event(1.02, "pressure_ceiling", "already in safe state brace"),
              event(1.5, "pressure_rise", "already in safe state brace")]
    ax = Figure().add_subplot()
    plots.mark_events(ax, events, (0.0, 3.0))
    lines = [line for line in ax.get_lines() if len(line.get_xdata()) == 2 and line.get_xdata()[0] == line.get_xdata()[1]]
    assert sorted(float(line.get_xdata()[0]) for line in lines) == [1.0, 1.02, 1.5]
    _, labels = ax.get_legend_handles_labels()
    assert labels == ["event: pressure_rise -> brace", "event: pressure_ceiling"]
    texts = [t.get_text() for t in ax.texts]
    assert texts == ["pressure_rise\npressure_ceiling", "pressure_rise"]  # events 20 ms apart share one label


def test_run_figures_and_the_comparison_carry_the_events(tmp_path):
    log = make_log(300, events=[event(1.0)])
    written = plots.plot_run(log, tmp_path, "synthetic", 6.0)
    assert set(written) == {"tracking", "error", "pressures", "forces", "duties"}
    path = plots.plot_comparison({"pid": log, "ff_pid": make_log(300)}, tmp_path / "comparison.png", "synthetic")
    assert path.stat().st_size > 0


# ---- fault figures and verdicts on synthetic logs ----
def scenario_with_fault(start: float = 1.0):
    """The shipped encoder-spike scenario with its fault moved to `start` s."""
    scenario = load_scenario("sine_encoder_spike")
    fault = dataclasses.replace(scenario.faults[0], start=start, end=start + 0.01)
    return dataclasses.replace(scenario, faults=(fault,))


def test_fault_figures_measure_the_delay_to_the_safe_state():
    duties = np.full((300, 2), 0.02)
    duties[103:] = 0.0  # detection at row 100 (1.00 s), valves closed from row 103: 3 ticks late
    log = make_log(300, events=[event(1.0)], duties=duties)
    f = fault_figures(log, scenario_with_fault())
    assert f["detection_ms"] == pytest.approx(0.0) and f["safe_state"] == "hold"
    assert f["safe_state_ticks_after_detection"] == 3.0
    assert fault_table.verdicts(f)["safe_state"] is False
    duties[101:] = 0.0
    assert fault_table.verdicts(fault_figures(make_log(300, events=[event(1.0)], duties=duties),
                                              scenario_with_fault()))["safe_state"] is True


def test_an_escalation_is_reported_after_the_safe_state_it_started_from():
    log = make_log(300, events=[event(1.0, "pressure_rise", "safe state hold, watching PMA 0 for a runaway"),
                                event(1.02, "pressure_runaway", "escalated from hold to brace")])
    f = fault_figures(log, scenario_with_fault())
    assert f["safe_state"] == "hold" and f["escalations"] == ["brace at +20 ms"]
    assert fault_table._safe_state(f) == "hold, then brace at +20 ms"


def test_an_event_before_the_fault_is_a_false_alarm_not_a_detection():
    log = make_log(300, events=[event(0.5), event(1.2, "encoder_jump", "already in safe state hold")])
    f = fault_figures(log, scenario_with_fault())
    assert f["events_before_fault"] == 1 and f["detection_ms"] == pytest.approx(200.0)
    assert fault_table.verdicts(f)["detection"] is False


def test_a_run_that_ends_before_the_fault_has_no_detection_to_judge(tmp_path):
    record = execute("sine_encoder_spike", "pid", tmp_path, duration=2.0, figures=False)
    assert record["fault"]["fault_reached"] is False and fault_table.verdicts(record["fault"])["detection"] is None
    text = "\n".join(fault_table.fault_section(tmp_path, ["sine_encoder_spike"], ["pid"], [record], []))
    assert "the run ended before the fault" in text and "Not detected" not in text


def test_pressure_and_knee_verdicts_follow_the_limits():
    pressures = np.full((300, 2), 1.5)
    pressures[200, 1] = 6.0001
    knee = np.zeros(300)
    knee[250] = SafetySettings().knee_max + SafetySettings().knee_margin + 1e-3
    f = fault_figures(make_log(300, events=[event(1.0)], pressures=pressures, knee=knee), scenario_with_fault())
    v = fault_table.verdicts(f)
    assert v["pressure"] is False and v["knee"] is False
    assert f["peak_pressure_bar"] == 6.0001


def test_safe_state_duties_as_specified():
    s = SafetySettings()
    assert safe_state_duties("hold", (0.0, 0.0), (1.0, 1.0), s)
    assert not safe_state_duties("hold", (0.0, 0.01), (1.0, 1.0), s)
    assert safe_state_duties("hold", (-1.0, 0.0), (6.0, 1.0), s)  # the ceiling guard, toward safety
    assert not safe_state_duties("hold", (-1.0, 0.0), (3.0, 1.0), s)
    assert safe_state_duties("vent", (-s.vent_duty, -s.vent_duty), (1.0, 1.0), s)
    assert safe_state_duties("brace", (1.0, -1.0), (1.0, 1.0), s) and not safe_state_duties("brace", (1.0, 1.0), (1.0, 1.0), s)
    assert not safe_state_duties("", (0.0, 0.0), (1.0, 1.0), s)


def test_every_sensor_fault_is_either_detectable_in_time_or_declared_with_a_reason():
    kinds = set(fault_table.sensor_fault_kinds())
    assert {"encoder_freeze", "encoder_dropout", "load_cell_nan", "pressure_sensor_fail"} <= kinds
    fast = set(fault_table.detectable_within_target())
    slow = set(fault_table.slow_sensor_faults())
    assert fast | slow == kinds and not fast & slow
    assert all(len(reason) > 80 and "{" not in reason for reason in (*fault_table.slow_sensor_faults().values(),
                                                                     *fault_table.undetectable_faults().values()))


def test_the_table_marks_failed_and_unwritten_runs_as_lost(tmp_path):
    record = execute("sine_encoder_spike", "pid", tmp_path, duration=12.1, figures=False)
    (tmp_path / record["folder"] / "log.csv").unlink()
    failure = {"scenario": "sine_encoder_spike", "controller": "ff_pid", "type": "PhysicallyImpossibleState",
               "message": "boom"}
    text = "\n".join(fault_table.fault_section(tmp_path, ["sine_encoder_spike"], CONTROLLERS, [record], [failure]))
    rows = [line for line in text.splitlines() if line.startswith("| `sine_encoder_spike`")]
    assert len(rows) == 2
    assert "**missing: log.csv**" in rows[0] and "**run failed: PhysicallyImpossibleState: boom**" in rows[1]
    assert "nothing lost 0/2" in text


# ---- the fault set (CI) ----
@pytest.fixture(scope="module")
def fault_set(tmp_path_factory):
    out = tmp_path_factory.mktemp("faults")
    result = run_paper(out, sets="faults", workers=2, figures=False, with_gain_study=False, backend="native",
                       stream=None)
    runs = {}
    for record in result.records:
        scenario = load_scenario(record["scenario"])
        runs[(record["scenario"], record["controller"])] = (scenario, record,
                                                            RunLog.load_npz(out / record["folder"] / "log.npz"))
    return out, result, runs


@pytest.mark.slow
def test_fault_set_every_run_completed_and_was_written(fault_set):
    out, result, runs = fault_set
    names = set_scenarios("faults")
    assert len(names) >= 40 and not result.failures
    assert set(runs) == {(n, c) for n in names for c in CONTROLLERS}
    for (name, controller), (scenario, record, log) in runs.items():
        for file in ("log.npz", "log.csv", "metrics.json"):
            assert (out / record["folder"] / file).stat().st_size > 0, (name, controller, file)
        assert log.time[-1] == pytest.approx(scenario.run.duration_s, abs=1e-6), (name, controller)
        assert fault_table.check_written(out, record) == "", (name, controller)
    report = (out / "REPORT.md").read_text()
    assert sum(1 for line in report.splitlines() if line.startswith("| `") and "` at " in line) == len(runs)
    assert "## Targets" not in report and "## Beyond the paper" not in report and "Not run (`--set faults`)" in report


@pytest.mark.slow
def test_fault_set_safe_state_within_two_ticks_of_detection(fault_set):
    late = {}
    for key, (scenario, record, log) in fault_set[2].items():
        f = record["fault"]
        if f["detected"]:
            ticks = f["safe_state_ticks_after_detection"]
            if ticks is None or not ticks <= fault_table.SAFE_STATE_TARGET_TICKS:  # NaN: never applied
                late[key] = ticks
    assert not late, late


@pytest.mark.slow
def test_fault_set_peak_pressure_never_above_the_ceiling(fault_set):
    above = {}
    for (name, controller), (scenario, record, log) in fault_set[2].items():
        peak = float(np.max(log.pressures_bar))  # the twin's true pressures
        assert record["fault"]["peak_pressure_bar"] == peak
        if peak > scenario.safety.pressure_ceiling:
            above[(name, controller)] = peak
    assert not above, f"runs above the ceiling: {above}"


@pytest.mark.slow
def test_fault_set_knee_within_soft_limits_plus_margin(fault_set):
    outside = {}
    for key, (scenario, record, log) in fault_set[2].items():
        s = scenario.safety
        low, high = s.knee_min - s.knee_margin, s.knee_max + s.knee_margin
        inside = bool(np.all((log.knee >= low) & (log.knee <= high)))
        assert record["fault"]["within_limits"] is inside
        if not inside:
            outside[key] = (math.degrees(log.knee.min()), math.degrees(log.knee.max()))
    assert not outside, outside


@pytest.mark.slow
def test_fault_set_sensor_faults_detected_within_50_ms(fault_set):
    must = set(fault_table.detectable_within_target())
    checked, slow = 0, {}
    for key, (scenario, record, log) in fault_set[2].items():
        fault = scenario.faults[0]
        if fault.kind not in must:
            continue
        checked += 1
        after = [e["time_s"] for e in log.events if e["time_s"] >= fault.start - 1e-9]
        early = [e["time_s"] for e in log.events if e["time_s"] < fault.start - 1e-9]
        delay_ms = 1e3 * (after[0] - fault.start) if after else math.inf
        if early or delay_ms > fault_table.DETECTION_TARGET_MS:
            slow[key] = (early, delay_ms)
    assert checked >= 2 * len(must) and not slow, slow


@pytest.mark.slow
def test_fault_set_undetected_faults_are_the_declared_ones(fault_set):
    undetected = {scenario.faults[0].kind for scenario, record, log in fault_set[2].values() if not log.events}
    assert undetected <= set(fault_table.undetectable_faults()), undetected
    report = (fault_set[0] / "REPORT.md").read_text()
    assert all(f"`{kind}` (" in report for kind in undetected)


@pytest.mark.slow
def test_the_fault_pages_results_are_this_fault_set(fault_set):
    """docs/faults.md's fault table is generated from this set's runs (issue 24): when a change
    moves a figure, this fails until `make results` rewrites the page."""
    from hurex_mj.analysis.fault_table import check_written
    from hurex_mj.analysis.results_pages import FAULTS_BEGIN, FAULTS_END, fault_results_markdown

    readme = Path(__file__).resolve().parents[2] / "docs" / "faults.md"
    if not readme.is_file():
        pytest.skip("not run from a source checkout")
    out, result, _ = fault_set
    block = readme.read_text(encoding="utf-8").split(FAULTS_BEGIN, 1)[1].split(FAULTS_END, 1)[0].strip()
    fresh = fault_results_markdown(result.records, lambda record: check_written(out, record))
    assert fresh == block, "docs/faults.md's fault results are stale: run `make results`"
