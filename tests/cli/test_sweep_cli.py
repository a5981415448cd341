"""`hurex-mj sweep`: bad specs and options exit 2 before any case runs; a quick sweep runs, resumes and says so."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from hurex_mj.cli.sweep import with_sweep_schema
from hurex_mj.core.fields import FieldError
from hurex_mj.core.resources import scenario_dir
from hurex_mj.experiments.sweep.design import design_points
from hurex_mj.experiments.sweep.spec import load_sweep, sweep_dir

SPEC = """
base = "nominal_sine"
controllers = ["ff_pid"]
[design]
kind = "grid"
[[axis]]
key = "plant.knee_friction_scale"
values = [0.5, 1.5]
"""


def hurex(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    return subprocess.run([sys.executable, "-m", "hurex_mj", *args], capture_output=True, text=True, env=env,
                          cwd=tempfile.gettempdir(), timeout=600)


@pytest.mark.parametrize("change, words", [
    (("values = [0.5, 1.5]", "values = [0.5, 11.0]"), "plant.knee_friction_scale = 11.0 x nominal is outside the "
                                                        "allowed range (0, 10] x nominal"),
    (('key = "plant.knee_friction_scale"', 'key = "plant.knee_fricton_scale"'), "did you mean 'knee_friction_scale'"),
    (('kind = "grid"', 'kind = "grid"\nseed = 2'), "a grid has no cases or seed"),
])
def test_a_bad_spec_exits_2_in_one_line_before_any_case_runs(tmp_path: Path, change, words: str) -> None:
    spec = tmp_path / "bad.toml"
    spec.write_text(SPEC.replace(*change), encoding="utf-8")
    out = tmp_path / "out"
    result = hurex("sweep", str(spec), "--out", str(out))
    assert result.returncode == 2, result.stderr
    assert words in result.stderr and str(spec) in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr
    assert not out.exists()


@pytest.mark.parametrize("args, words", [
    (["no_such_sweep"], "not found"),
    (["robustness", "--workers", "0"], "--workers"),
    (["robustness", "--backend", "slurm"], "--backend"),
    (["robustness", "--limit", "0"], "--limit"),
    (["robustness", "--duration", "-1"], "--duration"),
])
def test_bad_arguments_exit_2(args: list[str], words: str) -> None:
    result = hurex("sweep", *args)
    assert result.returncode == 2 and words in result.stderr, result.stderr


def test_a_limited_short_sweep_runs_then_resumes(tmp_path: Path) -> None:
    out = tmp_path / "out"
    first = hurex("sweep", "robustness", "--limit", "2", "--duration", "1", "--workers", "1", "--out", str(out))
    assert first.returncode == 0, first.stderr
    assert "2 cases x 2 controllers = 4 runs; 0 already done, 4 to run" in first.stderr
    assert first.stdout.strip() == str(out / "SWEEP.md")
    again = hurex("sweep", "robustness", "--limit", "3", "--duration", "1", "--workers", "1", "--out", str(out))
    assert again.returncode == 0, again.stderr
    assert "ran 2, reused 4" in again.stderr
    text = (out / "SWEEP.md").read_text(encoding="utf-8")
    cases = len(design_points(load_sweep("robustness")))  # the whole design: --limit runs a part of it
    assert f"{cases} cases x 2 controllers = {2 * cases} runs: 6 done, {2 * cases - 6} not run yet" in text
    assert f"Partial: 6 of {2 * cases} runs" in text


def test_the_sweeps_readme_holds_the_generated_schema() -> None:
    readme = (sweep_dir() / "README.md").read_text(encoding="utf-8")
    assert with_sweep_schema(readme) == readme, "scenarios/sweeps/README.md is out of date: run `make docs`"
    for key in ("`base`", "`kind`", "`distribution`", "`spacing`", "`at_most`", "`within_deg`"):
        assert key in readme


def test_the_shipped_specs_are_package_data() -> None:
    assert sweep_dir() == scenario_dir() / "sweeps"
    assert {p.name for p in sweep_dir().glob("*.toml")} >= {"robustness.toml", "valve_sizing.toml"}
    root = Path(__file__).resolve().parents[2]
    if not (root / "pyproject.toml").is_file():
        pytest.skip("not run from a source checkout")
    import tomllib

    data = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))
    globs = data["tool"]["setuptools"]["package-data"]["hurex_mj.scenarios.sweeps"]
    assert "*.toml" in globs and "*.md" in globs


def test_a_registered_backend_is_offered_and_is_the_one_that_runs(tmp_path: Path, monkeypatch, capsys) -> None:
    """The registry the CLI offers is the one make_backend builds from: a toy backend added
    in this test alone runs the sweep's tasks (before, a new name silently ran locally)."""
    from hurex_mj.cli.app import run_command
    from hurex_mj.experiments.sweep import backends
    from hurex_mj.experiments.sweep.task import run_group

    ran: list[str] = []

    class ToyBackend:
        name = "toy"

        def __init__(self, workers: int) -> None:
            self.workers = workers

        def run(self, tasks):
            for task in tasks:
                ran.append(task.case_id)
                yield from run_group([task])

    monkeypatch.setitem(backends.SWEEP_BACKENDS, "toy", lambda workers, address: ToyBackend(workers))
    spec = tmp_path / "toy.toml"
    spec.write_text(SPEC, encoding="utf-8")
    status = run_command(["sweep", str(spec), "--backend", "toy", "--workers", "3", "--duration", "0.2",
                          "--out", str(tmp_path / "out")])
    assert status == 0, capsys.readouterr().err
    assert ran == ["case-00000", "case-00001"]
    assert "to run on toy (3 workers)" in capsys.readouterr().err
    assert isinstance(backends.make_backend("toy", 2), ToyBackend)
    with pytest.raises(FieldError, match="backend = 'slurm' is not allowed; allowed values: local, processes, ray, "
                                         "toy"):
        backends.make_backend("slurm", 1)


def test_an_address_without_the_ray_backend_is_refused_before_any_case_runs(tmp_path: Path) -> None:
    """Issue 26 item 10: `--address` without `--backend ray` was silently ignored."""
    from hurex_mj import cli

    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC, encoding="utf-8")
    status = cli.main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--address", "auto"])
    assert status == cli.EXIT_BAD_INPUT and not (tmp_path / "out").exists()


def test_an_unreachable_ray_cluster_is_one_line_and_exit_1(tmp_path: Path, monkeypatch, capsys) -> None:
    """Issue 26 item 10: `--backend ray --address ray://127.0.0.1:1` ended in a ConnectionError
    traceback after Ray's time-out (Ray's init is replaced here by one that fails at once)."""
    from hurex_mj import cli
    from hurex_mj.experiments.sweep import backends

    class NoCluster:
        @staticmethod
        def is_initialized() -> bool:
            return False

        @staticmethod
        def init(**kwargs):
            raise ConnectionError(f"Failed to connect to the cluster at {kwargs['address']}")

    monkeypatch.setattr(backends, "import_ray", lambda: NoCluster)
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC, encoding="utf-8")
    status = cli.main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--backend", "ray",
                       "--address", "ray://127.0.0.1:1"])
    err = capsys.readouterr().err
    assert status == cli.EXIT_FAILED and "no Ray cluster at --address ray://127.0.0.1:1" in err
    assert "Traceback" not in err and "internal error" not in err
