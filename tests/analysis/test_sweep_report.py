"""SWEEP.md's numbers: per-controller statistics, the smallest sufficient value of an axis, the table's columns."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from hurex_mj.analysis.sweep_report import answer, summary
from hurex_mj.analysis.sweep_table import columns, rows
from hurex_mj.core.toml_text import dumps

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib


def _row(case: str, controller: str, rmse: float | None, **values) -> dict:
    ok = rmse is not None
    return {"case": case, "controller": controller, **values, "status": "ok" if ok else "failed",
            "error_type": "" if ok else "PhysicallyImpossibleState", "error": "" if ok else "boom",
            "rmse_deg": rmse, "air_used_g": None if not ok else 2.0 * rmse, "peak_pressure_bar": 3.0 if ok else None,
            "supply_pressure_bar": 6.0 if ok else None}


def test_summary_statistics_count_a_failed_run_as_not_within() -> None:
    rmse = [k / 10 for k in range(1, 11)]  # 3 / 10 == 0.3 exactly
    table = [_row(f"case-{k:05d}", "ff_pid", v) for k, v in enumerate(rmse)] + [_row("case-00010", "ff_pid", None)]
    s = summary(table, "ff_pid", 0.3)
    assert (s["runs"], s["failed"]) == (11, 1)
    assert s["rmse_deg_median"] == pytest.approx(np.median(rmse))
    assert s["rmse_deg_p95"] == pytest.approx(np.percentile(rmse, 95))
    assert s["rmse_deg_worst"] == pytest.approx(1.0) and s["air_used_g_worst"] == pytest.approx(2.0)
    assert s["within_fraction"] == pytest.approx(3 / 11)  # 0.1, 0.2, 0.3 of 11 runs
    assert s["supply_margin_bar"] == pytest.approx(3.0)
    assert math.isnan(summary(table, "pid", 0.3)["rmse_deg_median"])


def test_the_answer_is_the_smallest_value_from_which_every_larger_one_meets_the_threshold() -> None:
    a = "nominal.valve_area_max_m2"
    s = "reference.stride_period_s"
    table = [
        # stride 2: meets at 4 and 8, but 2 met once by chance below a failing 3: the answer is 4
        *[_row(f"c{k}", "ff_pid", v, **{a: area, s: 2.0}) for k, (area, v) in
          enumerate([(1.0, 5.0), (2.0, 1.5), (3.0, 2.5), (4.0, 1.0), (8.0, 0.5)])],
        # stride 16: every area meets
        *[_row(f"d{k}", "ff_pid", 0.1, **{a: area, s: 16.0}) for k, area in enumerate([1.0, 2.0, 3.0, 4.0, 8.0])],
        # stride 1: none does; the PID's runs are not looked at
        *[_row(f"e{k}", "ff_pid", 9.0, **{a: area, s: 1.0}) for k, area in enumerate([1.0, 8.0])],
        _row("f", "pid", 0.01, **{a: 1.0, s: 1.0}),
    ]
    found = answer(table, [a, s], {"axis": a, "controller": "ff_pid", "metric": "rmse_deg", "at_most": 2.0})
    assert [(r[s], r["smallest"]) for r in found] == [(1.0, None), (2.0, 4.0), (16.0, 1.0)]
    assert found[1]["air_used_g"] == pytest.approx(2.0) and found[1]["supply_margin_bar"] == pytest.approx(3.0)
    assert found[0]["best"] == 9.0


def test_table_rows_carry_the_swept_values_and_every_metric() -> None:
    records = [{"case": "case-00000", "controller": "pid", "hash": "ab", "values": {"plant.shank_mass_scale": 0.5},
                "status": "ok", "wall_s": 1.0, "error": None, "metrics": {"rmse_deg": 0.2, "air_used_g": 1.0}},
               {"case": "case-00001", "controller": "pid", "hash": "cd", "values": {"plant.shank_mass_scale": 1.5},
                "status": "failed", "wall_s": 0.5, "metrics": None,
                "error": {"type": "PhysicallyImpossibleState", "message": "x", "physically_impossible": True}}]
    table = rows(records, ["plant.shank_mass_scale"])
    assert columns(table)[:4] == ["case", "controller", "plant.shank_mass_scale", "status"]
    assert columns(table)[-2:] == ["wall_s", "hash"]
    assert table[0]["rmse_deg"] == 0.2 and "rmse_deg" not in table[1] and table[1]["physically_impossible"]


def test_toml_text_reads_back_identically() -> None:
    data = {"name": "case-00001", "tags": ["a", "b"], "reference": {"kind": "sine", "amplitude_deg": 10.0},
            "plant": {"shank_mass_scale": 1.0118216247002567, "valve_area_max_m2": 2e-6},
            "controller": {"force_kp": 0.01, "pid": {"stiffness": 30.0}}, "valves": {"area_scale": [0.8, 0.8]},
            "disturbance": [{"kind": "torque_pulse", "peak_nm": -2.5}, {"kind": "constant_torque", "torque_nm": 1.0}],
            "run": {"seed": 4294967295, "end_s": math.inf, "flag": True, "text": 'say "hi"\n'}}
    assert tomllib.loads(dumps(data, "# a header")) == data
    assert dumps(data, "# a header").startswith("# a header\n")


def test_the_summary_counts_the_runs_the_supervisor_acted_in() -> None:
    from hurex_mj.analysis.sweep_report import _events_line

    quiet = dict(supervised=True, event_count=0, first_event_cause="")
    table = [_row("case-00000", "pid", 0.2, **quiet), _row("case-00001", "pid", 0.2, supervised=True, event_count=2,
                                                             first_event_cause="knee_soft_limit"),
             _row("case-00000", "ff_pid", 0.1, **quiet), _row("case-00001", "ff_pid", None)]
    assert _events_line(table, ["pid", "ff_pid"]) == (
        "Safety supervisor events (runs in which it acted): PID 1 of 2 (first causes: `knee_soft_limit`); "
        "FF+PID 0 of 1.")
    assert _events_line([_row("case-00000", "pid", 0.2)], ["pid"]).startswith("Safety supervisor: off")


def test_a_combination_without_a_run_at_every_value_of_the_axis_is_not_answered() -> None:
    """A partial sweep (issue 24): only the smallest valve of a stride ran, and it failed the
    threshold; the answer must not say that no valve works for that stride."""
    a, s = "nominal.valve_area_max_m2", "reference.stride_period_s"
    table = [_row("c0", "ff_pid", 5.0, **{a: 1.0, s: 1.1}),
             *[_row(f"d{k}", "ff_pid", v, **{a: area, s: 16.0}) for k, (area, v) in enumerate([(1.0, 3.0), (2.0, 1.0)])]]
    spec = {"axis": a, "controller": "ff_pid", "metric": "rmse_deg", "at_most": 2.0}
    assert [(r[s], r["smallest"]) for r in answer(table, [a, s], spec)] == [(1.1, None), (16.0, 2.0)]
    complete = answer(table, [a, s], {**spec, "values": (1.0, 2.0)})
    assert [(r[s], r["smallest"]) for r in complete] == [(16.0, 2.0)]
