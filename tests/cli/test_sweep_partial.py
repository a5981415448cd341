"""`hurex-mj sweep`: an [answer] metric no run measures exits 2 before any run; a --limit sweep says it is partial and answers only what its runs decide."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

SPEC = """
base = "nominal_sine"
controllers = ["pid"]
[design]
kind = "grid"
[[axis]]
key = "plant.knee_friction_scale"
values = [0.5, 1.5]
[[axis]]
key = "plant.shank_mass_scale"
values = [0.8, 1.2]
[answer]
axis = "plant.knee_friction_scale"
controller = "pid"
at_most = 100.0
"""


def hurex(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    return subprocess.run([sys.executable, "-m", "hurex_mj", *args], capture_output=True, text=True, env=env,
                          cwd=tempfile.gettempdir(), timeout=600)


def test_an_answer_metric_no_run_measures_exits_2_naming_the_field_and_the_metrics(tmp_path: Path) -> None:
    spec = tmp_path / "bad.toml"
    spec.write_text(SPEC + 'metric = "rmse"\n', encoding="utf-8")
    out = tmp_path / "out"
    result = hurex("sweep", str(spec), "--out", str(out), "--duration", "0.5")
    assert result.returncode == 2, result.stderr
    assert "answer.metric = 'rmse' is not a metric of a run; metrics: " in result.stderr
    assert "rmse_deg" in result.stderr and "phase_lag_s" in result.stderr and str(spec) in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr
    assert not out.exists()


def test_a_limited_sweep_says_it_is_partial_and_answers_only_what_its_runs_decide(tmp_path: Path) -> None:
    spec = tmp_path / "grid.toml"
    spec.write_text(SPEC, encoding="utf-8")
    out = tmp_path / "out"
    # the grid's first case order runs friction 0.5 at both masses first: --limit 3 leaves
    # friction 1.5 at mass 1.2 undone, so that mass is not decided
    first = hurex("sweep", str(spec), "--out", str(out), "--duration", "0.5", "--limit", "3", "--workers", "1")
    assert first.returncode == 0, first.stderr
    text = (out / "SWEEP.md").read_text(encoding="utf-8")
    assert "# Sweep `grid` (partial)" in text
    assert "4 cases x 1 controllers = 4 runs: 3 done, 1 not run yet" in text and "Partial: 3 of 4 runs" in text
    assert "Partial: 1 of 2 combinations of the other axes are not decided" in text
    answer = text[text.index("## Smallest"):text.index("## Worst runs")]
    rows = [line for line in answer.splitlines() if line.startswith("| 0.8") or line.startswith("| 1.2")]
    assert rows == [line for line in rows if line.startswith("| 0.8")] and len(rows) == 1
    assert "| 0.8 | 0.5 |" in rows[0]  # every friction meets the loose threshold: the smallest is the first
    whole = hurex("sweep", str(spec), "--out", str(out), "--duration", "0.5", "--workers", "1")
    assert whole.returncode == 0, whole.stderr
    text = (out / "SWEEP.md").read_text(encoding="utf-8")
    assert "(partial)" not in text and "Partial" not in text and "4 runs: 4 done, 0 not run yet" in text
