"""Metrics on synthetic logs with known answers; targets and report rendering on synthetic records."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hurex_mj.analysis import metrics
from hurex_mj.analysis.targets import evaluate_targets
from hurex_mj.core.files import json_safe
from hurex_mj.core.units import AIR_DENSITY_NORMAL_KG_M3
from hurex_mj.experiments.sets import paper_set
from hurex_mj.sim.runlog import RunLog

DT = 0.01
AMPLITUDE = math.radians(10.0)
PERIOD = 20.0


def make_log(knee, reference, *, t=None, knee_measured=None, duties=None, pressures=None, air=None, compute=None) -> RunLog:
    t = np.arange(len(reference)) * DT if t is None else t
    n = len(t)
    return RunLog(time=t, reference=np.asarray(reference, float), knee=np.asarray(knee, float),
                  knee_measured=np.asarray(knee if knee_measured is None else knee_measured, float),
                  knee_velocity=np.zeros(n), hip=np.zeros(n),
                  pressures_bar=np.ones((n, 2)) if pressures is None else pressures,
                  cable_forces=np.full((n, 2), 300.0),
                  duties=np.zeros((n, 2)) if duties is None else duties,
                  air_used=np.zeros(n) if air is None else air,
                  compute_time=np.full(n, 2e-5) if compute is None else compute)


def sine_log(lag: float, cycles: int = 3) -> RunLog:
    t = np.arange(int(round(cycles * PERIOD / DT)) + 1) * DT
    w = 2.0 * math.pi / PERIOD
    return make_log(AMPLITUDE * np.sin(w * (t - lag)), AMPLITUDE * np.sin(w * t), t=t)


@pytest.mark.parametrize("lag", [0.0, 0.013, 0.1, -0.25, 1.0])
def test_shifted_sine_has_known_lag_rmse_and_max(lag):
    log = sine_log(lag)
    w = 2.0 * math.pi / PERIOD
    # sin(w(t - lag)) - sin(wt) = -2 sin(w lag / 2) cos(wt - w lag / 2)
    expected_max = math.degrees(2.0 * AMPLITUDE * abs(math.sin(w * lag / 2.0)))
    assert metrics.phase_lag_s(log) == pytest.approx(lag, abs=1e-4)
    assert metrics.rmse_deg(log) == pytest.approx(expected_max / math.sqrt(2.0), rel=2e-3, abs=1e-9)
    assert metrics.max_abs_error_deg(log) == pytest.approx(expected_max, rel=1e-3, abs=1e-9)


def test_constant_offset():
    n = 501
    reference = np.linspace(0.0, 0.2, n)
    log = make_log(reference + math.radians(0.3), reference)
    assert metrics.rmse_deg(log) == pytest.approx(0.3)
    assert metrics.max_abs_error_deg(log) == pytest.approx(0.3)
    assert metrics.mean_error_deg(log) == pytest.approx(0.3)


def test_error_is_on_the_true_knee_not_the_measurement():
    t = np.arange(1001) * DT
    reference = AMPLITUDE * np.sin(t)
    noisy = reference + np.random.default_rng(0).normal(0.0, 0.01, t.size)
    log = make_log(reference, reference, knee_measured=noisy)
    assert metrics.rmse_deg(log) == 0.0
    assert metrics.max_abs_error_deg(log) == 0.0


def test_window_start():
    t = np.arange(1001) * DT
    knee = np.where(t < 2.0, math.radians(1.0), 0.0)
    log = make_log(knee, np.zeros_like(t), t=t)
    assert metrics.rmse_deg(log, start=2.0) == 0.0
    assert metrics.max_abs_error_deg(log) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="start"):
        metrics.rmse_deg(log, start=100.0)


def test_lag_of_a_constant_reference_is_nan():
    log = make_log(np.full(100, 0.1), np.zeros(100))
    assert math.isnan(metrics.phase_lag_s(log))


def test_air_in_grams_and_normal_litres():
    n = 101
    log = make_log(np.zeros(n), np.zeros(n), air=np.linspace(0.0005, 0.0025, n))  # 2 g over the run
    assert metrics.air_used_g(log) == pytest.approx(2.0)
    assert metrics.air_used_nl(log) == pytest.approx(2.0 / AIR_DENSITY_NORMAL_KG_M3)


def test_valve_reversals_ignore_the_dead_band():
    flexor = [0.5, 0.003, -0.5, -0.3, 0.0, 0.4, 0.6, -0.003, 0.5]   # + - + : 2 reversals
    extensor = [0.1, -0.1, 0.1, -0.1, 0.1, -0.1, 0.1, -0.1, 0.1]  # 8 reversals
    duties = np.column_stack([flexor, extensor])
    log = make_log(np.zeros(9), np.zeros(9), duties=duties)
    assert metrics.count_reversals(np.array(flexor)) == 2
    assert metrics.count_reversals(np.array(extensor)) == 8
    assert metrics.count_reversals(np.array(extensor), deadband=0.2) == 0
    assert metrics.valve_reversals(log) == 10


def test_peak_pressure_and_tick_times():
    n = 11
    pressures = np.column_stack([np.linspace(1, 2, n), np.linspace(3, 0.5, n)])
    compute = np.full(n, 10e-6)
    compute[5] = 50e-6
    compute[-1] = 1.0  # the final row has no controller call: excluded
    log = make_log(np.zeros(n), np.zeros(n), pressures=pressures, compute=compute)
    assert metrics.peak_pressure_bar(log) == pytest.approx(3.0)
    ticks = metrics.tick_times_us(log)
    assert ticks.shape == (n - 1,)
    assert ticks.max() == pytest.approx(50.0)


def test_compute_metrics_is_strict_json_with_every_key():
    record = metrics.compute_metrics(sine_log(0.05), scenario="s", controller="c")
    for key in ("scenario", "controller", "rmse_deg", "max_abs_error_deg", "phase_lag_s", "air_used_g", "air_used_nl",
                "valve_reversals", "peak_pressure_bar", "tick_mean_us", "tick_max_us"):
        assert key in record
    json.dumps(json_safe(record), allow_nan=False)
    constant = metrics.compute_metrics(make_log(np.zeros(50), np.zeros(50)))
    assert json_safe(constant)["phase_lag_s"] is None


# ---- targets ----
def records(ff_rmse: float = 0.02, pid_rmse: float = 0.2, ff_air: float = 1.0, pid_air: float = 2.0,
            noise_air: float = 1.5, tick: float = 20.0) -> list[dict]:
    out = []
    for entry in paper_set():
        for controller, rmse, air in (("pid", pid_rmse, pid_air), ("ff_pid", ff_rmse, ff_air)):
            if controller == "ff_pid" and entry.scenario == "sine_position_noise":
                air = noise_air
            out.append({"scenario": entry.scenario, "controller": controller, "rmse_deg": rmse, "air_used_g": air,
                        "tick_mean_us": tick, "tick_p99_us": 2 * tick})
    return out


def test_targets_all_pass_on_good_records():
    results = evaluate_targets(records())
    assert results and all(r.passed for r in results), [r for r in results if not r.passed]
    assert any("nominal_sine" in r.target and "<= 0.05" in r.required for r in results)


@pytest.mark.parametrize("change, failing", [
    (dict(ff_rmse=0.3, pid_rmse=0.2), "beats PID"),
    (dict(ff_rmse=0.06, pid_rmse=1.0), "nominal_sine: FF+PID RMSE"),
    (dict(ff_rmse=0.04, pid_rmse=0.1), "PID RMSE / FF+PID RMSE"),
    (dict(ff_air=3.0, noise_air=3.0), "air <= PID air"),
    (dict(noise_air=2.5), "noiseless"),
    (dict(tick=150.0), "controller tick"),
])
def test_targets_fail_when_they_should(change, failing):
    results = evaluate_targets(records(**change))
    assert any(failing in r.target and r.passed is False for r in results)


def test_missing_runs_are_not_passes():
    results = evaluate_targets(records()[2:])
    assert any(r.passed is None and r.measured == "missing" for r in results)


# ---- pneumatic limits (saturation) ----
def test_duty_saturation_counts_ticks_not_the_final_row():
    # 11 rows = 10 ticks + the final state (its duties repeat the last tick's and are not counted)
    flexor = [1.0, 1.0, 0.5, -1.0, 0.0, 0.0, 0.998, 0.0, 0.0, 0.0, 1.0]
    extensor = [0.0, 0.0, 0.0, -0.9995, 0.999, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0]
    log = make_log(np.zeros(11), np.zeros(11), duties=np.column_stack([flexor, extensor]))
    assert metrics.duty_saturation_fractions(log) == pytest.approx([0.3, 0.2])  # ticks 0,1,3 / 3,4
    assert metrics.duty_saturation_fraction(log) == pytest.approx(0.4)  # either valve: ticks 0,1,3,4
    assert metrics.duty_saturation_fraction(log, threshold=0.5) == pytest.approx(0.6)  # + ticks 2, 6


def test_fully_saturated_and_never_saturated_runs():
    n = 21
    full = make_log(np.zeros(n), np.zeros(n), duties=np.column_stack([np.ones(n), -np.ones(n)]))
    assert metrics.duty_saturation_fraction(full) == 1.0
    idle = make_log(np.zeros(n), np.zeros(n))
    assert metrics.duty_saturation_fraction(idle) == 0.0


def test_pressure_at_supply_and_at_atmosphere():
    # 9 rows = 8 ticks + final; supply 6 bar, margin 0.05 bar
    flexor = [1.0, 5.94, 5.96, 6.0, 3.0, 3.0, 3.0, 3.0, 6.0]
    extensor = [0.0, 0.03, 0.06, 1.0, 1.0, 5.95, 1.0, 0.05, 0.0]
    log = make_log(np.zeros(9), np.zeros(9), pressures=np.column_stack([flexor, extensor]))
    assert metrics.pressure_at_supply_fraction(log, 6.0) == pytest.approx(3 / 8)  # ticks 2, 3, 5
    assert metrics.pressure_at_supply_fraction(log, 3.0) == pytest.approx(7 / 8)  # >= 2.95: all but tick 0
    assert metrics.pressure_at_atmosphere_fraction(log) == pytest.approx(3 / 8)  # ticks 0, 1, 7
    assert metrics.min_pressure_bar(log) == 0.0
    assert metrics.peak_pressure_bar(log) == 6.0
    with pytest.raises(ValueError, match=r"supply_pressure_bar = -1 .*\(0, inf\) bar"):
        metrics.pressure_at_supply_fraction(log, -1)


def test_min_pressure_and_peak_cable_force():
    n = 5
    log = make_log(np.zeros(n), np.zeros(n), pressures=np.column_stack([[2.0, 1.5, 0.7, 1.0, 2.0], np.full(n, 3.0)]))
    assert metrics.min_pressure_bar(log) == pytest.approx(0.7)
    assert metrics.peak_cable_force_n(log) == pytest.approx(300.0)


def test_compute_metrics_has_the_saturation_keys():
    n = 11
    duties = np.column_stack([np.r_[np.ones(5), np.zeros(6)], np.zeros(n)])
    pressures = np.column_stack([np.r_[np.full(2, 6.0), np.full(9, 2.0)], np.full(n, 0.01)])
    log = make_log(np.zeros(n), np.zeros(n), duties=duties, pressures=pressures)
    record = metrics.compute_metrics(log, 6.0, scenario="s", controller="c")
    assert record["duty_saturation_fraction"] == pytest.approx(0.5)
    assert record["duty_saturation_fraction_flexor"] == pytest.approx(0.5)
    assert record["duty_saturation_fraction_extensor"] == 0.0
    assert record["pressure_at_supply_fraction"] == pytest.approx(0.2)
    assert record["pressure_at_atmosphere_fraction"] == 1.0
    assert record["supply_pressure_bar"] == 6.0
    assert record["min_pressure_bar"] == pytest.approx(0.01)
    assert record["scenario"] == "s" and record["controller"] == "c"
    without = json_safe(metrics.compute_metrics(log))
    assert without["pressure_at_supply_fraction"] is None and without["supply_pressure_bar"] is None
    json.dumps(without, allow_nan=False)


def test_targets_ignore_records_outside_the_paper_set():
    slow_gait = {"scenario": "gait_walking", "controller": "pid", "rmse_deg": 20.0, "air_used_g": 9.0,
                 "tick_mean_us": 5000.0, "tick_p99_us": 9000.0}
    results = evaluate_targets(records() + [slow_gait])
    assert all(r.passed for r in results), [r for r in results if not r.passed]


def test_targets_take_roles_as_a_mapping_and_refuse_the_0_1_list_of_names():
    with pytest.raises(TypeError, match="mapping scenario name -> role.*0.1 list of names.*CHANGELOG.md"):
        evaluate_targets(records(), ["nominal_sine", "sine_position_noise"])


def test_second_half_rmse_leaves_out_the_start_up_transient():
    """A 2 deg error in the first half only: whole-run RMSE sqrt(2), second half 0."""
    n = 1001                                       # t = 0 .. 10 s, midpoint at row 500
    reference = np.zeros(n)
    knee = np.where(np.arange(n) < 500, math.radians(2.0), 0.0)
    record = metrics.compute_metrics(make_log(knee, reference))
    assert record["rmse_deg"] == pytest.approx(math.sqrt(4.0 * 500 / n))
    assert record["rmse_second_half_deg"] == 0.0


def test_the_reports_target_count_depends_on_the_physics_only(tmp_path):
    """The same physics on a quiet and on a busy machine gives the same count of targets met;
    the compute time is shown apart, with its verdict."""
    from hurex_mj.analysis.report import _paper_sections
    from hurex_mj.analysis.targets import paper_roles

    def sections(tick: float) -> list[str]:
        return _paper_sections(tmp_path, paper_roles(), ("pid", "ff_pid"), records(tick=tick))

    quiet, busy = sections(20.0), sections(150.0)
    heading = [s for s in quiet if s.startswith("## Targets")]
    assert heading and heading == [s for s in busy if s.startswith("## Targets")]
    count = heading[0].split(": ")[1].split()[0]
    physics = [t for t in evaluate_targets(records()) if not t.benchmark]
    assert count == f"{len(physics)}/{len(physics)}"
    assert quiet[-1].startswith("| target |") and "controller tick" in quiet[-1] and "FAIL" not in quiet[-1]
    assert "FAIL" in busy[-1] and "controller tick" in busy[-1]


def _walking_log(lag: float, stride: float = 1.1, duration: float = 10.0, transient: float = 0.0) -> RunLog:
    """A gait-like periodic reference (two harmonics) and a knee `lag` s late, held at the
    start angle for the first `transient` s (a start-up transient)."""
    t = np.arange(int(round(duration / DT)) + 1) * DT
    w = 2.0 * math.pi / stride

    def gait(s):
        return AMPLITUDE * (np.sin(w * s) + 0.4 * np.sin(2.0 * w * s + 0.7))
    knee = gait(t - lag)
    knee[t < transient] = gait(0.0)
    return make_log(knee, gait(t), t=t)


def test_the_lag_on_a_periodic_reference_is_the_smallest_shift_not_one_a_period_away():
    # the start-up transient sits outside the overlap of a shift by one period, which then
    # fits better than the true small lag: the lag must not alias to it (issue 26 item 16)
    log = _walking_log(0.03, transient=1.1)
    assert metrics.phase_lag_s(log) == pytest.approx(0.03, abs=0.02)
    assert metrics.reference_period_s(log) == pytest.approx(1.1, abs=DT)
    assert metrics.phase_lag_s(_walking_log(-0.04, transient=1.1)) == pytest.approx(-0.04, abs=0.02)
    assert metrics.phase_lag_s(_walking_log(0.2)) == pytest.approx(0.2, abs=1e-4)


def test_a_lag_of_half_a_period_has_no_sign_and_is_nan():
    assert math.isnan(metrics.phase_lag_s(_walking_log(0.55)))


def test_a_reference_that_does_not_repeat_has_no_period_and_keeps_the_wide_search():
    t = np.arange(801) * DT
    step = np.where(t >= 1.0, AMPLITUDE, 0.0)
    smooth = AMPLITUDE * np.clip((t - 1.0) / 0.5, 0.0, 1.0)
    assert math.isnan(metrics.reference_period_s(make_log(step, step, t=t)))
    assert metrics.phase_lag_s(make_log(np.interp(t - 0.3, t, smooth), smooth, t=t)) == pytest.approx(0.3, abs=1e-3)
    assert math.isnan(metrics.reference_period_s(make_log(np.zeros(50), np.zeros(50))))


def test_metrics_declares_every_key_of_compute_metrics_in_order():
    record = metrics.compute_metrics(sine_log(0.05), supply_pressure_bar=6.0, scenario="s")
    assert tuple(record)[1:] == metrics.METRICS
    assert set(metrics.EVENT_NUMBERS) <= set(metrics.event_metrics(make_log(np.zeros(5), np.zeros(5))))
