"""The hurex-mj command line: run, paper, scenarios, params, demo, bench; exit codes and messages."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from hurex_mj import cli
from hurex_mj.analysis.targets import PAPER_CONTROLLERS
from hurex_mj.experiments.sets import extended_set, paper_set
from hurex_mj.physics.params import TwinParams
from hurex_mj.plant.twin import PhysicallyImpossibleState
from hurex_mj.sim.scenario import shipped_scenarios

RECORD_KEYS = ("scenario", "controller", "rmse_deg", "max_abs_error_deg", "air_used_g", "air_used_nl",
               "valve_reversals", "phase_lag_s", "peak_pressure_bar", "tick_mean_us", "set", "min_pressure_bar",
               "duty_saturation_fraction", "pressure_at_supply_fraction", "pressure_at_atmosphere_fraction",
               "peak_cable_force_n")
RUN_FILES = ("log.npz", "log.csv", "metrics.json", "tracking.png", "error.png", "pressures.png", "forces.png",
             "duties.png")


def hurex(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """`python -m hurex_mj ARGS` from a folder outside the checkout (default: the temp
    folder), so the command is the installed package's, as a user runs it."""
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    return subprocess.run([sys.executable, "-m", "hurex_mj", *args], capture_output=True, text=True, env=env,
                          cwd=cwd or tempfile.gettempdir(), timeout=600)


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
    result = hurex("paper", "--set", "paper", "--out", str(out), "--duration", "0.2")
    assert result.returncode == 0, result.stderr
    records = json.loads((out / "metrics.json").read_text())
    pairs = {(r["scenario"], r["controller"]) for r in records}
    assert pairs == {(e.scenario, c) for e in paper_set() for c in PAPER_CONTROLLERS}
    for record in records:
        for key in RECORD_KEYS:
            assert key in record
        assert record["set"] == "paper"
        assert record["supply_pressure_bar"] == 6.0
    report = (out / "REPORT.md").read_text()
    for fragment in ("RMSE (deg) PID", "RMSE (deg) FF+PID", "## Targets", "| target | required | measured | result |",
                     "nominal_sine/comparison.png", "## Parameters", "`shank_mass`", "## Scenario files",
                     "## Versions", "mujoco", "Duration override", "## Paper set: pneumatic limits",
                     "valve saturated (%) PID", "at supply (%) FF+PID", "saturation_paper.png", "## Claims",
                     "Figs 8-9", "### Gain study of the noise claim", "gain_study.png",
                     "### The paper's figures on the twin"):
        assert fragment in report, fragment
    assert report.index("## Claims") < report.index("## Paper set: tracking")  # at the top, after the summary
    study = json.loads((out / "gain_study.json").read_text())
    assert [row["scale"] for row in study["rows"]] == [0.1, 0.25, 0.5, 1.0]
    assert (out / "gain_study.png").is_file()
    assert "## Beyond the paper" not in report
    for entry in paper_set():
        assert (out / entry.scenario / "comparison.png").is_file()
    assert (out / "saturation_paper.png").is_file()
    assert f"[{len(records)}/{len(records)}]" in result.stderr  # progress, one line per run
    assert not list(out.rglob(".tmp-*"))


def test_paper_extended_set_has_its_own_section(tmp_path):
    out = tmp_path / "paper"
    result = hurex("paper", "--set", "extended", "--out", str(out), "--duration", "0.3", "--no-figures")
    assert result.returncode == 0, result.stderr
    records = json.loads((out / "metrics.json").read_text())
    assert {(r["scenario"], r["controller"]) for r in records} == {(s, c) for s in extended_set()
                                                                   for c in PAPER_CONTROLLERS}
    for record in records:
        for key in RECORD_KEYS:
            assert key in record
        assert record["set"] == "extended"
        assert 0.0 <= record["duty_saturation_fraction"] <= 1.0
    report = (out / "REPORT.md").read_text()
    for fragment in ("## Beyond the paper: gait trainer and patient", "Spasticity effect on RMSE", "`gait_spastic`",
                     "`gait_walking`: the valves are saturated", "valve saturated (%) FF+PID"):
        assert fragment in report, fragment
    assert "## Targets" not in report  # the targets concern only the paper set
    walking = {r["controller"]: r for r in records if r["scenario"] == "gait_walking"}
    assert all(r["duty_saturation_fraction"] > 0.05 for r in walking.values())  # walking is too fast for the valves


@pytest.mark.parametrize("argv, fragments", [
    (["--set", "gait"], ["--set", "invalid choice", "'gait'", "paper", "extended", "all"]),
    (["--set", "paper", "--scenario", "gait_walking"], ["--scenario", "--set", "gait_walking", "'paper'",
                                                         "nominal_sine"]),
    (["--video-size", "480x360"], ["--video-size", "--video"]),
    (["--video", "--video-size", "481x360"], ["--video-size", "481x360", "even"]),
    (["--video", "--video-size", "big"], ["--video-size", "WIDTHxHEIGHT"]),
    (["--video", "--video-size", "2000x360"], ["--video-size", "2000x360", "1280x720"]),
    (["--video", "--video-fps", "500"], ["--video-fps", "500", "[1, 120] frames/s"]),
])
def test_paper_option_errors_name_the_option_and_the_allowed_values(tmp_path, capsys, argv, fragments):
    out = tmp_path / "out"
    try:
        status = cli.main(["paper", "--out", str(out), "--duration", "0.1", *argv])
    except SystemExit as exc:  # argparse
        status = exc.code
    err = capsys.readouterr().err
    assert status == cli.EXIT_BAD_INPUT
    assert err.strip().splitlines()[-1].startswith("hurex-mj")
    for fragment in fragments:
        assert fragment in err, fragment
    assert not out.exists()  # nothing ran


def test_paper_video_without_gl_fails_before_any_run(tmp_path, monkeypatch, capsys):
    from hurex_mj import video

    monkeypatch.setattr(video, "gl_available", lambda: (False, "cannot create an OpenGL context (MUJOCO_GL=egl): "
                                                               "EGLError: no display"))
    out = tmp_path / "out"
    status = cli.main(["paper", "--video", "--out", str(out), "--duration", "0.1", "--scenario", "nominal_sine"])
    err = capsys.readouterr().err.strip()
    assert status == cli.EXIT_FAILED
    assert len(err.splitlines()) == 1
    assert err.startswith("hurex-mj: error: --video:") and "OpenGL context" in err and "MUJOCO_GL" in err
    assert not out.exists()


@pytest.fixture(scope="module")
def gl():
    from hurex_mj import video

    ok, why = video.gl_available()
    if not ok:
        pytest.skip(f"no OpenGL context for the video tests: {why}")
    return True


def mp4_frames(path: Path) -> tuple[int, tuple[int, int]]:
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    return sum(1 for _ in reader), tuple(meta["size"])


def test_paper_video_one_run_per_controller_linked_from_the_report(gl, tmp_path):
    out = tmp_path / "paper"
    result = hurex("paper", "--video", "--duration", "0.5", "--scenario", "nominal_sine", "--out", str(out),
                   "--workers", "2")
    assert result.returncode == 0, result.stderr
    records = {r["controller"]: r for r in json.loads((out / "metrics.json").read_text())}
    report = (out / "REPORT.md").read_text()
    assert "## Videos" in report
    for controller in PAPER_CONTROLLERS:
        path = out / "nominal_sine" / controller / "video.mp4"
        frames, size = mp4_frames(path)
        # frames of a 0.5 s run at 25 fps: floor(T * fps + 1e-6 s * fps) + 1, the recorder's clock
        # (hurex_mj.video.recorder.frames_due, 1e-6 s its tolerance on sums of timesteps)
        assert frames == math.floor(0.5 * 25.0 + 1e-6 * 25.0) + 1 == records[controller]["video_frames"]
        assert size == (480, 360) and records[controller]["video_size"] == "480x360"
        assert records[controller]["duration_s"] == pytest.approx(0.5)
        assert f"](nominal_sine/{controller}/video.mp4)" in report
        assert f"| {frames} | 25 | 480x360 |" in report
        assert records[controller]["video_render_fps"] > 0
    assert not list(out.rglob(".tmp-*"))


def test_paper_video_options_and_the_run_is_the_recorded_one(gl, tmp_path, monkeypatch):
    """--video-size/--video-fps are honoured, and the metrics come from the recorded run: one simulation per run."""
    import hurex_mj.sim.runner
    from hurex_mj.sim.runlog import RunLog

    real_run, calls = hurex_mj.sim.runner.run, []

    def counted(*args, **kwargs):
        calls.append(kwargs.get("on_tick") is not None)
        return real_run(*args, **kwargs)

    monkeypatch.setattr(hurex_mj.sim.runner, "run", counted)
    out = tmp_path / "paper"
    status = cli.main(["paper", "--video", "--video-size", "160x120", "--video-fps", "10", "--duration", "0.5",
                       "--scenario", "torque_disturbance", "--out", str(out), "--workers", "1", "--no-figures"])
    assert status == 0
    assert calls == [True, True]  # one run per controller, each the recorded one
    for controller in PAPER_CONTROLLERS:
        frames, size = mp4_frames(out / "torque_disturbance" / controller / "video.mp4")
        # frames of a 0.5 s run at 10 fps: floor(T * fps + 1e-6 s * fps) + 1, as above
        assert frames == math.floor(0.5 * 10.0 + 1e-6 * 10.0) + 1 and size == (160, 120)
        log = RunLog.load_npz(out / "torque_disturbance" / controller / "log.npz")
        assert log.time[-1] == pytest.approx(0.5)


def test_paper_video_impossible_state_keeps_the_partial_video_and_exits_3(gl, tmp_path, monkeypatch, capsys):
    import hurex_mj.sim.runner

    real_run = hurex_mj.sim.runner.run

    def breaks(twin, controller, *args, on_tick=None, **kwargs):
        def tick(tw, ref):
            if on_tick is not None:
                on_tick(tw, ref)
            if tw.time >= 0.3 and twin.params.shank_mass > 5.0:
                raise PhysicallyImpossibleState(f"contraction out of range at t = {tw.time:.4f} s")
        return real_run(twin, controller, *args, on_tick=tick, **kwargs)

    monkeypatch.setattr(hurex_mj.sim.runner, "run", breaks)
    out = tmp_path / "paper"
    status = cli.main(["paper", "--video", "--video-size", "160x120", "--duration", "0.5", "--workers", "1",
                       "--no-figures", "--scenario", "nominal_sine", "--scenario", "shank_mass_plus50",
                       "--out", str(out)])
    err = capsys.readouterr().err
    assert status == cli.EXIT_IMPOSSIBLE
    failures = json.loads((out / "failures.json").read_text())
    assert {(f["scenario"], f["controller"]) for f in failures} == {("shank_mass_plus50", c) for c in PAPER_CONTROLLERS}
    for f in failures:
        assert "shank_mass_plus50" in f["message"] and f"'{f['controller']}'" in f["message"] and "t = " in f["message"]
        assert "video_partial.mp4" in f["message"]
        # the partial output stays under a name that says so; the run's own folder is not made
        assert (out / "shank_mass_plus50" / f"{f['controller']}.partial" / "video_partial.mp4").stat().st_size > 0
        assert not (out / "shank_mass_plus50" / f["controller"]).exists()
    assert {r["scenario"] for r in json.loads((out / "metrics.json").read_text())} == {"nominal_sine"}
    assert (out / "nominal_sine" / "pid" / "video.mp4").is_file()
    assert "shank_mass_plus50" in err and "## Failed runs" in (out / "REPORT.md").read_text()
    assert not list(out.rglob(".tmp-*"))


BAD_FILES = [
    ("unknown key", "[sensors]\nknee_noise = 0.5\n", ["sensors", "knee_noise", "allowed keys", "knee_noise_deg"]),
    ("out of range", "[sensors]\nknee_noise_deg = 20.0\n", ["sensors.knee_noise_deg", "20", "[0, 10] deg"]),
    ("plant out of range", "[plant]\nknee_friction_nm_s_per_rad = 500.0\n",
     ["plant.knee_friction_nm_s_per_rad", "[0, 100] N m s/rad"]),
    ("0.1 key", "[plant]\nknee_friction = 5.0\n",
     ["plant.knee_friction was renamed to plant.knee_friction_nm_s_per_rad", "no longer read since 0.3", "CHANGELOG.md"]),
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
    assert str(path) in result.stderr and "run.duration_s" in result.stderr and "[0.01, 3600] s" in result.stderr


def test_unknown_scenario_name_exits_2_naming_the_closest_shipped_one(capsys):
    assert cli.main(["run", "nominal_sin"]) == cli.EXIT_BAD_INPUT
    assert "did you mean 'nominal_sine'?" in capsys.readouterr().err
    assert cli.main(["run", "no_such_scenario"]) == cli.EXIT_BAD_INPUT
    assert "`hurex-mj scenarios` lists the" in capsys.readouterr().err


def test_physically_impossible_state_exits_3_naming_scenario_controller_time(tmp_path, monkeypatch, capsys):
    import hurex_mj.sim.runner

    def explode(twin, *args, **kwargs):
        raise PhysicallyImpossibleState("PMA pressure [1e6 1e5] Pa abs at t = 0.1200 s is outside (0, 701325]")

    monkeypatch.setattr(hurex_mj.sim.runner, "run", explode)
    status = cli.main(["run", "nominal_sine", "--controller", "pid", "--out", str(tmp_path), "--duration", "0.2"])
    err = capsys.readouterr().err
    assert status == cli.EXIT_IMPOSSIBLE
    assert "nominal_sine" in err and "'pid'" in err and "t = " in err
    assert not list(tmp_path.rglob("*.png"))  # nothing plotted from a broken run


def test_paper_keeps_earlier_results_when_a_run_fails(tmp_path, monkeypatch, capsys):
    import hurex_mj.sim.runner

    real_run = hurex_mj.sim.runner.run

    def sometimes(twin, controller, *args, **kwargs):
        if twin.params.shank_mass > 5.0:
            raise PhysicallyImpossibleState("contraction out of range at t = 0.0500 s")
        return real_run(twin, controller, *args, **kwargs)

    monkeypatch.setattr(hurex_mj.sim.runner, "run", sometimes)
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
    old = tmp_path / "old.toml"
    old.write_text('[reference]\nkind = "step"\nstart_time = 2.0\n')
    assert cli.main(["scenarios", str(old)]) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("hurex-mj: error:")
    assert "reference.start_time was renamed to reference.start_s" in err and "CHANGELOG.md" in err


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
    assert "[0.01, 3600] s" in capsys.readouterr().err


@pytest.mark.slow
def test_full_paper_set_meets_the_targets(tmp_path):
    """The issue's targets on the full-length paper set (see REPORT.md for the numbers)."""
    from hurex_mj.analysis.targets import evaluate_targets

    out = tmp_path / "paper"
    result = hurex("paper", "--set", "paper", "--out", str(out), "--no-gain-study")
    assert result.returncode == 0, result.stderr
    assert not (out / "gain_study.json").exists()  # --no-gain-study skips the study
    records = json.loads((out / "metrics.json").read_text())
    results = evaluate_targets(records)
    failed = [r for r in results if not r.benchmark and not r.passed]
    assert not failed, "\n".join(f"{r.target}: required {r.required}, measured {r.measured}" for r in failed)
    # The compute-time targets depend on the machine's load: measured for every controller,
    # their verdict is the report's, not this test's.
    timing = [r for r in results if r.benchmark]
    assert len(timing) == 2 and all(r.passed is not None for r in timing), timing
