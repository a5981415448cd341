"""Symbolic links inside --out (issue 26 item 9): no command writes through one (it would
replace or delete another folder's files); each refuses in one line naming the link, exit 2,
before anything runs. The --out folder itself may be a link: the user chose it."""

from __future__ import annotations

from pathlib import Path

import pytest

from hurex_mj import cli
from hurex_mj.core.fields import InputError
from hurex_mj.core.files import refuse_links, staging_folder

SWEEP_SPEC = """
base = "nominal_sine"
controllers = ["ff_pid"]
[design]
kind = "grid"
[[axis]]
key = "plant.knee_friction_scale"
values = [0.5, 1.5]
"""


def elsewhere_with_a_file(tmp_path: Path, name: str = "elsewhere") -> tuple[Path, Path]:
    """A folder outside --out holding `pid/keep.txt`, which no run may touch."""
    folder = tmp_path / name
    (folder / "pid").mkdir(parents=True)
    keep = folder / "pid" / "keep.txt"
    keep.write_text("not hurex-mj's", encoding="utf-8")
    return folder, keep


def the_error(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err and "internal error" not in err, err
    lines = [line for line in err.splitlines() if line.startswith("hurex-mj: error")]
    assert len(lines) == 1, err
    return lines[0]


def untouched(folder: Path, keep: Path) -> None:
    assert keep.read_text(encoding="utf-8") == "not hurex-mj's"
    assert sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*")) == ["pid", "pid/keep.txt"]


def test_run_refuses_a_linked_scenario_folder_and_leaves_its_target_alone(tmp_path, capsys):
    elsewhere, keep = elsewhere_with_a_file(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "nominal_sine").symlink_to(elsewhere, target_is_directory=True)
    status = cli.main(["run", "nominal_sine", "--controller", "pid", "--out", str(out), "--duration", "0.05",
                       "--no-figures"])
    assert status == cli.EXIT_BAD_INPUT
    line = the_error(capsys)
    assert f"{out / 'nominal_sine'} is a symbolic link" in line
    untouched(elsewhere, keep)


def test_run_refuses_a_link_at_the_partial_folder_in_one_line(tmp_path, capsys):
    elsewhere, keep = elsewhere_with_a_file(tmp_path)
    out = tmp_path / "out"
    (out / "nominal_sine").mkdir(parents=True)
    (out / "nominal_sine" / "pid.partial").symlink_to(elsewhere, target_is_directory=True)
    status = cli.main(["run", "nominal_sine", "--controller", "pid", "--out", str(out), "--duration", "0.05",
                       "--no-figures"])
    assert status == cli.EXIT_BAD_INPUT
    assert f"{out / 'nominal_sine' / 'pid.partial'} is a symbolic link" in the_error(capsys)
    untouched(elsewhere, keep)


@pytest.mark.parametrize("name", ["ff_pid", "ff_pid.partial"])
def test_paper_refuses_a_linked_run_folder_before_anything_runs(tmp_path, capsys, name):
    elsewhere, keep = elsewhere_with_a_file(tmp_path)
    out = tmp_path / "out"
    (out / "nominal_sine").mkdir(parents=True)
    (out / "nominal_sine" / name).symlink_to(elsewhere / "pid", target_is_directory=True)
    status = cli.main(["paper", "--scenario", "nominal_sine", "--out", str(out), "--duration", "0.05", "--workers",
                       "1", "--no-figures", "--no-gain-study"])
    assert status == cli.EXIT_BAD_INPUT
    assert f"{out / 'nominal_sine' / name} is a symbolic link" in the_error(capsys)
    untouched(elsewhere, keep)
    assert not (out / "metrics.json").exists()  # refused before any run


def test_sweep_refuses_a_linked_cases_folder_before_any_case_runs(tmp_path, capsys):
    pytest.importorskip("pyarrow", reason="pyarrow (the sweep's table) is not installed")
    elsewhere, keep = elsewhere_with_a_file(tmp_path)
    spec = tmp_path / "spec.toml"
    spec.write_text(SWEEP_SPEC, encoding="utf-8")
    out = tmp_path / "out"
    out.mkdir()
    (out / "cases").symlink_to(elsewhere, target_is_directory=True)
    status = cli.main(["sweep", str(spec), "--out", str(out), "--workers", "1"])
    assert status == cli.EXIT_BAD_INPUT
    assert f"{out / 'cases'} is a symbolic link" in the_error(capsys)
    untouched(elsewhere, keep)


def test_the_output_folder_itself_may_be_a_link(tmp_path, capsys):
    real = tmp_path / "real"
    real.mkdir()
    out = tmp_path / "out"
    out.symlink_to(real, target_is_directory=True)
    status = cli.main(["run", "nominal_sine", "--controller", "pid", "--out", str(out), "--duration", "0.05",
                       "--no-figures"])
    assert status == cli.EXIT_OK, capsys.readouterr().err
    assert (real / "nominal_sine" / "pid" / "metrics.json").exists()


def test_refuse_links_checks_every_level_below_the_root_only(tmp_path):
    root = tmp_path / "root"
    (root / "a").mkdir(parents=True)
    (root / "a" / "b").symlink_to(tmp_path, target_is_directory=True)
    assert refuse_links(root, root / "a" / "c" / "d") == root / "a" / "c" / "d"  # nothing linked on the way
    with pytest.raises(InputError, match="b is a symbolic link"):
        refuse_links(root, root / "a" / "b" / "x")
    broken = root / "a" / "broken"
    broken.symlink_to(tmp_path / "gone")
    with pytest.raises(InputError, match="broken is a symbolic link"):
        refuse_links(root, broken / "x")
    with pytest.raises(InputError, match="is a symbolic link"):
        staging_folder(root / "a" / "b")
