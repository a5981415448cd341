"""Sweeps end to end: both backends, the table, resume after a failing case, an interrupt or a killed worker."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hurex_mj.analysis.sweep_table import read_parquet
from hurex_mj.cli.app import run_command
from hurex_mj.experiments.sweep import task as sweep_task
from hurex_mj.experiments.sweep.backends import LocalBackend, RayBackend
from hurex_mj.experiments.sweep.design import design_points
from hurex_mj.experiments.sweep.run import run_file, run_sweep
from hurex_mj.experiments.sweep.spec import load_sweep
from hurex_mj.experiments.sweep.task import run_group
from hurex_mj.plant.twin import PhysicallyImpossibleState

GRID = """
base = "nominal_sine"
controllers = ["pid", "ff_pid"]
[scenario.run]
duration_s = 2.0
[design]
kind = "grid"
[[axis]]
key = "plant.shank_mass_scale"
values = [0.5, 1.5]
[[axis]]
key = "sensors.knee_noise_deg"
low = 0.0
high = 0.5
count = 2
"""
RANDOM = """
base = "nominal_sine"
controllers = ["pid", "ff_pid"]
[scenario.run]
duration_s = 2.0
[design]
kind = "latin_hypercube"
cases = 3
seed = 4
[[axis]]
key = "plant.knee_friction_scale"
low = 0.5
high = 1.5
[[axis]]
key = "run.seed"
distribution = "integer"
low = 0
high = 1000
"""


def _spec(tmp_path: Path, text: str, name: str = "small.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return load_sweep(path)


def _check_table(out: Path, spec) -> list[dict]:
    rows = read_parquet(out / "results.parquet")
    points = design_points(spec)
    assert len(rows) == len(points) * len(spec.controllers)
    assert {(r["case"], r["controller"]) for r in rows} == {(f"case-{n:05d}", c) for n in range(len(points))
                                                            for c in spec.controllers}
    for r in rows:
        point = points[int(r["case"].split("-")[1])]
        assert {k: r[k] for k in spec.keys} == pytest.approx(point)
        assert r["status"] == "ok" and r["rmse_deg"] > 0.0 and r["air_used_g"] > 0.0
    with (out / "results.csv").open(encoding="utf-8") as handle:
        assert len(list(csv.DictReader(handle))) == len(rows)
    assert (out / "SWEEP.md").is_file()
    return rows


def test_a_small_grid_on_the_local_pool(tmp_path: Path) -> None:
    spec = _spec(tmp_path, GRID)
    result = run_sweep(spec, tmp_path / "out", backend=LocalBackend(workers=2))
    assert (result.ran, result.reused, result.failed) == (8, 0, 0)
    rows = _check_table(tmp_path / "out", spec)
    assert (tmp_path / "out" / "plots" / "heatmap_rmse_deg.png").is_file()
    # the heavier shank tracks worse with the model-free PID at the same noise
    pid = {(r["plant.shank_mass_scale"], r["sensors.knee_noise_deg"]): r["rmse_deg"] for r in rows
           if r["controller"] == "pid"}
    assert pid[(1.5, 0.0)] > pid[(0.5, 0.0)]


def test_a_small_random_design_and_its_worst_case_file_runs(tmp_path: Path, capsys) -> None:
    spec = _spec(tmp_path, RANDOM)
    run_sweep(spec, tmp_path / "out", backend=LocalBackend(workers=1))
    rows = _check_table(tmp_path / "out", spec)
    assert (tmp_path / "out" / "plots" / "distribution_rmse_deg.png").is_file()
    worst = max((r for r in rows if r["controller"] == "ff_pid"), key=lambda r: r["rmse_deg"])
    path = tmp_path / "out" / "worst" / "ff_pid-worst-1.toml"
    assert worst["case"] in path.read_text(encoding="utf-8")
    assert run_command(["run", str(path), "--no-figures", "--out", str(tmp_path / "again")]) == 0
    (record,) = [json.loads(p.read_text()) for p in (tmp_path / "again").rglob("metrics.json")]
    assert record["rmse_deg"] == worst["rmse_deg"] and record["controller"] == "ff_pid"


def test_the_same_sweep_on_a_local_ray(tmp_path: Path) -> None:
    pytest.importorskip("ray", reason='the ray extra is not installed (pip install ".[ray]")')
    spec = _spec(tmp_path, GRID)
    local = run_sweep(spec, tmp_path / "local", backend=LocalBackend(workers=1))
    result = run_sweep(spec, tmp_path / "ray", backend=RayBackend(workers=2))
    assert result.ran == local.ran == 8
    a, b = (sorted(read_parquet(tmp_path / d / "results.parquet"), key=lambda r: (r["case"], r["controller"]))
            for d in ("local", "ray"))
    assert [(r["case"], r["rmse_deg"], r["air_used_g"]) for r in a] == [(r["case"], r["rmse_deg"], r["air_used_g"])
                                                                          for r in b]


def test_a_case_that_raises_is_recorded_and_the_rest_run(tmp_path: Path, monkeypatch) -> None:
    real = sweep_task.run_scenario

    def impossible_for_case_1(scenario, controller, **kwargs):
        if scenario.name == "case-00001":
            raise PhysicallyImpossibleState("the knee left its joint limits (test)")
        return real(scenario, controller, **kwargs)

    monkeypatch.setattr(sweep_task, "run_scenario", impossible_for_case_1)
    spec = _spec(tmp_path, GRID)
    result = run_sweep(spec, tmp_path / "out", backend=LocalBackend(workers=1))
    assert (result.ran, result.failed, result.exit_code) == (8, 2, 1)
    rows = read_parquet(tmp_path / "out" / "results.parquet")
    failed = [r for r in rows if r["status"] == "failed"]
    assert {r["case"] for r in failed} == {"case-00001"} and all(r["physically_impossible"] for r in failed)
    assert all(r["rmse_deg"] is None and "joint limits" in r["error"] for r in failed)
    assert "joint limits" in (tmp_path / "out" / "SWEEP.md").read_text(encoding="utf-8")
    # a rerun keeps the failure (deterministic) and runs nothing; --retry-failed runs only those
    assert run_sweep(spec, tmp_path / "out", backend=LocalBackend(workers=1)).ran == 0
    monkeypatch.setattr(sweep_task, "run_scenario", real)
    again = run_sweep(spec, tmp_path / "out", backend=LocalBackend(workers=1), retry_failed=True)
    assert (again.ran, again.reused, again.failed) == (2, 6, 0)


def test_an_interrupted_sweep_keeps_its_runs_and_a_rerun_does_the_rest(tmp_path: Path) -> None:
    calls = []

    def interrupt_after_three(tasks):
        if len(calls) == 3:
            raise KeyboardInterrupt
        calls.append(tasks[0].case_id)
        return run_group(tasks)

    spec = _spec(tmp_path, GRID)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, tmp_path / "out", backend=LocalBackend(workers=1, runner=interrupt_after_three))
    assert len(list((tmp_path / "out" / "cases").glob("*.json"))) == 3
    assert not list((tmp_path / "out").rglob(".tmp-*"))
    result = run_sweep(spec, tmp_path / "out", backend=LocalBackend(workers=1))
    assert (result.ran, result.reused) == (5, 3)
    _check_table(tmp_path / "out", spec)


def test_a_changed_spec_reruns_only_the_changed_cases(tmp_path: Path) -> None:
    run_sweep(_spec(tmp_path, GRID), tmp_path / "out", backend=LocalBackend(workers=1))
    before = json.loads(run_file(tmp_path / "out", "case-00002", "pid").read_text())
    changed = _spec(tmp_path, GRID.replace("values = [0.5, 1.5]", "values = [0.7, 1.5]"))
    result = run_sweep(changed, tmp_path / "out", backend=LocalBackend(workers=1))
    assert (result.ran, result.reused) == (4, 4)  # the 0.5 -> 0.7 cases only
    assert json.loads(run_file(tmp_path / "out", "case-00002", "pid").read_text()) == before
    rows = read_parquet(tmp_path / "out" / "results.parquet")
    assert sorted({r["plant.shank_mass_scale"] for r in rows}) == [0.7, 1.5]


def _children(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
                cmdline = (entry / "cmdline").read_bytes()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid and b"spawn_main" in cmdline:
                found.append(int(entry.name))
    return found


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="finds the workers through /proc (Linux)")
def test_a_killed_worker_loses_no_finished_run(tmp_path: Path) -> None:
    text = GRID.replace("values = [0.5, 1.5]", "values = [0.5, 0.75, 1.0, 1.25, 1.5]").replace("count = 2", "count = 3")
    spec_path = tmp_path / "kill.toml"
    spec_path.write_text(text.replace("duration_s = 2.0", "duration_s = 4.0"), encoding="utf-8")
    out = tmp_path / "out"
    command = [sys.executable, "-m", "hurex_mj", "sweep", str(spec_path), "--out", str(out), "--workers", "2"]
    env = {**os.environ, "MUJOCO_GL": "egl"}
    sweep = subprocess.Popen(command, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path)  # not the checkout
    try:
        deadline = time.monotonic() + 120
        while len(list((out / "cases").glob("*.json"))) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        workers = _children(sweep.pid)
        assert workers, "no worker process found"
        os.kill(workers[0], signal.SIGKILL)
        _, stderr = sweep.communicate(timeout=120)
    finally:
        if sweep.poll() is None:
            sweep.kill()
    assert sweep.returncode == 1, stderr
    assert "worker process died" in stderr and "run the same command again" in stderr
    kept = {p.name: p.read_text() for p in (out / "cases").glob("*.json")}
    assert 2 <= len(kept) < 30
    again = subprocess.run(command, capture_output=True, text=True, env=env, timeout=300, cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert f"ran {30 - len(kept)}, reused {len(kept)}" in again.stderr
    assert all((out / "cases" / name).read_text() == text for name, text in kept.items())
    assert len(read_parquet(out / "results.parquet")) == 30
