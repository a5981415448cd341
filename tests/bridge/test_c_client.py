"""The C client of examples/bridge: its offsets are wire.py's, and compiled, it runs the nominal sine through the bridge.

The run needs a C compiler (``cc``, ``gcc`` or ``clang``) and skips, naming it, without one.
"""

from __future__ import annotations

import re
import shutil
import socket
import struct
import subprocess
from pathlib import Path

import pytest

from hurex_mj.bridge import wire

SOURCE = Path(__file__).resolve().parents[2] / "examples" / "bridge" / "pd_client.c"
COMPILERS = ("cc", "gcc", "clang")


def _source() -> str:
    if not SOURCE.is_file():
        pytest.skip(f"not run from a source checkout ({SOURCE} is absent)")
    return SOURCE.read_text(encoding="utf-8")


def _defines(source: str) -> dict[str, int]:
    return {m[1]: int(m[2]) for m in re.finditer(r"^#define ([A-Z][A-Z0-9_]*) (\d+)\b", source, re.M)}


def _offsets(layout: wire.Layout) -> dict[str, tuple[int, str]]:
    """Slot name -> (byte offset, struct code) in `layout`'s datagram."""
    found, offset = {}, 0
    for slot in layout.all_slots:
        found[slot.name] = (offset, slot.code)
        offset += struct.calcsize("<" + slot.code)
    return found


def _c_strings(source: str, name: str) -> tuple[str, ...]:
    body = re.search(rf"\b{name}\[\] = \{{([^}}]*)\}}", source)
    assert body, f"no string table {name} in {SOURCE.name}"
    return tuple(re.findall(r'"([^"]*)"', body[1]))


def _slot_of(define: str) -> tuple[int, str]:
    """(offset, struct code) that wire.py declares for an ``OFF_<LAYOUT>_<FIELD>`` name."""
    rest = define.removeprefix("OFF_")
    if rest.startswith("HEADER_"):
        field = rest.removeprefix("HEADER_").lower()
        at = {_offsets(layout)[field] for layout in wire.LAYOUTS.values()}
        assert len(at) == 1, f"{field} is not at one place in every header"
        return at.pop()
    layout = next((la for la in wire.LAYOUTS.values() if rest.startswith(la.name + "_")), None)
    assert layout is not None, f"{define}: no layout of wire.py starts its name"
    field = rest.removeprefix(layout.name + "_").lower()
    assert field in layout.names, f"{define}: {layout.name} has no field {field!r}"
    return _offsets(layout)[field]


def test_the_c_offsets_are_those_of_wire_py() -> None:
    """Every OFF_, SIZE_ and KIND_ #define of the C client equals wire.py's layout, the
    client writes every field of what it sends, and each access reads the slot's width."""
    source = _source()
    defines = _defines(source)
    assert defines["WIRE_VERSION"] == wire.VERSION
    assert defines["SCENARIO_BYTES"] == wire.NAME_BYTES
    by_name = {layout.name: layout for layout in wire.LAYOUTS.values()}
    assert {k.removeprefix("KIND_"): v for k, v in defines.items() if k.startswith("KIND_")} == \
        {name: layout.kind for name, layout in by_name.items()}
    assert {k.removeprefix("SIZE_"): v for k, v in defines.items() if k.startswith("SIZE_")} == \
        {name: layout.size for name, layout in by_name.items()}
    offsets = {k: v for k, v in defines.items() if k.startswith("OFF_")}
    assert len(offsets) >= 20, f"only {len(offsets)} OFF_ defines parsed: has the C file's style changed?"
    wrong = {k: (v, _slot_of(k)[0]) for k, v in offsets.items() if _slot_of(k)[0] != v}
    assert not wrong, f"C offsets that differ from wire.py's (C, wire.py): {wrong}"
    for layout in (wire.HELLO, wire.COMMAND):  # what the client sends, it writes whole
        missing = [s.name for s in layout.slots if f"OFF_{layout.name}_{s.name.upper()}" not in offsets]
        assert not missing, f"{layout.name} fields the C client does not write: {missing}"

    widths = {"B": 1, "H": 2, "I": 4, "Q": 8}
    accesses = 0
    for m in re.finditer(r"\b(get_le|put_le)\(\w+ \+ (OFF_\w+), (?:\w+, )?(\d+)\)", source):
        code = _slot_of(m[2])[1]
        assert widths.get(code) == int(m[3]), f"{m[0]}: wire.py's {m[2]} is {code!r}"
        accesses += 1
    for m in re.finditer(r"\b(get_f64|put_f64)\(\w+ \+ (OFF_\w+)", source):
        assert _slot_of(m[2])[1] == "d", f"{m[0]}: wire.py's {m[2]} is no float64"
        accesses += 1
    for m in re.finditer(r"\w+\[(OFF_\w+)\]", source):
        assert widths.get(_slot_of(m[1])[1]) == 1, f"{m[0]}: wire.py's {m[1]} is not one byte"
        accesses += 1
    assert accesses >= 20, f"only {accesses} field accesses parsed: has the C file's style changed?"
    assert _c_strings(source, "SAFE_STATES") == wire.SAFE_STATE_CODES
    assert _c_strings(source, "END_REASONS") == wire.END_REASONS


def _compiler() -> str:
    for name in COMPILERS:
        path = shutil.which(name)
        if path:
            return path
    pytest.skip(f"no C compiler on PATH (looked for {', '.join(COMPILERS)}): the C client is not compiled or run")


@pytest.fixture(scope="module")
def pd_client(tmp_path_factory) -> Path:
    """The C client, compiled as docs/bridge.md says."""
    _source()
    exe = tmp_path_factory.mktemp("c_client") / "pd_client"
    command = [_compiler(), "-std=c99", "-O2", "-Wall", "-Wextra", "-o", str(exe), str(SOURCE), "-lm"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"{' '.join(command)} failed:\n{done.stderr}"
    return exe


def _stop(*processes: subprocess.Popen) -> None:
    for process in processes:
        if process.poll() is None:
            process.kill()
            process.wait(timeout=30)


def test_the_c_client_gives_up_on_a_silent_server(pd_client) -> None:
    """A server that welcomes and then goes silent: the client exits 1 with its message."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as server:
        server.bind(("127.0.0.1", 0))
        server.settimeout(30)
        client = subprocess.Popen([str(pd_client), "127.0.0.1", str(server.getsockname()[1])],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            data, peer = server.recvfrom(wire.MAX_SIZE)
            layout, hello = wire.parse(data)
            assert layout is wire.HELLO and hello["token"] == 0
            server.sendto(wire.pack(wire.WELCOME, 12345, nonce=hello["nonce"], sample_time=0.01, n_ticks=10, clock=0,
                                    deadline=5.0, held_ticks=1, scenario=wire.encode_name("silent")), peer)
            _, err = client.communicate(timeout=60)
        finally:
            _stop(client)
    assert client.returncode == 1
    assert "no datagram from the server for 5 s" in err, err
