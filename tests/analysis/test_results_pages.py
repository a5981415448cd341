"""The results page (docs/results.md) is generated from a paper run, and a fresh run reproduces it (issue 24)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from hurex_mj import cli
from hurex_mj.analysis.results_pages import RESULTS_BEGIN, RESULTS_END, results_markdown
from hurex_mj.sim.scenario import tagged

ROOT = Path(__file__).resolve().parents[2]


def results_block() -> str:
    readme = ROOT / "docs" / "results.md"
    if not readme.is_file():
        pytest.skip("not run from a source checkout")
    text = readme.read_text(encoding="utf-8")
    assert text.count(RESULTS_BEGIN) == 1 and text.count(RESULTS_END) == 1
    return text.split(RESULTS_BEGIN, 1)[1].split(RESULTS_END, 1)[0].strip()


def record(scenario: str, controller: str, rmse: float) -> dict:
    return {"scenario": scenario, "controller": controller, "rmse_deg": rmse, "rmse_second_half_deg": rmse / 2,
            "max_abs_error_deg": 3 * rmse, "air_used_g": 1.5, "duty_saturation_fraction": 0.25,
            "tick_mean_us": 10.0, "tick_p99_us": 20.0, "phase_lag_s": 0.0}


def test_every_shipped_paper_and_extended_scenario_has_a_row_with_its_figures() -> None:
    names = [s.name for s in tagged("paper")] + [s.name for s in tagged("extended")]
    records = [record(n, c, 0.1 if c == "ff_pid" else 0.5) for n in names for c in ("pid", "ff_pid")]
    text = results_markdown(records)
    for name in names:
        row = next(line for line in text.splitlines() if line.startswith(f"| `{name}`:"))
        assert "| 0.5000 | 0.1000 |" in row, row
    assert "25 % / 25 %" in text and "0.2500 / 0.0500" in text


def test_missing_runs_show_as_missing_not_as_figures() -> None:
    text = results_markdown([record("nominal_sine", "pid", 0.2)])
    row = next(line for line in text.splitlines() if line.startswith("| `nominal_sine`:"))
    assert "| 0.2000 | - |" in row
    assert "of the" in text and "targets of the paper set are met" in text


def test_the_results_page_block_is_the_generated_kind() -> None:
    """The results page holds a generated block (the slow test below checks its figures)."""
    block = results_block()
    assert block.startswith("### The paper set") and "### Beyond the paper" in block


@pytest.mark.parametrize("files, message", [
    ({}, "metrics.json not found"),
    ({"metrics.json": "{not json"}, "does not hold a paper run"),
    ({"metrics.json": "{\"a\": 1}"}, "is not a list of run records"),
    ({"metrics.json": "[{\"scenario\": \"nominal_sine\"}]"}, "each with its scenario and controller"),
    ({"metrics.json": b"\xff\xfe not utf-8"}, "does not hold a paper run"),
    ({"metrics.json": "[{\"scenario\": \"nominal_sine\", \"controller\": \"pid\"}]"}, "lacks a figure"),
])
def test_a_folder_that_is_no_paper_run_is_refused_in_one_line(tmp_path, capsys, files, message) -> None:
    for name, text in files.items():
        if isinstance(text, bytes):
            (tmp_path / name).write_bytes(text)
        else:
            (tmp_path / name).write_text(text)
    assert cli.main(["results", "--from", str(tmp_path)]) == cli.EXIT_BAD_INPUT
    assert message in capsys.readouterr().err


@pytest.mark.slow
def test_a_fresh_paper_run_reproduces_the_results_page(tmp_path) -> None:
    """The figures of docs/results.md are those of `make paper` on this code: when a change
    moves one, this fails until `make results` rewrites the page."""
    block = results_block()
    out = tmp_path / "paper"
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    result = subprocess.run([sys.executable, "-m", "hurex_mj", "paper", "--out", str(out), "--no-figures"],
                            capture_output=True, text=True, env=env, cwd=tmp_path, timeout=3000)
    assert result.returncode == 0, result.stderr
    records = json.loads((out / "metrics.json").read_text())
    study = json.loads((out / "gain_study.json").read_text())["rows"]
    fresh = results_markdown(records, study)
    assert fresh == block, "docs/results.md is stale: run `make results` (or `hurex-mj results --from OUT " \
                           "--update docs/results.md` on a fresh `hurex-mj paper --out OUT`)"


def test_the_fault_table_counts_each_target_and_names_the_kinds_that_miss(tmp_path, capsys) -> None:
    from hurex_mj.analysis.results_pages import fault_results_markdown

    def run(kind: str, detection_ms: float, peak: float = 3.0) -> dict:
        return {"scenario": f"sine_{kind}", "controller": "pid", "fault": {
            "fault": kind, "detected": True, "events_before_fault": 0, "detection_ms": detection_ms,
            "safe_state_ticks_after_detection": 0.0, "peak_pressure_bar": peak, "pressure_ceiling_bar": 6.0,
            "within_limits": True, "fault_reached": True}}

    records = [run("encoder_dropout", 10.0), run("encoder_freeze", 240.0), run("encoder_freeze", 260.0),
               run("valve_stuck_open", 0.0, peak=6.2)]
    text = fault_results_markdown(records, lambda record: "missing: log.npz" if "dropout" in record["scenario"]
                                  else "")
    assert "| sensor faults detected within 50 ms | 1/3 | `encoder_freeze` (2 run(s), 240-260 ms) |" in text
    assert "| peak PMA pressure at most the ceiling | 3/4 | `valve_stuck_open` (1 run(s), 0 ms) |" in text
    assert "| 3/4 | `sine_encoder_dropout` / pid |" in text and "6.200 bar" in text
    assert "- `encoder_freeze`:" in text and "- `encoder_dropout`:" not in text


def test_faults_from_a_run_without_faults_is_refused(tmp_path, capsys) -> None:
    (tmp_path / "metrics.json").write_text(json.dumps([record("nominal_sine", "pid", 0.2)]))
    assert cli.main(["results", "--faults", str(tmp_path)]) == cli.EXIT_BAD_INPUT
    assert "holds no fault-set run" in capsys.readouterr().err
