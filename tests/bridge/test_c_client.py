"""The C client of examples/bridge: its offsets are wire.py's, and compiled, it runs the nominal sine through the bridge.

The run needs a C compiler (``cc``, ``gcc`` or ``clang``) and skips, naming it, without one.
"""

from __future__ import annotations

import json
import math
import queue
import re
import shutil
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from hurex_mj.bridge import wire
from hurex_mj.sim.build import make_reference
from hurex_mj.sim.scenario import load_scenario

SOURCE = Path(__file__).resolve().parents[2] / "examples" / "bridge" / "pd_client.c"
COMPILERS = ("cc", "gcc", "clang")
#: Bounds on each process, s: generous for a 2-core machine shared with other jobs.
START_TIMEOUT_S = 120.0
RUN_TIMEOUT_S = 300.0
LISTENING = re.compile(r"^hurex-mj serve: listening on (\S+):(\d+)$")
RESULT = re.compile(r"^pd_client: (\d+) ticks, RMSE (\S+) deg$", re.M)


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


def _lines(stream, into: queue.Queue, kept: list[str]) -> None:
    for line in stream:
        kept.append(line)
        into.put(line)
    into.put(None)


def _stop(*processes: subprocess.Popen) -> None:
    for process in processes:
        if process.poll() is None:
            process.kill()
            process.wait(timeout=30)


def test_the_c_client_runs_the_nominal_sine_through_the_bridge(pd_client, tmp_path, capsys, record_property) -> None:
    out = tmp_path / "out"
    server_out = (tmp_path / "serve.out").open("w", encoding="utf-8")
    # the installed package: run outside the source tree, whose hurex_mj `-m` would find first
    server = subprocess.Popen([sys.executable, "-m", "hurex_mj", "serve", "nominal_sine", "--port", "0",
                               "--duration", "10", "--no-figures", "--out", str(out)],
                              stdout=server_out, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    server_err: list[str] = []
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=_lines, args=(server.stderr, lines, server_err), daemon=True).start()
    client = None
    try:
        end = time.monotonic() + START_TIMEOUT_S
        address = None
        while address is None:
            try:
                line = lines.get(timeout=max(0.0, end - time.monotonic()))
            except queue.Empty:
                pytest.fail(f"no listening line from `hurex-mj serve` in {START_TIMEOUT_S:g} s:\n{''.join(server_err)}")
            if line is None:
                pytest.fail(f"`hurex-mj serve` ended (status {server.wait(timeout=30)}) before listening:\n"
                            f"{''.join(server_err)}")
            match = LISTENING.match(line.rstrip("\n"))
            if match:
                address = match[1], int(match[2])
        assert address[0] == "127.0.0.1", "the server must bind to loopback by default"
        client = subprocess.Popen([str(pd_client), *map(str, address)], stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True)
        client_out, client_err = client.communicate(timeout=RUN_TIMEOUT_S)
        server.wait(timeout=RUN_TIMEOUT_S)
    finally:
        _stop(*(p for p in (client, server) if p is not None))
        server_out.close()
    report = f"server stdout:\n{(tmp_path / 'serve.out').read_text(encoding='utf-8')}\nserver stderr:\n{''.join(server_err)}\nclient stdout:\n{client_out}\nclient stderr:\n{client_err}"
    assert client.returncode == 0, report
    assert server.returncode == 0, report
    result = RESULT.search(client_out)
    assert result, f"no result line from the C client:\n{report}"
    ticks, rmse = int(result[1]), float(result[2])
    with capsys.disabled():
        print(f"\n{__name__}: the C PD client through the bridge on nominal_sine (10 s): {ticks} ticks, "
              f"RMSE {rmse:.4f} deg")
    record_property("c_client_rmse_deg", rmse)
    record_property("c_client_ticks", ticks)

    folder = out / "nominal_sine" / "bridge"
    metrics = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
    assert ticks == metrics["ticks"], "the client answered a different number of ticks than the run has"
    with np.load(folder / "log.npz") as log:
        reference, knee, knee_measured = log["reference"], log["knee"], log["knee_measured"]
    # The client's RMSE is over the n ticks it answered, on the knee it was sent; the log's
    # rows 0 .. n-1 hold those readings and references (row n is the final state, no tick).
    # The client prints 10 significant digits.
    seen = math.degrees(math.sqrt(np.mean((reference[:ticks] - knee_measured[:ticks]) ** 2)))
    assert rmse == pytest.approx(seen, rel=1e-8), "the client's RMSE is not that of the readings it was sent"
    # metrics.json's rmse_deg is on the true knee over n + 1 rows. nominal_sine's sensors are
    # ideal (the reading is the true knee), so the rows differ only by the last one, e_n:
    # |r_metrics - r_client| = |e_n^2 - r_client^2| / ((n + 1)(r_metrics + r_client)), at most
    # max(|e_n| / sqrt(n + 1), r_client / (n + 1)) <= max_abs_error / sqrt(n + 1).
    assert np.array_equal(knee, knee_measured), "nominal_sine's sensors are no longer ideal: revisit the bound"
    bound = metrics["max_abs_error_deg"] / math.sqrt(ticks + 1) + 1e-8 * rmse
    assert abs(metrics["rmse_deg"] - rmse) <= bound
    # a PD law that tracks: a tenth of the sine's amplitude
    amplitude_deg = make_reference(load_scenario("nominal_sine")).amplitude_deg
    assert rmse < 0.1 * amplitude_deg, f"the C client's PD law does not track the sine: RMSE {rmse} deg"
    assert metrics["event_count"] == 0, f"the supervisor tripped on the C client: {metrics['events']}"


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


def test_the_c_client_answers_a_repeated_measurement_once(pd_client) -> None:
    """A scripted server: an unanswered HELLO comes again with its nonce; a MEASUREMENT sent
    twice gets the same COMMAND twice and is one tick, a stale one and a wrong token get
    nothing, a jump in seq is answered; after END the client prints the ticks and the RMSE
    of the readings it answered."""
    token = 0x1234_5678_9ABC_DEF0
    readings = {0: (0.01, 0.0), 3: (0.02, 0.1)}  # seq -> (knee, knee_velocity); reference 0.03 rad, 0.2 rad/s
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as server:
        server.bind(("127.0.0.1", 0))
        server.settimeout(30)
        client = subprocess.Popen([str(pd_client), "127.0.0.1", str(server.getsockname()[1]), "20", "1"],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            hello = wire.parse(server.recvfrom(wire.MAX_SIZE)[0])[1]  # not answered: "lost"
            data, peer = server.recvfrom(wire.MAX_SIZE)
            assert wire.parse(data) == (wire.HELLO, hello), "the second HELLO is not the first again"
            server.sendto(wire.pack(wire.WELCOME, token, nonce=hello["nonce"], sample_time=0.01, n_ticks=4, clock=0,
                                    deadline=5.0, held_ticks=1, scenario=wire.encode_name("scripted")), peer)

            def measurement(seq: int, with_token: int = token) -> bytes:
                values = dict.fromkeys((s.name for s in wire.MEASUREMENT.slots if not s.name.startswith("pad")), 0.0)
                knee, velocity = readings[seq]
                values.update(seq=seq, safe_state=0, last_cause=0, time=0.01 * seq, knee=knee, knee_velocity=velocity,
                              ref_angle=0.03, ref_velocity=0.2)
                return wire.pack(wire.MEASUREMENT, with_token, **values)

            def command() -> dict:
                layout, values = wire.parse(server.recvfrom(wire.MAX_SIZE)[0])
                assert layout is wire.COMMAND and values["token"] == token
                return values

            server.sendto(measurement(0), peer)
            first = command()
            server.sendto(measurement(0), peer)  # sent again: the same command
            assert command() == first
            server.sendto(measurement(3, token + 1), peer)  # wrong token: dropped
            server.sendto(measurement(3), peer)  # a jump: answered
            jumped = command()
            server.sendto(measurement(0), peer)  # stale: no answer
            for _ in range(3):
                server.sendto(wire.pack(wire.END, token, ticks=4, reason=0), peer)
            out, err = client.communicate(timeout=60)
        finally:
            _stop(client)
    assert client.returncode == 0, err
    assert first["seq"] == 0 and jumped["seq"] == 3
    for values, (knee, velocity) in ((first, readings[0]), (jumped, readings[3])):
        duty = max(-1.0, min(1.0, 20 * (0.03 - knee) + 1 * (0.2 - velocity)))
        assert values["duty_flexor"] == pytest.approx(duty, rel=1e-12) and values["duty_extensor"] == -values["duty_flexor"]
    rmse = math.degrees(math.sqrt(((0.03 - 0.01) ** 2 + (0.03 - 0.02) ** 2) / 2))
    result = RESULT.search(out)
    assert result and int(result[1]) == 2 and float(result[2]) == pytest.approx(rmse, rel=1e-8), out
