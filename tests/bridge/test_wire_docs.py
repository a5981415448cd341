"""The bridge's documentation holds the wire tables wire.py generates, and the wire's codes are the supervisor's."""

from __future__ import annotations

from pathlib import Path

import pytest

from hurex_mj import cli
from hurex_mj.bridge import wire
from hurex_mj.bridge.remote import RESEND_S
from hurex_mj.bridge.settings import BridgeSettings
from hurex_mj.cli.serve import FLAGS
from hurex_mj.cli.wire import WIRE_BEGIN, WIRE_END, with_wire_tables
from hurex_mj.sim.supervisor import CAUSES, SAFE_STATES

DOC = Path(__file__).resolve().parents[2] / "docs" / "bridge.md"


def _doc() -> str:
    if not DOC.is_file():
        pytest.skip(f"not run from a source checkout ({DOC} is absent)")
    return DOC.read_text(encoding="utf-8")


def test_docs_hold_the_generated_wire_tables() -> None:
    text = _doc()
    assert text.count(WIRE_BEGIN) == 1 and text.count(WIRE_END) == 1
    assert with_wire_tables(text) == text, "docs/bridge.md's wire tables are out of date: run `make docs`"
    block = text.split(WIRE_BEGIN)[1].split(WIRE_END)[0]
    for layout in wire.LAYOUTS.values():
        assert f"**{layout.name}** (kind {layout.kind}," in block, layout.name


def test_the_wire_command_prints_the_tables(capsys) -> None:
    assert cli.main(["wire"]) == 0
    assert capsys.readouterr().out.strip() == wire.markdown_tables().strip()


def test_wire_update_rewrites_only_the_block(tmp_path, capsys) -> None:
    doc = tmp_path / "bridge.md"
    doc.write_text(f"# Title\n\nhand-written\n\n{WIRE_BEGIN}\nstale\n{WIRE_END}\n\nafter\n", encoding="utf-8")
    assert cli.main(["wire", "--update", str(doc)]) == 0
    text = doc.read_text(encoding="utf-8")
    assert "stale" not in text and text.startswith("# Title\n\nhand-written\n\n") and text.endswith(f"{WIRE_END}\n\nafter\n")
    assert wire.markdown_table(wire.MEASUREMENT) in text
    assert with_wire_tables(text) == text  # a second update changes nothing
    assert [p.name for p in tmp_path.iterdir()] == ["bridge.md"]  # no temporary file left behind


def test_wire_update_needs_the_markers(tmp_path, capsys) -> None:
    doc = tmp_path / "bridge.md"
    doc.write_text("no markers here\n", encoding="utf-8")
    assert cli.main(["wire", "--update", str(doc)]) == 2
    assert "marker" in capsys.readouterr().err
    assert doc.read_text(encoding="utf-8") == "no markers here\n"
    assert cli.main(["wire", "--update", str(tmp_path / "absent.md")]) == 2


def test_cause_codes_are_the_supervisors_causes_in_order() -> None:
    assert wire.CAUSE_CODES == CAUSES, "a cause changed: update wire.CAUSE_CODES and bump wire.VERSION"


def test_safe_state_codes_are_the_supervisors_safe_states_in_order() -> None:
    assert wire.SAFE_STATE_CODES == SAFE_STATES, "a safe state changed: update wire.SAFE_STATE_CODES and bump wire.VERSION"


def test_the_options_table_gives_the_declared_defaults() -> None:
    """Every setting `serve` takes on the command line has its row, with BridgeSettings' default;
    the lockstep resend period the session section states is remote.RESEND_S."""
    rows = {line.split("`")[1].split()[0]: line for line in _doc().splitlines() if line.startswith("| `--")}
    for flag, name in FLAGS.items():
        assert flag in rows, f"docs/bridge.md's options table has no row for {flag}"
        assert f"| `{getattr(BridgeSettings(), name)}` |" in rows[flag], f"{flag}'s default in docs/bridge.md is stale"
    assert f"again every {RESEND_S:g} s" in " ".join(_doc().split()), "the lockstep resend period in docs/bridge.md is stale"
