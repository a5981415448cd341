"""`hurex-mj identify`: where it writes by default and what its help promises (issue 24)."""

from __future__ import annotations

from pathlib import Path

from hurex_mj import cli


def test_identify_device_writes_under_out_by_default(tmp_path: Path, monkeypatch, capsys) -> None:
    """Without --out it wrote nothing; now out/identify/device, as every command writes under out/."""
    monkeypatch.chdir(tmp_path)
    assert cli.main(["identify", "device", "--seeds", "1", "--duration", "5"]) == cli.EXIT_OK
    folder = tmp_path / "out" / "identify" / "device"
    assert sorted(p.name for p in folder.iterdir()) == ["device_nominal.toml", "device_report.md"]
    report = (folder / "device_report.md").read_text()
    assert report in capsys.readouterr().out  # the report printed is the one written


def test_each_identify_help_promises_only_what_it_writes(capsys) -> None:
    """`identify device --help` promised plots it does not write."""
    helps = {}
    for what in ("pma", "device"):
        try:
            cli.main(["identify", what, "--help"])
        except SystemExit as stop:
            assert stop.code == 0
        helps[what] = " ".join(capsys.readouterr().out.split())
    assert "plots" not in helps["device"] and "out/identify/device" in helps["device"]
    assert "plots" in helps["pma"] and "out/identify/pma" in helps["pma"]
