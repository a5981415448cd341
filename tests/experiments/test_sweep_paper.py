"""`hurex-mj paper --sweeps`: the shipped sweeps run into <out>/sweeps/ and add a section to REPORT.md."""

from __future__ import annotations

from pathlib import Path

from hurex_mj.cli.app import build_parser
from hurex_mj.experiments.sweep.paper import add_to_report, check_shipped_sweeps, report_section, run_shipped_sweeps


def test_the_shipped_sweeps_add_their_summaries_to_the_report(tmp_path: Path) -> None:
    specs = check_shipped_sweeps(tmp_path, duration=0.5, limit=1)
    done = run_shipped_sweeps(specs, tmp_path, workers=1, duration=0.5, limit=1)
    assert [s.name for s, _ in done] == ["robustness", "valve_sizing"]
    assert all(r.ran == 2 and len(r.rows) == 2 for _, r in done)
    report = tmp_path / "REPORT.md"
    report.write_text("# Report\n\nthe paper's part\n", encoding="utf-8")
    add_to_report(report, report_section(done, tmp_path))
    text = report.read_text(encoding="utf-8")
    assert text.startswith("# Report\n\nthe paper's part\n\n## Sweeps")
    for name in ("robustness", "valve_sizing"):
        assert f"### `{name}`" in text and f"sweeps/{name}/SWEEP.md" in text
        assert (tmp_path / "sweeps" / name / "SWEEP.md").is_file()
    assert "#### Smallest `nominal.valve_area_max_m2`" in text and text.count("#### Summary per controller") == 2


def test_paper_takes_the_flag_default_off() -> None:
    parser = build_parser()
    assert parser.parse_args(["paper"]).sweeps is False
    assert parser.parse_args(["paper", "--sweeps"]).sweeps is True
