"""The bridge's real-time benchmark: its figures' structure, and its lockstep runs are ``hurex-mj run``'s.

The benchmark is run once for the module with a tiny duration (each served run is two
fresh processes, ``hurex-mj serve`` and ``hurex-mj drive``). Its timing figures depend on
the machine's load, so only their presence and counts are checked, never their values.
"""

from __future__ import annotations

import json

import pytest

from hurex_mj import cli
from hurex_mj.bridge import benchmark
from hurex_mj.core.files import write_json
from hurex_mj.sim.scenario import load_scenario, make_controller

#: Simulated seconds per served run: 10 ticks at 100 Hz, 100 at 1 kHz.
TINY = 0.1


@pytest.fixture(scope="module")
def figures(tmp_path_factory) -> dict:
    return benchmark.run_benchmark(TINY, tmp_path_factory.mktemp("bench-bridge"))


def _ticks(figures: dict, case: benchmark.Case) -> int:
    scenario = figures["cases"][case.rate]["scenario"]
    return round(TINY / make_controller(load_scenario(scenario), benchmark.CONTROLLER).sample_time)


def test_every_rate_runs_in_both_clocks_to_the_end(figures):
    assert set(figures["cases"]) == {case.rate for case in benchmark.CASES} == {"100 Hz", "1 kHz"}
    for case in benchmark.CASES:
        figures_of_case = figures["cases"][case.rate]
        assert figures_of_case["sample_time_s"] == {"100 Hz": 0.01, "1 kHz": 0.001}[case.rate]
        for clock in benchmark.CLOCKS:
            run = figures_of_case[clock]
            assert run["ticks_planned"] == _ticks(figures, case), (case, clock)
            assert run["ended"] == "done" and run["ticks_run"] == run["ticks_planned"], (case, clock, run)
            assert run["exit"] == {"server": 0, "client": 0}, (case, clock)
            assert run["load_1min"]["before"] >= 0.0 and run["load_1min"]["after"] >= 0.0
            for key in ("held_ticks", "missed_ticks", "dropped_total", "event_count", "commands_accepted"):
                assert isinstance(run[key], int) and run[key] >= 0, (case, clock, key)
            assert run["ticks_per_s"] > 0.0
        lockstep, realtime = figures_of_case["lockstep"], figures_of_case["realtime"]
        assert lockstep["commands_accepted"] == lockstep["ticks_planned"]  # lockstep waits for every command
        assert lockstep["held_ticks"] == lockstep["missed_ticks"] == lockstep["dropped_total"] == 0
        assert lockstep["latency_us"]["count"] == lockstep["ticks_planned"]
        assert lockstep["period_jitter_us"] == {"count": 0}  # no wall-clock period in lockstep
        jitter = realtime["period_jitter_us"]
        assert 0 < jitter["count"] <= realtime["ticks_planned"] - 1
        assert 0.0 <= jitter["median"] <= jitter["p99"] <= jitter["max"]
        assert figures_of_case["rmse_ratio"] == pytest.approx(realtime["rmse_deg"] / lockstep["rmse_deg"])


@pytest.mark.parametrize("case", benchmark.CASES, ids=lambda case: case.rate)
def test_the_lockstep_rmse_is_that_of_hurex_mj_run(figures, case, tmp_path):
    out = tmp_path / "run"
    scenario = load_scenario(figures["cases"][case.rate]["scenario"])
    assert cli.main(["run", str(scenario.source), "--controller", benchmark.CONTROLLER, "--duration", repr(TINY),
                     "--no-figures", "--out", str(out)]) == 0
    record = json.loads((out / scenario.name / benchmark.CONTROLLER / "metrics.json").read_text())
    assert figures["cases"][case.rate]["lockstep"]["rmse_deg"] == record["rmse_deg"]


def test_the_targets_are_the_issues_at_100_hz(figures):
    targets = figures["targets"]
    assert targets["rate"] == "100 Hz"
    jitter, ratio = targets["p99_jitter_us"], targets["rmse_ratio"]
    assert jitter["target"] == 1000.0 and ratio["target"] == 1.10
    assert jitter["value"] == figures["cases"]["100 Hz"]["realtime"]["period_jitter_us"]["p99"]
    assert jitter["met"] == (jitter["value"] <= 1000.0) and ratio["met"] == (ratio["value"] <= 1.10)


def test_the_table_has_a_row_per_run_and_the_json_round_trips(figures, tmp_path):
    table = benchmark.format_table(figures)
    for rate in ("100 Hz", "1 kHz"):
        for clock in benchmark.CLOCKS:
            assert f"| {rate} | {clock} |" in table
    assert "issue 21's targets at 100 Hz" in table and "time.sleep(1 ms)" in table
    path = write_json(tmp_path / "bridge.json", figures)
    assert json.loads(path.read_text())["cases"]["1 kHz"]["lockstep"]["ticks_planned"] == 100


def test_the_1_khz_case_is_the_nominal_sine_with_a_1_ms_period(figures):
    nominal, variant = (load_scenario(figures["cases"][rate]["scenario"]) for rate in ("100 Hz", "1 kHz"))
    assert nominal.name == "nominal_sine" and variant.name == "nominal_sine_1khz"
    assert variant.reference_options == nominal.reference_options and variant.plant == nominal.plant
    assert make_controller(variant, "pid").sample_time == make_controller(variant, "ff_pid").sample_time == 0.001


def test_a_variant_of_a_scenario_with_a_controller_table_is_refused(tmp_path):
    case = benchmark.Case("1 kHz", "muscle_physical_identified", 0.001, "_1khz")
    with pytest.raises(benchmark.BenchmarkError, match="has a \\[controller\\] table already"):
        benchmark.scenario_file(case, tmp_path)


def test_the_timer_figures_are_ordered():
    sleep = benchmark.sleep_overshoot(samples=20, request=0.0005)
    assert sleep["count"] == 20 and sleep["request_us"] == 500.0
    assert sleep["median"] <= sleep["p99"] <= sleep["max"]


@pytest.mark.parametrize("argv", [["--duration", "0"], ["--duration", "-1"], ["--json", ""]])
def test_bench_bridge_rejects_bad_flags_before_measuring(argv, capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["bench-bridge", *argv])
    assert exit_info.value.code == 2
    assert "error" in capsys.readouterr().err


def test_bench_bridge_refuses_a_folder_as_its_json_before_measuring(tmp_path, capsys):
    assert cli.main(["bench-bridge", "--json", str(tmp_path), "--out", str(tmp_path / "runs")]) == 2
    assert "is a folder" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()
