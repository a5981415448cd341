"""The bridge against a hostile network and a failing client: nothing but the session's own commands reaches the
valves, every other datagram is dropped and counted by why, a vanished client ends in the safe state.

The server runs in a thread of this process (:class:`conftest.ServerThread`), the clients in
this one; the in-process reference runs start after the server's thread ended (MuJoCo's
callbacks are process-wide). The kinds of drop are the design's
(:data:`hurex_mj.bridge.endpoint.DROPS`); the classification the tests expect
(:func:`expected_drop`) is written here from the wire table, not taken from the endpoint.
"""

from __future__ import annotations

import math
import socket
import struct
import sys
import threading
import time
from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from hurex_mj.bridge import wire
from hurex_mj.bridge.client import BridgeClient, BridgeError
from hurex_mj.bridge.endpoint import ServerEndpoint
from hurex_mj.bridge.serve import ClientLost
from hurex_mj.bridge.settings import BridgeSettings
from hurex_mj.sim import runner
from hurex_mj.sim.build import build, run_scenario
from hurex_mj.sim.runlog import RunLog
from hurex_mj.sim.scenario import load_scenario, make_controller

_HEAD = struct.Struct("<4sHBBQ")
N_TICKS = 10  # the endpoint-level fuzz's session
CURRENT = 5  # the tick the endpoint waits for; 0, 1, 2 and 4 answered, 3 not (a command for it is late)
ANSWERED = (0, 1, 2, 4)
NONCE = 7  # the session's HELLO's


def command(token: int, seq: int, duties=(0.1, -0.1)) -> bytes:
    return wire.pack(wire.COMMAND, token, seq=seq, duty_flexor=duties[0], duty_extensor=duties[1])


def with_header(data: bytes, *, magic: bytes | None = None, version: int | None = None, kind: int | None = None,
                token: int | None = None) -> bytes:
    """`data` with some of its header's fields replaced."""
    m, v, k, f, t = _HEAD.unpack_from(data)
    head = _HEAD.pack(m if magic is None else magic, v if version is None else version, k if kind is None else kind,
                      f, t if token is None else token)
    return head + data[_HEAD.size:]


def expected_drop(data: bytes, token: int, seq: int, answered, n_ticks: int) -> str | None:
    """Why the design drops `data` from the session's client while the server waits for tick `seq`'s command
    (None: it is that command), written from the design, independently of the endpoint."""
    if len(data) < 16:
        return "truncated"
    magic, version, kind, _flags, got_token = _HEAD.unpack_from(data)
    if magic != b"HXMJ":
        return "bad_magic"
    if version != 1:
        return "wrong_version"
    sizes = {1: 24, 2: 88, 3: 160, 4: 40, 5: 24, 6: 32}  # HELLO, WELCOME, MEASUREMENT, COMMAND, END, REJECT
    if kind not in sizes:
        return "unknown_kind"
    if len(data) != sizes[kind]:
        return "truncated" if len(data) < sizes[kind] else "oversized"
    if kind == 1 and struct.unpack_from("<Q", data, 16)[0] == NONCE:
        return "welcome_again"  # not a drop: the client's HELLO again, its WELCOME was lost
    if kind != 4:
        return "unexpected_kind"
    if got_token != token:
        return "wrong_token"
    got = struct.unpack_from("<I", data, 16)[0]
    if got == seq:
        return None
    if got > seq or got >= n_ticks:
        return "future"
    return "replayed" if got in answered else "late"


def test_the_oracle_knows_the_layouts() -> None:
    """:func:`expected_drop`'s sizes are the wire's (a changed layout must change both)."""
    assert {layout.kind: layout.size for layout in wire.LAYOUTS.values()} == {1: 24, 2: 88, 3: 160, 4: 40, 5: 24,
                                                                               6: 32}
    assert wire.VERSION == 1 and wire.MAGIC == b"HXMJ"


class Session:
    """A bound :class:`ServerEndpoint` with one client socket that said HELLO, its ticks 0, 1, 2, 4 answered."""

    def __init__(self) -> None:
        self.endpoint = ServerEndpoint(BridgeSettings(port=0))
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.settimeout(5.0)
        self.address = ("127.0.0.1", self.endpoint.port)

    def handshake(self) -> "Session":
        self.sock.sendto(wire.pack(wire.HELLO, nonce=NONCE), self.address)
        self.accept()
        self.welcome = self.sock.recvfrom(4096)[0]
        layout, values = wire.parse(self.welcome)
        assert layout is wire.WELCOME and values["nonce"] == NONCE
        self.token = values["token"]
        for seq in ANSWERED:
            self.sock.sendto(command(self.token, seq), self.address)
            assert self.endpoint.receive_command(seq, time.perf_counter() + 5.0) is not None
        return self

    def accept(self):
        return self.endpoint.accept(5.0, sample_time=0.01, n_ticks=N_TICKS, clock="lockstep", deadline=5.0,
                                    held_ticks=1, scenario="fuzz")

    def close(self) -> None:
        self.sock.close()
        self.endpoint.__exit__()


_any_float = st.floats(allow_nan=True, allow_infinity=True, width=64)
_header_datagram = st.builds(
    lambda magic, version, kind, token, seq, duties, body, resize: _craft(magic, version, kind, token, seq, duties,
                                                                          body, resize),
    magic=st.sampled_from([wire.MAGIC, b"HXMX", b"\0\0\0\0", b"JMXH"]) | st.binary(min_size=4, max_size=4),
    version=st.sampled_from([wire.VERSION, 0, wire.VERSION + 1, 0xFFFF]),
    kind=st.sampled_from(sorted(wire.LAYOUTS)) | st.integers(0, 255),
    token=st.sampled_from(["session", 0, 1]) | st.integers(0, 2**64 - 1),
    seq=st.integers(0, N_TICKS + 2) | st.integers(0, 2**32 - 1),
    duties=st.tuples(_any_float, _any_float),
    body=st.binary(min_size=0, max_size=200),
    resize=st.sampled_from([0, 0, 0, -1, 1]) | st.integers(-40, 60),
)


def _craft(magic, version, kind, token, seq, duties, body, resize):
    """A datagram from a header and a body (a COMMAND's fields for kind 4), then cut or padded by `resize` bytes;
    the token "session" is filled in by the test."""
    if kind == wire.COMMAND.kind:
        payload = struct.pack("<I4sdd", seq, b"", *duties)
    else:
        size = wire.LAYOUTS[kind].size - 16 if kind in wire.LAYOUTS else len(body)
        payload = (body + bytes(size))[:size]
    return magic, version, kind, token, payload, resize


def _datagram(spec, session_token: int) -> bytes:
    magic, version, kind, token, payload, resize = spec
    data = _HEAD.pack(magic, version, kind, 0, session_token if token == "session" else token) + payload
    return data[:len(data) + resize] if resize < 0 else data + bytes(resize)


def _bitflip(spec, session_token: int) -> bytes:
    seq, byte, bit = spec
    data = bytearray(command(session_token, seq, (0.3, -0.3)))
    data[byte % len(data)] ^= 1 << bit
    return bytes(data)


_fuzz = st.one_of(
    st.tuples(st.just("raw"), st.binary(max_size=300)),
    st.tuples(st.just("header"), _header_datagram),
    st.tuples(st.just("bitflip"), st.tuples(st.integers(0, N_TICKS + 1), st.integers(0, 39), st.integers(0, 7))),
)


def _materialise(fuzz, token: int) -> bytes:
    kind, spec = fuzz
    if kind == "raw":
        return spec
    return _datagram(spec, token) if kind == "header" else _bitflip(spec, token)


def _same_bits(a: float, b: float) -> bool:
    return struct.pack("<d", a) == struct.pack("<d", b)


_NAN = float("nan")


def _commanded(seq, duties=(0.5, -0.5), token="session", resize=0, version=wire.VERSION, magic=wire.MAGIC,
               kind=wire.COMMAND.kind):
    return ("header", (magic, version, kind, token, struct.pack("<I4sdd", seq, b"", *duties), resize))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(fuzz=_fuzz)
@example(fuzz=_commanded(CURRENT)).via("the tick's own command")
@example(fuzz=_commanded(CURRENT, (_NAN, 0.2))).via("NaN duties reach the supervisor")
@example(fuzz=_commanded(CURRENT, (1.5, -7.0))).via("out of range: taken and counted clipped")
@example(fuzz=_commanded(3)).via("late")
@example(fuzz=_commanded(2)).via("replayed")
@example(fuzz=_commanded(CURRENT + 1)).via("future")
@example(fuzz=_commanded(2**32 - 1)).via("future beyond the run")
@example(fuzz=_commanded(CURRENT, token=0)).via("wrong token")
@example(fuzz=_commanded(CURRENT, resize=-1)).via("truncated")
@example(fuzz=_commanded(CURRENT, resize=1)).via("oversized")
@example(fuzz=_commanded(CURRENT, resize=5000)).via("beyond the receive buffer")
@example(fuzz=_commanded(CURRENT, version=2)).via("wrong version")
@example(fuzz=_commanded(CURRENT, kind=wire.HELLO.kind, resize=-16)).via("a HELLO mid-session")
@example(fuzz=("header", (wire.MAGIC, 1, wire.HELLO.kind, 0, NONCE.to_bytes(8, "little"), 0))).via("HELLO again")
@example(fuzz=("raw", b"")).via("empty")
def test_a_datagram_from_the_client_reaches_the_valves_only_as_the_ticks_own_command(fuzz) -> None:
    """Any datagram from the client's own address while the server waits for tick 5: the server
    takes it only if it is tick 5's COMMAND with the session's token (then its duties, bit for
    bit, NaN included: the supervisor judges them), else drops it, counted once under the
    design's reason, and takes the valid command after it."""
    session = Session().handshake()
    try:
        data = _materialise(fuzz, session.token)
        reason = expected_drop(data, session.token, CURRENT, ANSWERED, N_TICKS)
        before = Counter(session.endpoint.counts.dropped)
        clipped = session.endpoint.counts.clipped
        session.sock.sendto(data, session.address)
        session.sock.sendto(command(session.token, CURRENT, (0.125, -0.125)), session.address)
        got = session.endpoint.receive_command(CURRENT, time.perf_counter() + 5.0)
        assert got is not None, "the valid command after the fuzz was not taken"
        delta = Counter(session.endpoint.counts.dropped)
        delta.subtract(before)
        delta = +delta
        if reason == "welcome_again":
            assert got.duties == (0.125, -0.125) and not delta
            assert session.sock.recvfrom(4096)[0] == session.welcome
        elif reason is None:
            values = wire.parse(data)[1]
            sent = (values["duty_flexor"], values["duty_extensor"])
            assert all(_same_bits(a, b) for a, b in zip(got.duties, sent))
            assert not delta
            over = any(math.isfinite(u) and abs(u) > 1.0 for u in sent)
            assert session.endpoint.counts.clipped == clipped + over
        else:
            assert got.duties == (0.125, -0.125), f"a datagram dropped as {reason} reached the valves"
            assert dict(delta) == {reason: 1}
            assert session.endpoint.counts.clipped == clipped
    finally:
        session.close()


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(fuzz=_fuzz)
@example(fuzz=("header", (wire.MAGIC, 2, wire.HELLO.kind, 0, bytes(8), 0))).via("a HELLO of version 2")
@example(fuzz=("header", (wire.MAGIC, 2, wire.HELLO.kind, 0, bytes(8), 16))).via("a longer HELLO of version 2")
@example(fuzz=("header", (wire.MAGIC, 1, wire.HELLO.kind, 0, (99).to_bytes(8, "little"), 0))).via("another HELLO")
@example(fuzz=("header", (wire.MAGIC, 1, wire.HELLO.kind, 0, bytes(8), 1))).via("an oversized HELLO")
def test_before_the_session_only_a_hello_opens_it(fuzz) -> None:
    """Any datagram before the HELLO: a HELLO of this version opens the session (its nonce in
    WELCOME), a HELLO header of another version (of any length: a later version's may be longer)
    gets REJECT naming this server's version, anything else is dropped and counted once; the real
    HELLO after it is then answered."""
    session = Session()
    try:
        data = _materialise(fuzz, 12345)
        session.sock.sendto(data, session.address)
        session.sock.sendto(wire.pack(wire.HELLO, nonce=NONCE), session.address)
        session.accept()
        first = session.sock.recvfrom(4096)[0]
        head = _HEAD.unpack_from(data) if len(data) >= 16 else None
        is_hello = head is not None and head[0] == wire.MAGIC and head[2] == wire.HELLO.kind
        dropped = sum(session.endpoint.counts.dropped.values())
        if is_hello and head[1] == wire.VERSION and len(data) == wire.HELLO.size:
            layout, values = wire.parse(first)
            assert layout is wire.WELCOME and values["nonce"] == int.from_bytes(data[16:24], "little")
            assert dropped == 0
        elif is_hello and head[1] != wire.VERSION:
            layout, values = wire.parse(first)
            assert layout is wire.REJECT and values["server_version"] == wire.VERSION
            assert wire.REJECT_REASONS[values["reason"]] == "wrong_version"
            assert values["nonce"] == (int.from_bytes(data[16:24], "little") if len(data) >= 24 else 0)
            layout, values = wire.parse(session.sock.recvfrom(4096)[0])
            assert layout is wire.WELCOME and values["nonce"] == NONCE
            assert session.endpoint.counts.dropped["wrong_version"] == dropped == 1
        else:
            layout, values = wire.parse(first)
            assert layout is wire.WELCOME and values["nonce"] == NONCE
            reason = expected_drop(data, -1, 0, (), N_TICKS)
            if reason in (None, "wrong_token"):  # a well-formed message of another kind than HELLO
                reason = "unexpected_kind"
            assert session.endpoint.counts.dropped[reason] == dropped == 1
    finally:
        session.close()


# ---- a served run under fire ----
FUZZ_DURATION = 3.0


def _policy(scenario_name: str, controller_name: str = "ff_pid"):
    controller = make_controller(load_scenario(scenario_name), controller_name)
    controller.reset()
    return lambda tick: controller.step(tick.time, tick.measurement, tick.reference)


def _zero_measurement(token: int, seq: int) -> bytes:
    values = {slot.name: 0.0 for slot in wire.MEASUREMENT.slots if slot.code == "d"}
    return wire.pack(wire.MEASUREMENT, token, seq=seq, safe_state=0, last_cause=0, **values)


class HostileClient(BridgeClient):
    """The shipped client whose own socket also sends, around each real command, datagrams the server must drop:
    a wrong token, a future or an earlier tick, malformed ones, other kinds, random bytes, and after the command
    replays of it (the same bytes, and other duties under its seq). :attr:`injected` counts them by the reason
    the design drops them for.

    Never a valid-looking command for the current tick before the real one: from the client's
    address with the session's token it is, by design, indistinguishable from the real one
    (the token authenticates the session, not each command), so it would be taken."""

    def __init__(self, *args, seed: int = 21, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.rng = np.random.default_rng(seed)
        self.injected: Counter = Counter()
        self.seq = -1  # the tick being answered (the fuzzer's sniffed sequence number)

    def send(self, seq: int, duties) -> None:
        token, n_ticks = self.welcome.token, self.welcome.n_ticks
        self.seq = seq
        for reason, data in self._before(seq, token, n_ticks):
            self._sock.sendto(data, self.server)
            self.injected[reason] += 1
        super().send(seq, duties)
        if seq < n_ticks - 1:  # after the last tick nothing is read: the run is over
            real = self._last[1]
            for data in (real, command(token, seq, (1.0, 1.0))):
                self._sock.sendto(data, self.server)
                self.injected["replayed"] += 1

    def _before(self, seq: int, token: int, n_ticks: int):
        rng, real = self.rng, command(token, seq, (1.0, -1.0))
        kinds = [
            ("wrong_token", command(token ^ (1 << int(rng.integers(64))), seq, (1.0, -1.0))),
            ("wrong_token", command(0, seq)),
            ("future", command(token, seq + 1, (1.0, 1.0))),
            ("future", command(token, 2**32 - 1)),
            ("future", command(token, n_ticks + 5)),
            ("truncated", real[:-1]),
            ("truncated", real[:int(rng.integers(0, 16))]),
            ("oversized", real + b"\0"),
            ("oversized", real + bytes(5000)),  # beyond the server's receive buffer: cut, still too long
            ("bad_magic", b"HXMX" + real[4:]),
            ("wrong_version", with_header(real, version=2)),
            ("wrong_version", with_header(real, version=0)),
            ("unknown_kind", with_header(real, kind=int(rng.choice([0, 7, 255])))),
            ("unexpected_kind", with_header(wire.pack(wire.HELLO, nonce=1), token=token)),
            ("unexpected_kind", wire.pack(wire.END, token, ticks=seq, reason=0)),
            ("unexpected_kind", _zero_measurement(token, seq)),
        ]
        out = [kinds[seq % len(kinds)]]
        if seq > 0:
            out.append(("replayed", command(token, seq - 1, (-1.0, 1.0))))
        if seq % 3 == 0:
            junk = bytes(rng.integers(0, 256, int(rng.integers(0, 120)), dtype=np.uint8))
            junk = junk.replace(b"H", b"h", 1) if junk[:1] == b"H" else junk
            out.append(("truncated" if len(junk) < 16 else "bad_magic", junk))
        return out


class Fuzzer(threading.Thread):
    """A second socket sending, for a bounded time while the client is mid-run, random bytes and mutated copies
    of valid datagrams at the server, with the sniffed token and tick (so only its address tells them from the
    client's), and forged END and MEASUREMENT at the client."""

    def __init__(self, server: tuple, client: HostileClient, stop_at: int, seed: int = 7) -> None:
        super().__init__(daemon=True)
        self.server, self.client, self.stop_at = server, client, stop_at
        self.rng = np.random.default_rng(seed)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sent = self.sent_to_client = 0
        self.halt = threading.Event()

    def run(self) -> None:
        rng, client = self.rng, self.client
        client_address = client._sock.getsockname()
        until = time.monotonic() + 20.0
        while not self.halt.is_set() and time.monotonic() < until:
            seq = client.seq
            if seq >= self.stop_at:
                break
            if seq < 5:
                time.sleep(0.001)
                continue
            token = client.welcome.token
            valid = command(token, seq, (1.0, 1.0))
            choice = int(rng.integers(9))
            data = [valid,  # the tick's command, token and all, from the wrong address
                    command(token, seq + 1, (1.0, 1.0)),
                    valid[:int(rng.integers(0, 40))],
                    valid + bytes(int(rng.integers(1, 100))),
                    bytes(rng.integers(0, 256, int(rng.integers(0, 200)), dtype=np.uint8)),
                    with_header(valid, version=int(rng.integers(2, 0xFFFF))),
                    wire.pack(wire.HELLO, nonce=int(rng.integers(2**63))),  # a second client: REJECT busy
                    with_header(valid, kind=int(rng.integers(7, 256))),
                    _bitflipped(valid, rng)][choice]
            self.sock.sendto(data, self.server)
            self.sent += 1
            if self.sent % 25 == 0:  # forged at the client: its server's END, a measurement of a later tick
                forged = wire.pack(wire.END, token, ticks=seq, reason=0) if self.sent % 50 else \
                    _zero_measurement(token, seq + 1)
                self.sock.sendto(forged, client_address)
                self.sent_to_client += 1
            time.sleep(0.0005)
        self.sock.close()


def _bitflipped(data: bytes, rng) -> bytes:
    out = bytearray(data)
    out[int(rng.integers(len(out)))] ^= 1 << int(rng.integers(8))
    return bytes(out)


def test_a_fuzzed_run_is_the_clean_run(server_thread, same_run) -> None:
    """While nominal_sine is served and driven by the shipped ff_pid through BridgeClient, the
    client's own socket and a second one send invalid and stale datagrams at the server (and
    forged ones at the client): the run's log and metrics are the clean in-process run's, and
    every datagram is counted by the reason the design drops it for."""
    server = server_thread("nominal_sine", duration=FUZZ_DURATION, client_timeout=10.0)
    n_ticks = int(round(FUZZ_DURATION / 0.01))
    with HostileClient("127.0.0.1", server.port, timeout=20.0) as client:
        client.connect()
        fuzzer = Fuzzer(("127.0.0.1", server.port), client, stop_at=n_ticks - 20)
        fuzzer.start()
        try:
            summary = client.run(_policy("nominal_sine"))
        finally:
            fuzzer.halt.set()
            fuzzer.join(30)
    record = server.result()
    assert summary.reason == "done" and summary.ticks == n_ticks
    reference = run_scenario(load_scenario("nominal_sine"), "ff_pid", duration=FUZZ_DURATION)
    same_run(server.folder, record, reference, "nominal_sine", "ff_pid")

    bridge = record["bridge"]
    dropped = bridge["dropped"]
    assert bridge["commands_accepted"] == n_ticks and bridge["clipped"] == 0
    assert fuzzer.sent > 50 and fuzzer.sent_to_client > 2, "the fuzzer hardly ran: the test would show nothing"
    assert dropped["wrong_sender"] == fuzzer.sent  # all of it sent before the run's last ticks, so all read
    assert set(client.injected) == {"wrong_token", "future", "truncated", "oversized", "bad_magic",
                                    "wrong_version", "unknown_kind", "unexpected_kind", "replayed"}
    for reason, count in client.injected.items():
        if reason == "replayed":  # + the client's own repeats of a command whose measurement the server resent
            assert count <= dropped[reason] <= count + bridge["resent"], reason
        else:
            assert dropped[reason] == count, reason
    assert dropped["late"] == 0
    assert bridge["dropped_total"] == sum(dropped.values())


# ---- a client that vanishes ----
class Vanished(Exception):
    """The client's process is gone (its socket closed, nothing more sent)."""


def _vanishing(policy, after: int, last: list):
    """`policy` answering ticks until `after` commands were sent, then gone; `last` gets each answered seq."""
    def answer(tick):
        if len(last) == after:
            raise Vanished
        last.append(tick.seq)
        return policy(tick)
    return answer


def test_a_client_lost_in_lockstep_ends_the_run_in_the_safe_state(server_thread, same_run) -> None:
    """Lockstep: the server waits client_timeout for the vanished client's command, then the
    supervisor's missed-tick safe state (hold) acts for that tick, the run ends and its files
    are written, with ``bridge.ended == "client_lost"``."""
    server = server_thread("nominal_sine", duration=2.0, client_timeout=0.5)
    answered: list[int] = []
    with BridgeClient("127.0.0.1", server.port, timeout=10.0) as client:
        with pytest.raises(Vanished):
            client.run(_vanishing(_policy("nominal_sine"), 50, answered))
        gone = time.monotonic()
    with pytest.raises(ClientLost) as caught:
        server.result()
    waited = time.monotonic() - gone
    assert 0.5 <= waited < 10.0
    assert "0.5 s" in str(caught.value) and "tick 50" in str(caught.value)
    record = caught.value.record
    bridge = record["bridge"]
    assert (bridge["ended"], bridge["ticks_run"], bridge["commands_accepted"]) == ("client_lost", 51, 50)
    assert bridge["resent"] >= 1  # the measurement was sent again while waiting (a datagram can be lost)
    log = RunLog.load_npz(server.folder / "log.npz")
    assert len(log.time) == 52  # ticks 0 .. 50 and the final state
    assert log.events[0]["cause"] == "controller_missed_tick" and log.events[0]["time_s"] == pytest.approx(0.5)
    assert "hold" in log.events[0]["reaction"]
    np.testing.assert_array_equal(log.duties[50:], 0.0)  # hold: both valves closed
    assert (server.folder / "log.csv").stat().st_size > 0
    assert not list(server.out.rglob("*.partial"))
    reference = run_scenario(load_scenario("nominal_sine"), "ff_pid", duration=2.0)
    same_run(server.folder, record, reference, "nominal_sine", "ff_pid", rows=50)  # until then: the clean run


@pytest.mark.parametrize("held", [1, 0])
def test_a_client_lost_in_real_time_is_in_the_safe_state_within_two_ticks(server_thread, held) -> None:
    """Real time: no command after the client's last one: the valves hold its duties for
    held_ticks ticks (1 by default), then the supervisor's missed-tick safe state (hold: duties
    zero), so within held_ticks + 1 ticks of the last command; the run ends after client_timeout
    of silence."""
    server = server_thread("nominal_sine", duration=3.0, clock="realtime", client_timeout=0.3, held_ticks=held)
    answered: list[int] = []
    with BridgeClient("127.0.0.1", server.port, timeout=10.0) as client:
        with pytest.raises(Vanished):
            client.run(_vanishing(_policy("nominal_sine"), 80, answered))
    with pytest.raises(ClientLost) as caught:
        server.result()
    bridge = caught.value.record["bridge"]
    assert bridge["ended"] == "client_lost" and bridge["clock"] == "realtime"
    assert bridge["held_ticks"] >= held and bridge["missed_ticks"] >= 1
    log = RunLog.load_npz(server.folder / "log.npz")
    ts, last = 0.01, answered[-1]
    missed = [e for e in log.events if e["cause"] == "controller_missed_tick"]
    assert missed, log.events
    first = min(e["time_s"] for e in log.events)
    assert missed[0]["time_s"] <= (last + held + 1) * ts + 1e-9  # within held_ticks + 1 ticks of the last command
    tripped = int(round(first / ts))
    np.testing.assert_array_equal(log.duties[tripped:], 0.0)  # hold from the trip to the run's end
    assert len(log.time) - 1 > last + 2, "the run ended before the safe state could be seen"


def test_a_real_time_client_that_connects_late_is_not_lost_at_its_first_slow_answer(server_thread) -> None:
    """Real time: the silence that loses a client is counted from the run's start, not from the
    server's: a client connecting after client_timeout whose first answer misses its deadline
    (a first call is often the slowest) is held, not lost."""
    server = server_thread("nominal_sine", duration=1.0, clock="realtime", client_timeout=0.3)
    time.sleep(0.6)
    policy = _policy("nominal_sine")

    def slow_start(tick):
        if tick.seq == 0:
            time.sleep(0.012)  # beyond the tick's deadline (0.8 x 10 ms), answered before tick 1's
        return policy(tick)

    with BridgeClient("127.0.0.1", server.port, timeout=10.0) as client:
        summary = client.run(slow_start)
    record = server.result()
    assert record["bridge"]["ended"] == "done" and summary.reason == "done"
    assert record["bridge"]["dropped"]["late"] >= 1 and record["bridge"]["held_ticks"] >= 1


# ---- refusals and bad duties ----
def test_a_second_client_is_refused_busy(server_thread) -> None:
    """A HELLO from another address while a session runs gets REJECT busy (BridgeError), and the
    session goes on undisturbed."""
    server = server_thread("nominal_sine", duration=0.5)
    policy, asked, refused = _policy("nominal_sine"), threading.Event(), []

    def waits_for_the_second(tick):
        if tick.seq == 10:
            asked.wait(20)
        return policy(tick)

    def second() -> None:
        try:
            with BridgeClient("127.0.0.1", server.port, timeout=5.0) as other:
                other.connect()
        except BridgeError as exc:
            refused.append(str(exc))
        finally:
            asked.set()

    with BridgeClient("127.0.0.1", server.port, timeout=20.0) as client:
        client.connect()
        thread = threading.Thread(target=second, daemon=True)
        thread.start()
        summary = client.run(waits_for_the_second)
        thread.join(20)
    record = server.result()
    assert len(refused) == 1 and "busy" in refused[0], refused
    assert summary.reason == "done" and record["bridge"]["dropped"]["wrong_sender"] >= 1


def test_a_hello_of_another_version_is_rejected_naming_both(tmp_path, serve_process) -> None:
    """A server of protocol version 2 (this package with its wire's VERSION changed, in a
    subprocess) answers this client's HELLO with REJECT; the client raises BridgeError naming
    both versions instead of waiting out its timeout."""
    code = ("import sys; import hurex_mj.bridge.wire as w; w.VERSION = 2; from hurex_mj.cli import main; "
            "sys.exit(main(sys.argv[1:]))")
    server = serve_process(["nominal_sine", "--port", "0", "--duration", "0.1", "--connect-timeout", "10",
                            "--no-figures", "--out", str(tmp_path / "out")], command=[sys.executable, "-c", code])
    tic = time.monotonic()
    with BridgeClient("127.0.0.1", server.port, timeout=5.0) as client:
        with pytest.raises(BridgeError) as caught:
            client.connect()
    assert time.monotonic() - tic < 4.0, "the client waited out its timeout: it did not read the REJECT"
    message = str(caught.value)
    assert "wrong_version" in message and "version 2" in message and "client's 1" in message, message
    server.kill()


class Perturbed:
    """`inner` with its answers at some ticks replaced (the same object in-process and over the bridge)."""

    def __init__(self, inner, replaced: dict) -> None:
        self.inner, self.replaced = inner, replaced

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def reset(self) -> None:
        self.inner.reset()

    def step(self, t, measurement, reference):
        duties = self.inner.step(t, measurement, reference)
        return self.replaced.get(int(round(t / self.inner.sample_time)), duties)


REPLACED = {30: (1.7, -2.5), 31: (-1.0000001, 0.3), 60: (math.nan, 0.2), 61: (math.inf, -math.inf)}


def test_bad_duties_are_handled_as_an_in_process_controllers(server_thread, same_run) -> None:
    """Out-of-range duties are clipped by the valves and counted ``clipped``; NaN duties give the
    watchdog's controller_nonfinite event (hold): the served run is the in-process run of the same
    controller, bit for bit."""
    server = server_thread("nominal_sine", duration=1.0)
    controller = Perturbed(make_controller(load_scenario("nominal_sine"), "ff_pid"), REPLACED)
    controller.reset()
    with BridgeClient("127.0.0.1", server.port, timeout=10.0) as client:
        summary = client.run(lambda tick: controller.step(tick.time, tick.measurement, tick.reference))
    record = server.result()
    assert summary.reason == "done"
    assert record["bridge"]["clipped"] == 2 and record["bridge"]["commands_accepted"] == 100
    setup = build(load_scenario("nominal_sine"), "ff_pid", duration=1.0)
    reference = runner.run(setup.twin, Perturbed(setup.controller, REPLACED), setup.reference, setup.duration,
                           initial_mean_force=setup.initial_mean_force, supervisor=setup.supervisor,
                           faults=setup.faults)
    same_run(server.folder, record, reference, "nominal_sine", "ff_pid")
    log = RunLog.load_npz(server.folder / "log.npz")
    np.testing.assert_array_equal(log.duties[30], (1.0, -1.0))
    assert [(e["cause"], e["time_s"]) for e in log.events] == [("controller_nonfinite", pytest.approx(0.6))]
    np.testing.assert_array_equal(log.duties[60:], 0.0)


# ---- a lossy network ----
class LossyClient(BridgeClient):
    """The shipped client on a network that loses datagrams: the first WELCOME, some MEASUREMENTs (the first
    copy of each of `lose_measurements`) and some COMMANDs (the first of each of `lose_commands`) never arrive."""

    def __init__(self, *args, lose_welcome: bool = False, lose_measurements=(), lose_commands=(), **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.lose_welcome = lose_welcome
        self.lose_measurements, self.lose_commands = set(lose_measurements), set(lose_commands)
        self.lost: Counter = Counter()

    def _receive(self, until: float):
        while True:
            got = super()._receive(until)
            if got is None:
                return None
            layout, values = got
            if layout is wire.WELCOME and self.lose_welcome:
                self.lose_welcome = False
            elif layout is wire.MEASUREMENT and values["seq"] in self.lose_measurements:
                self.lose_measurements.discard(values["seq"])
            else:
                return got
            self.lost[layout.name] += 1

    def send(self, seq: int, duties) -> None:
        if seq not in self.lose_commands:
            return super().send(seq, duties)
        self.lose_commands.discard(seq)
        self._last = (seq, command(self.welcome.token, seq, tuple(float(u) for u in duties)))
        self.lost["COMMAND"] += 1


def test_a_lockstep_run_survives_lost_datagrams(server_thread, same_run) -> None:
    """Lockstep over a network that loses the WELCOME, measurements and commands: the server sends
    the WELCOME again to its client's repeated HELLO and a measurement again when its command is
    overdue, the client its command again: the run is the clean run."""
    server = server_thread("nominal_sine", duration=1.0, client_timeout=10.0)
    with LossyClient("127.0.0.1", server.port, timeout=10.0, lose_welcome=True, lose_measurements=(0, 17, 55),
                     lose_commands=(3, 40, 99)) as client:
        summary = client.run(_policy("nominal_sine"))
    record = server.result()
    assert client.lost == {"WELCOME": 1, "MEASUREMENT": 3, "COMMAND": 3}
    assert summary.reason == "done" and record["bridge"]["resent"] >= 6
    reference = run_scenario(load_scenario("nominal_sine"), "ff_pid", duration=1.0)
    same_run(server.folder, record, reference, "nominal_sine", "ff_pid")
