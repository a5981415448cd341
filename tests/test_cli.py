"""The hurex-mj command line: run, paper, scenarios, params, demo, bench; exit codes and messages."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from hurex_mj import cli
from hurex_mj.experiments import PAPER_CONTROLLERS, PAPER_SET
from hurex_mj.params import TwinParams
from hurex_mj.scenario import shipped_scenarios
from hurex_mj.twin import PhysicallyImpossibleState

RECORD_KEYS = ("scenario", "controller", "rmse_deg", "max_abs_error_deg", "air_used_g", "air_used_nl",
               "valve_reversals", "phase_lag_s", "peak_pressure_bar", "tick_mean_us")
RUN_FILES = ("log.npz", "log.csv", "metrics.json", "tracking.png", "error.png", "pressures.png", "forces.png",
             "duties.png")


def hurex(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    return subprocess.run([sys.executable, "-m", "hurex_mj", *args], capture_output=True, text=True, env=env,
                          cwd=cwd, timeout=600)


def test_run_writes_log_metrics_and_figures(tmp_path):
    out = tmp_path / "out"
    result = hurex("run", "nominal_sine", "--controller", "ff_pid", "--out", str(out), "--duration", "0.5")
    assert result.returncode == 0, result.stderr
    folder = out / "nominal_sine" / "ff_pid"
    for name in RUN_FILES:
        assert (folder / name).is_file(), name
    record = json.loads((folder / "metrics.json").read_text())
    for key in RECORD_KEYS:
        assert key in record
    assert record["duration_s"] == pytest.approx(0.5)
    header = (folder / "log.csv").read_text().splitlines()[0]
    for column in ("time_s", "reference_rad", "knee_rad", "hip_rad", "pressures_bar_0_bar", "cable_forces_1_N",
                   "duties_0_1", "air_used_kg"):
        assert column in header
    assert "RMSE" in result.stdout


def test_run_by_path_with_every_controller_and_a_comparison(tmp_path):
    scenario = next(p for p in shipped_scenarios() if p.stem == "torque_disturbance")
    out = tmp_path / "out"
    assert cli.main(["run", str(scenario), "--out", str(out), "--duration", "0.2"]) == 0
    for controller in PAPER_CONTROLLERS:
        assert (out / "torque_disturbance" / controller / "metrics.json").is_file()
    assert (out / "torque_disturbance" / "comparison.png").is_file()


def test_paper_on_a_tiny_horizon_writes_every_record_and_the_report(tmp_path):
    out = tmp_path / "paper"
    result = hurex("paper", "--out", str(out), "--duration", "0.2")
    assert result.returncode == 0, result.stderr
    records = json.loads((out / "metrics.json").read_text())
    pairs = {(r["scenario"], r["controller"]) for r in records}
    assert pairs == {(e.scenario, c) for e in PAPER_SET for c in PAPER_CONTROLLERS}
    for record in records:
        for key in RECORD_KEYS:
            assert key in record
    report = (out / "REPORT.md").read_text()
    for fragment in ("RMSE (deg) PID", "RMSE (deg) FF+PID", "## Targets", "| target | required | measured | result |",
                     "nominal_sine/comparison.png", "## Parameters", "`shank_mass`", "## Scenario files",
                     "## Versions", "mujoco", "Duration override"):
        assert fragment in report, fragment
    for entry in PAPER_SET:
        assert (out / entry.scenario / "comparison.png").is_file()
    assert f"[{len(records)}/{len(records)}]" in result.stderr  # progress, one line per run


BAD_FILES = [
    ("unknown key", "[sensors]\nknee_noise = 0.5\n", ["sensors", "knee_noise", "allowed keys", "knee_noise_deg"]),
    ("out of range", "[sensors]\nknee_noise_deg = 20.0\n", ["sensors.knee_noise_deg", "20", "[0, 10] deg"]),
    ("plant out of range", "[plant]\nknee_friction = 500.0\n", ["plant.knee_friction", "[0, 100] N m s/rad"]),
]


@pytest.mark.parametrize("case, extra, fragments", BAD_FILES, ids=[b[0] for b in BAD_FILES])
def test_bad_scenario_files_exit_2_with_file_key_and_range(tmp_path, capsys, case, extra, fragments):
    path = tmp_path / "mine.toml"
    path.write_text('description = "x"\n[reference]\nkind = "sine"\n' + extra)
    status = cli.main(["run", str(path), "--out", str(tmp_path / "out"), "--duration", "0.1"])
    err = capsys.readouterr().err.strip()
    assert status == cli.EXIT_BAD_INPUT
    assert len(err.splitlines()) == 1 and err.startswith("hurex-mj: error:")
    for fragment in [str(path)] + fragments:
        assert fragment in err, fragment
    assert not (tmp_path / "out").exists()


def test_bad_scenario_file_through_the_real_command(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text('description = "x"\n[reference]\nkind = "sine"\n[run]\nduration_s = 0.0\n')
    result = hurex("run", str(path))
    assert result.returncode == 2
    assert str(path) in result.stderr and "run.duration_s" in result.stderr and "(0, 3600] s" in result.stderr


def test_unknown_scenario_name_exits_2_listing_the_shipped_ones(capsys):
    assert cli.main(["run", "no_such_scenario"]) == cli.EXIT_BAD_INPUT
    assert "nominal_sine" in capsys.readouterr().err


def test_physically_impossible_state_exits_3_naming_scenario_controller_time(tmp_path, monkeypatch, capsys):
    import hurex_mj.runner

    def explode(twin, *args, **kwargs):
        raise PhysicallyImpossibleState("PMA pressure [1e6 1e5] Pa abs at t = 0.1200 s is outside (0, 701325]")

    monkeypatch.setattr(hurex_mj.runner, "run", explode)
    status = cli.main(["run", "nominal_sine", "--controller", "pid", "--out", str(tmp_path), "--duration", "0.2"])
    err = capsys.readouterr().err
    assert status == cli.EXIT_IMPOSSIBLE
    assert "nominal_sine" in err and "'pid'" in err and "t = " in err
    assert not list(tmp_path.rglob("*.png"))  # nothing plotted from a broken run


def test_paper_keeps_earlier_results_when_a_run_fails(tmp_path, monkeypatch, capsys):
    import hurex_mj.runner

    real_run = hurex_mj.runner.run

    def sometimes(twin, controller, *args, **kwargs):
        if twin.params.shank_mass > 5.0:
            raise PhysicallyImpossibleState("contraction out of range at t = 0.0500 s")
        return real_run(twin, controller, *args, **kwargs)

    monkeypatch.setattr(hurex_mj.runner, "run", sometimes)
    out = tmp_path / "paper"
    status = cli.main(["paper", "--out", str(out), "--duration", "0.1", "--workers", "1", "--no-figures",
                       "--scenario", "nominal_sine", "--scenario", "shank_mass_plus50"])
    assert status == cli.EXIT_IMPOSSIBLE
    records = json.loads((out / "metrics.json").read_text())
    assert {r["scenario"] for r in records} == {"nominal_sine"}
    failures = json.loads((out / "failures.json").read_text())
    assert {(f["scenario"], f["controller"]) for f in failures} == {("shank_mass_plus50", c) for c in PAPER_CONTROLLERS}
    report = (out / "REPORT.md").read_text()
    assert "## Failed runs" in report and "contraction out of range" in report
    assert "shank_mass_plus50" in capsys.readouterr().err


def test_scenarios_lists_every_shipped_scenario(capsys):
    assert cli.main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for path in shipped_scenarios():
        assert path.stem in out


def test_scenarios_validates_files(tmp_path, capsys):
    good = next(p for p in shipped_scenarios() if p.stem == "nominal_sine")
    assert cli.main(["scenarios", str(good)]) == 0
    assert "ok" in capsys.readouterr().out
    bad = tmp_path / "bad.toml"
    bad.write_text('[reference]\nkind = "sine"\n[run]\nseed = -3\n')
    assert cli.main(["scenarios", str(bad)]) == cli.EXIT_BAD_INPUT
    assert "run.seed" in capsys.readouterr().err


def test_params_prints_every_field(capsys):
    assert cli.main(["params"]) == 0
    out = capsys.readouterr().out
    for f in dataclasses.fields(TwinParams):
        assert f"`{f.name}`" in out


def test_params_of_a_scenario_plant(capsys):
    assert cli.main(["params", "--scenario", "shank_mass_plus50"]) == 0
    assert "| `shank_mass` | 6 |" in capsys.readouterr().out


def test_demo_writes_a_figure(tmp_path):
    assert cli.main(["demo", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "demo.png").stat().st_size > 10_000


def test_bench_is_delegated(capsys):
    assert cli.main(["bench", "--seconds", "0.05", "--repeats", "1"]) == 0
    assert "simulated" in capsys.readouterr().out


def test_bad_duration_option_is_rejected_with_range(capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["run", "nominal_sine", "--duration", "-1"])
    assert info.value.code == 2
    assert "(0, 3600] s" in capsys.readouterr().err


@pytest.mark.slow
def test_full_paper_set_meets_the_targets(tmp_path):
    """The issue's targets on the full-length paper set (see REPORT.md for the numbers)."""
    from hurex_mj.experiments import evaluate_targets

    out = tmp_path / "paper"
    result = hurex("paper", "--out", str(out))
    assert result.returncode == 0, result.stderr
    records = json.loads((out / "metrics.json").read_text())
    failed = [r for r in evaluate_targets(records) if not r.passed]
    assert not failed, "\n".join(f"{r.target}: required {r.required}, measured {r.measured}" for r in failed)
