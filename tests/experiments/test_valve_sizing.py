"""The valve-sizing answer on a tiny grid: with FF+PID a bigger valve never tracks worse at the same stride."""

from __future__ import annotations

from pathlib import Path

from hurex_mj.analysis.sweep_report import answer
from hurex_mj.analysis.sweep_table import read_parquet
from hurex_mj.experiments.sweep.backends import LocalBackend
from hurex_mj.experiments.sweep.run import run_sweep
from hurex_mj.experiments.sweep.spec import load_sweep

TINY = """
base = "gait_walking"
controllers = ["ff_pid"]
[scenario.reference]
cycles = 1.0
[scenario.safety]
enabled = false
[design]
kind = "grid"
[[axis]]
key = "nominal.valve_area_max_m2"
low = 1.0e-6
high = 3.2e-5
count = 4
spacing = "log"
[[axis]]
key = "reference.stride_period_s"
values = [2.0, 4.0]
[answer]
axis = "nominal.valve_area_max_m2"
controller = "ff_pid"
at_most = 2.0
"""


def test_a_bigger_valve_never_tracks_worse(tmp_path: Path) -> None:
    """Monotone within the metric's noise: once a valve no longer saturates, the RMSE levels
    off at the feedback's floor (the force PID's gains are per unit of valve area, so the
    loop gain does not grow with the valve), and there it moves by a few percent either way
    (the duty's quantisation to the valve's open area and the run's start-up transient);
    10 % + 0.01 deg is that allowance. Below it, a valve too small to follow the gait is
    saturated and tracks much worse. The PID alone is not monotone at walking speed and is
    not tested here (SWEEP.md of the shipped study shows it)."""
    spec_path = tmp_path / "tiny.toml"
    spec_path.write_text(TINY, encoding="utf-8")
    spec = load_sweep(spec_path)
    run_sweep(spec, tmp_path / "out", backend=LocalBackend(workers=2))
    rows = read_parquet(tmp_path / "out" / "results.parquet")
    assert len(rows) == 8 and all(r["status"] == "ok" for r in rows)
    for stride in (2.0, 4.0):
        line = sorted((r["nominal.valve_area_max_m2"], r["rmse_deg"], r["duty_saturation_fraction"]) for r in rows
                      if r["reference.stride_period_s"] == stride)
        for (_, small, _), (_, big, _) in zip(line, line[1:]):
            assert big <= 1.1 * small + 0.01, (stride, line)
        assert line[-1][1] < 0.5 * line[0][1], "the largest valve should track far better than the smallest"
        assert line[0][2] > 0.5 > line[-1][2], "the smallest valve saturates, the largest does not"
    # the slower stride needs no bigger valve than the faster one
    found = {r["reference.stride_period_s"]: r["smallest"] for r in answer(rows, spec.keys, vars(spec.answer))}
    assert found[4.0] is not None and (found[2.0] is None or found[4.0] <= found[2.0]), found
    report = (tmp_path / "out" / "SWEEP.md").read_text(encoding="utf-8")
    assert "Smallest `nominal.valve_area_max_m2`" in report
