"""The command line against hostile input and interruptions (issue #8): one line and exit 2 for
every user error, before anything runs; nothing written outside --out; earlier results kept
whole; partial output under a name that says so."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hurex_mj import cli

MINIMAL = """description = "hostile"
[reference]
kind = "sine"
amplitude_deg = 5.0
period_s = 2.0
cycles = 1.0
"""


def write(path: Path, text: str | bytes) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
    return path


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.startswith("hurex-mj: error")]
    assert len(lines) == 1, err
    return lines[0]


@pytest.mark.parametrize("name", ["../escaped", "/tmp/absolute", "a/b", ".hidden", "x" * 65])
def test_a_scenario_name_never_becomes_a_path_outside_out(tmp_path, capsys, name):
    scenario = write(tmp_path / "case.toml", f'name = "{name}"\n' + MINIMAL)
    out = tmp_path / "out"
    assert cli.main(["run", str(scenario), "--out", str(out), "--duration", "0.05"]) == cli.EXIT_BAD_INPUT
    assert "name" in one_line_error(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case.toml"]  # nothing written anywhere


def test_two_scenarios_with_one_name_are_rejected_before_running(tmp_path, capsys):
    a = write(tmp_path / "a" / "case.toml", MINIMAL)
    b = write(tmp_path / "b" / "case.toml", MINIMAL)
    out = tmp_path / "out"
    status = cli.main(["paper", "--scenario", str(a), "--scenario", str(b), "--out", str(out), "--workers", "1"])
    assert status == cli.EXIT_BAD_INPUT
    line = one_line_error(capsys)
    assert str(a) in line and str(b) in line and "'case'" in line
    assert not out.exists()


def test_an_interrupted_rerun_keeps_every_earlier_record(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    argv = ["paper", "--scenario", "nominal_sine", "--scenario", "step_response", "--duration", "0.05",
            "--workers", "1", "--no-figures", "--out", str(out)]
    assert cli.main(argv) == cli.EXIT_OK
    before = json.loads((out / "metrics.json").read_text())
    assert len(before) == 4
    import hurex_mj.sim.runner

    real_run, calls = hurex_mj.sim.runner.run, []

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real_run(*args, **kwargs)

    monkeypatch.setattr(hurex_mj.sim.runner, "run", interrupted)
    assert cli.main(argv) == cli.EXIT_INTERRUPTED
    after = json.loads((out / "metrics.json").read_text())
    keys = lambda records: sorted((r["scenario"], r["controller"]) for r in records)  # noqa: E731
    assert keys(after) == keys(before)  # the redone one replaced, the three others kept
    assert sum(1 for r in after if r["wall_s"] != next(b["wall_s"] for b in before if (b["scenario"], b["controller"])
                                                         == (r["scenario"], r["controller"]))) == 1
    # the interrupted run's folder is the earlier one, whole; its partial output says so
    second = [r for r in before if (r["scenario"], r["controller"]) not in {(a["scenario"], a["controller"])
                                                                           for a in after if a not in before}]
    for record in second:
        assert (out / record["folder"] / "metrics.json").is_file()
    assert not list(out.rglob("*.partial*/metrics.json"))


def test_an_unreadable_earlier_metrics_file_is_kept_aside_and_reported(tmp_path, capsys):
    out = tmp_path / "out"
    write(out / "metrics.json", '[{"scenario": "nominal_sine", "controller": "pid", "rmse')
    argv = ["paper", "--scenario", "nominal_sine", "--duration", "0.05", "--workers", "1", "--no-figures",
            "--out", str(out)]
    assert cli.main(argv) == cli.EXIT_OK
    kept = list(out.glob("metrics.unreadable-*.json"))
    assert len(kept) == 1 and kept[0].read_text().endswith('"rmse')
    assert "could not be read" in capsys.readouterr().err and str(kept[0]) != str(out / "metrics.json")


def test_an_interrupted_run_leaves_the_earlier_folder_whole(tmp_path, monkeypatch):
    out = tmp_path / "out"
    argv = ["run", "nominal_sine", "--controller", "pid", "--duration", "0.05", "--out", str(out)]
    assert cli.main(argv) == cli.EXIT_OK
    folder = out / "nominal_sine" / "pid"
    earlier = {p.name: p.read_bytes() for p in folder.iterdir()}
    import hurex_mj.analysis.plots

    def interrupted(*args, **kwargs):  # after the log is written, before the figures
        raise KeyboardInterrupt

    monkeypatch.setattr(hurex_mj.analysis.plots, "plot_run", interrupted)
    assert cli.main(argv) == cli.EXIT_INTERRUPTED
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == earlier
    partial = out / "nominal_sine" / "pid.partial"
    assert partial.is_dir() and (partial / "log.npz").is_file()


@pytest.mark.parametrize("make_out, what", [
    (lambda tmp: write(tmp / "a_file", "x"), "is a file"),
    (lambda tmp: write(tmp / "a_file", "x") / "sub", "cannot be written"),
])
def test_a_bad_out_folder_is_rejected_before_the_simulation(tmp_path, capsys, monkeypatch, make_out, what):
    import hurex_mj.sim.runner

    monkeypatch.setattr(hurex_mj.sim.runner, "run", lambda *a, **k: pytest.fail("simulated before checking --out"))
    out = make_out(tmp_path)
    assert cli.main(["run", "nominal_sine", "--duration", "0.05", "--out", str(out)]) == cli.EXIT_BAD_INPUT
    line = one_line_error(capsys)
    assert "--out" in line and what in line


@pytest.mark.parametrize("content, fragment", [
    (b"\xff\xfe not text", "not UTF-8"),
    (("a = " + "[" * 5000 + "]" * 5000 + "\n").encode(), "nested too deeply"),
    ((MINIMAL + "[run]\nseed = 1" + "0" * 400 + "\n").encode(), "run.seed"),
    ((MINIMAL + "[plant]\nshank_mass_kg = 1" + "0" * 400 + "\n").encode(), "plant.shank_mass_kg"),
])
def test_pathological_files_are_one_line_user_errors(tmp_path, capsys, content, fragment):
    path = write(tmp_path / "bad.toml", content)
    assert cli.main(["scenarios", str(path)]) == cli.EXIT_BAD_INPUT
    line = one_line_error(capsys)
    assert str(path) in line and fragment in line and len(line) < 400


def test_a_folder_given_as_a_scenario_file_is_a_user_error(tmp_path, capsys):
    folder = tmp_path / "case.toml"
    folder.mkdir()
    assert cli.main(["scenarios", str(folder)]) == cli.EXIT_BAD_INPUT
    assert "case.toml" in one_line_error(capsys)


def test_an_internal_error_is_not_reported_as_bad_input(tmp_path, capsys, monkeypatch):
    import hurex_mj.sim.runner

    def broken(*args, **kwargs):
        raise ValueError("an internal defect")

    monkeypatch.setattr(hurex_mj.sim.runner, "run", broken)
    status = cli.main(["run", "nominal_sine", "--duration", "0.05", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert status == cli.EXIT_FAILED
    assert "internal error" in err and "Traceback" in err and "an internal defect" in err


def test_an_empty_patient_table_is_the_default_patient(tmp_path):
    from hurex_mj.plant.patient import PatientKnee
    from hurex_mj.sim.scenario import load_scenario

    assert load_scenario(write(tmp_path / "none.toml", MINIMAL)).disturbances == ()
    assert load_scenario(write(tmp_path / "empty.toml", MINIMAL + "[patient]\n")).disturbances == (PatientKnee(),)


@pytest.mark.parametrize("extra, key", [
    ("[plant]\ntimestep_s = 0.003\n", "plant.timestep_s"),
    ("[plant]\ntimestep_s = 0.01\n", "plant.timestep_s"),
    ("[run]\nduration_s = 0.01\n[controller]\nsample_time = 0.02\n", "run.duration_s"),
])
def test_values_that_cannot_run_are_caught_when_the_file_is_loaded(tmp_path, capsys, extra, key):
    path = write(tmp_path / "case.toml", MINIMAL + extra)
    assert cli.main(["scenarios", str(path)]) == cli.EXIT_BAD_INPUT
    line = one_line_error(capsys)
    assert str(path) in line and key in line


def test_a_reference_shorter_than_a_tick_is_caught_at_load(tmp_path, capsys):
    text = MINIMAL.replace("period_s = 2.0\ncycles = 1.0", "period_s = 0.004\ncycles = 1.0")
    path = write(tmp_path / "short.toml", text)
    assert cli.main(["scenarios", str(path)]) == cli.EXIT_BAD_INPUT
    line = one_line_error(capsys)
    assert "reference" in line and "tick" in line


@pytest.mark.parametrize("argv, fragment", [
    (["run", "nominal_sine", "--out", ""], "--out"),
    (["run", "nominal_sine", "--controller", ""], "--controller"),
    (["run", "nominal_sine", "--controller", "lqr"], "--controller"),
    (["run", "nominal_sine", "--duration", "nan"], "--duration"),
    (["paper", "--workers", "0"], "--workers"),
    (["bench", "--seconds", "0"], "--seconds"),
])
def test_bad_flags_are_one_line_before_anything_runs(tmp_path, capsys, monkeypatch, argv, fragment):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as info:
        cli.main(argv)
    assert info.value.code == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and fragment in err, err
    assert list(tmp_path.iterdir()) == []


def test_params_of_a_scenario_checks_the_whole_file(tmp_path, capsys):
    path = write(tmp_path / "nan.toml", MINIMAL.replace("amplitude_deg = 5.0", "amplitude_deg = nan"))
    assert cli.main(["params", "--scenario", str(path)]) == cli.EXIT_BAD_INPUT
    assert "amplitude_deg" in one_line_error(capsys)


@pytest.mark.parametrize("supply", [0.5, 1.0])
def test_a_supply_too_low_for_the_rest_state_is_rejected_at_load(tmp_path, capsys, supply):
    path = write(tmp_path / "low.toml", MINIMAL + f"[plant]\nsupply_pressure_bar = {supply}\n")
    assert cli.main(["scenarios", str(path)]) == cli.EXIT_BAD_INPUT
    line = one_line_error(capsys)
    assert "plant.supply_pressure_bar" in line and "bar" in line


def test_a_run_longer_than_the_longest_is_rejected_at_load(tmp_path, capsys):
    path = write(tmp_path / "long.toml", MINIMAL.replace("period_s = 2.0\ncycles = 1.0", "period_s = 3600.0\ncycles = 3.0"))
    assert cli.main(["scenarios", str(path)]) == cli.EXIT_BAD_INPUT
    assert "longest run" in one_line_error(capsys)


def test_the_api_names_bad_arguments():
    import numpy as np

    import hurex_mj
    from hurex_mj.core.fields import InputError
    from hurex_mj.envs import dm_env as env

    with pytest.raises(InputError, match="TwinParams"):
        hurex_mj.KneeTwin("x")
    with pytest.raises(InputError, match="duration"):
        hurex_mj.KneeTwin().step((0.5, 0.5), 1e9)
    with pytest.raises(InputError, match="scenario"):
        env.load(5)
    environment = env.load("nominal_sine")
    environment.reset()
    for action in (np.array([0.1]), [0.1, 0.2, 0.3], None, [1 + 1j, 0.0], {0: 1, 1: 2}):
        with pytest.raises(InputError, match="action"):
            environment.step(action)


def test_an_unsupported_video_extension_names_out_not_a_temporary_file(tmp_path, capsys):
    assert cli.main(["video", "nominal_sine", "--out", str(tmp_path / "x.avi"), "--duration", "0.1"]) == 2
    err = capsys.readouterr().err
    assert "x.avi" in err and ".tmp-" not in err


def test_a_patient_the_device_cannot_hold_is_rejected_at_load(tmp_path, capsys):
    """Each value in range, together beyond the device: the knee would be pushed through the
    end stop within tens of ms. Static capacity from eq 10 with a PMA at the supply."""
    text = MINIMAL + "[patient]\nstiffness_nm_per_rad = 500.0\nrest_angle_deg = 143.0\n"
    path = write(tmp_path / "strong.toml", text)
    assert cli.main(["scenarios", str(path)]) == cli.EXIT_BAD_INPUT
    line = one_line_error(capsys)
    assert "patient" in line and "N m" in line and "stiffness_nm_per_rad" in line


def test_cable_torque_limits_follow_eq10_at_the_supply():
    from hurex_mj.physics import pma
    from hurex_mj.physics.params import TwinParams
    from hurex_mj.physics.statics import cable_torque_limits

    params = TwinParams()
    for knee in (-1.0, 0.0, 0.7):
        low, high = cable_torque_limits(params, knee)
        c0 = params.initial_contraction + params.pulley_radius * (knee + 3.141592653589793 / 4)
        c1 = params.initial_contraction + params.pulley_radius * (3.141592653589793 / 4 - knee)
        f0 = float(pma.force_from_pressure(100 * c0 / 0.3, 6.0))
        f1 = float(pma.force_from_pressure(100 * c1 / 0.3, 6.0))
        assert high == pytest.approx(f0 * 0.02, rel=1e-12) and low == pytest.approx(-f1 * 0.02, rel=1e-12)


def test_a_rerun_marks_the_earlier_comparison_stale_until_a_new_one_is_made(tmp_path):
    out = tmp_path / "out"
    argv = ["run", "nominal_sine", "--duration", "0.05", "--out", str(out)]
    assert cli.main(argv) == cli.EXIT_OK
    folder = out / "nominal_sine"
    assert (folder / "comparison.png").is_file()
    assert cli.main(argv[:2] + ["--controller", "pid"] + argv[2:]) == cli.EXIT_OK  # pid redone alone
    assert not (folder / "comparison.png").exists() and (folder / "comparison_stale.png").is_file()
    assert cli.main(argv) == cli.EXIT_OK
    assert (folder / "comparison.png").is_file() and not (folder / "comparison_stale.png").exists()


def test_a_disturbance_that_starts_after_the_run_is_rejected_at_load(tmp_path, capsys):
    """The sine lasts 2 s; a pulse at 5 s would never act (issue #8, found by the hostile test)."""
    scenario = write(tmp_path / "late.toml", MINIMAL + '[[disturbance]]\nkind = "torque_pulse"\nstart_s = 5.0\n'
                     'duration_s = 0.1\npeak_nm = 1.0\n')
    assert cli.main(["scenarios", str(scenario)]) == cli.EXIT_BAD_INPUT
    line = one_line_error(capsys)
    assert "disturbance[0].start_s" in line and "[0, 2) s" in line


@pytest.mark.parametrize("fps", ["0.001", "0.5"])
def test_a_video_slower_than_a_frame_a_second_is_rejected(tmp_path, capsys, fps):
    out = tmp_path / "v.mp4"
    with pytest.raises(SystemExit) as exit_:
        cli.main(["video", "nominal_sine", "--fps", fps, "--out", str(out), "--duration", "0.1"])
    assert exit_.value.code == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "Traceback" not in err and "--fps" in err and "[1, 120] frames/s" in err
    assert not out.exists()


@pytest.mark.parametrize("argv", [["sweep-schema", "--update", "{folder}"], ["demo", "--out", "{file}"]])
def test_an_output_of_the_wrong_kind_is_one_line_and_exit_2(tmp_path, capsys, argv):
    """Issue 26 item 10: `sweep-schema --update DIR` and `demo --out EXISTING_FILE` were
    IsADirectoryError and FileExistsError tracebacks, "internal error"."""
    folder, file = tmp_path / "folder", tmp_path / "file"
    folder.mkdir()
    file.write_text("kept")
    argv = [a.format(folder=folder, file=file) for a in argv]
    assert cli.main(argv) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "internal error" not in err and argv[-1] in err
    assert file.read_text() == "kept" and not any(folder.iterdir())
