"""The bridge's client for a user's own controller in Python: connect, then one answer per measurement.

    from hurex_mj.bridge.client import BridgeClient

    def pd(tick):                      # tick.measurement, tick.reference: SI units, twin convention
        e = tick.reference.angle - tick.measurement.knee
        u = max(-1.0, min(1.0, 2.0 * e))
        return u, -u                   # flexor, extensor duty in [-1, 1]

    with BridgeClient("127.0.0.1", 47800) as client:
        summary = client.run(pd)       # until the server's END

A measurement the server sends again (its command was lost) gets the same command again,
without asking the policy: the policy sees every tick at most once, in order. A client that
fell behind (in real time) answers the newest measurement queued and skips the older ones
(counted in the summary): an answer to a stale tick would only be dropped as late.
"""

from __future__ import annotations

import secrets
import socket
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from hurex_mj.bridge import wire
from hurex_mj.bridge.settings import ClientSettings
from hurex_mj.plant.sensors import Measurement
from hurex_mj.tasks.references import ReferenceSample

#: How often HELLO is repeated while the server does not answer, s.
HELLO_EVERY_S = 0.2


class BridgeError(RuntimeError):
    """The session failed: no server, a refusal, or silence beyond the timeout."""


@dataclass(frozen=True)
class Welcome:
    """What the server said at connection."""

    token: int
    sample_time: float
    n_ticks: int
    clock: str
    deadline: float
    held_ticks: int
    scenario: str


@dataclass(frozen=True)
class Tick:
    """One tick as the client sees it (units in the wire table)."""

    seq: int
    time: float
    measurement: Measurement
    reference: ReferenceSample
    safe_state: str | None
    last_cause: str | None


@dataclass(frozen=True)
class Summary:
    """How a client's session ended."""

    ticks: int
    reason: str
    server_ticks: int
    skipped: int = 0  # measurements left unanswered because a newer one was already queued


Policy = Callable[[Tick], tuple[float, float]]


class BridgeClient:
    """One session with a ``hurex-mj serve`` server at `host`:`port`; `timeout` s of silence is an error."""

    def __init__(self, host: str = ClientSettings.host, port: int = ClientSettings.port,
                 timeout: float = ClientSettings.timeout) -> None:
        ClientSettings(host, port, timeout)  # the one check of the three
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self._sock = socket.socket(family, socket.SOCK_DGRAM)
        try:  # the address replies come from (a name given is resolved once)
            self.server = socket.getaddrinfo(host, int(port), family, socket.SOCK_DGRAM)[0][4][:2]
        except socket.gaierror as exc:
            self._sock.close()
            raise BridgeError(f"cannot resolve the server's host {host!r}: {exc.strerror}") from None
        self.timeout = float(timeout)
        self.welcome: Welcome | None = None
        self._last: tuple[int, bytes] | None = None
        self.skipped = 0  # ticks the client never answered: it was behind, and answered a newer one

    def __enter__(self) -> "BridgeClient":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._sock.close()

    def connect(self) -> Welcome:
        """Say HELLO (repeated until answered) and return the server's WELCOME."""
        nonce = secrets.randbits(64)
        self.welcome, self._last = None, None  # a new session forgets the last one's ticks
        self.skipped = 0
        hello = wire.pack(wire.HELLO, nonce=nonce)
        until = time.monotonic() + self.timeout
        while time.monotonic() < until:
            try:
                self._sock.sendto(hello, self.server)
            except OSError as exc:  # e.g. port 0, no route: no server can answer
                raise BridgeError(f"cannot send to {self._where()}: {exc.strerror or exc}") from None
            got = self._receive(min(until, time.monotonic() + HELLO_EVERY_S))
            if got is None or got[1].get("nonce") != nonce:
                continue
            layout, values = got
            if layout is wire.REJECT:
                reason = _named(values["reason"], wire.REJECT_REASONS)
                raise BridgeError(f"the server at {self._where()} refused the session: {reason} "
                                  f"(server protocol version {values['server_version']}, this client's {wire.VERSION})")
            if layout is wire.WELCOME:
                self.welcome = Welcome(values["token"], values["sample_time"], values["n_ticks"],
                                       _named(values["clock"], wire.CLOCKS), values["deadline"], values["held_ticks"],
                                       wire.decode_name(values["scenario"]))
                return self.welcome
        raise BridgeError(f"no answer from a bridge server at {self._where()} within {self.timeout:g} s")

    def run(self, policy: Policy) -> Summary:
        """Answer every measurement with `policy(tick)` until the server's END."""
        if self.welcome is None:
            self.connect()
        ticks = 0
        while True:
            got = self._receive(time.monotonic() + self.timeout)
            if got is None:
                raise BridgeError(f"the server at {self._where()} sent nothing for {self.timeout:g} s "
                                  f"(after {ticks} ticks)")
            layout, values = self._newest(*got)
            if values["token"] != self.welcome.token:
                continue
            if layout is wire.END:
                return Summary(ticks, _named(values["reason"], wire.END_REASONS), values["ticks"], self.skipped)
            if layout is not wire.MEASUREMENT:
                continue
            seq = values["seq"]
            if self._last is not None and seq <= self._last[0]:
                if seq == self._last[0]:  # the server did not get our command: the same again
                    self._sock.sendto(self._last[1], self.server)
                continue
            duties = policy(_tick(values))
            self.send(seq, duties)
            ticks += 1

    def _newest(self, layout: wire.Layout, values: dict) -> tuple[wire.Layout, dict]:
        """The newest of this datagram and those already queued behind it: a client that fell
        behind answers the server's latest tick, not a stale one (an END wins over everything)."""
        self._sock.setblocking(False)
        try:
            while layout is not wire.END:
                try:
                    data, sender = self._sock.recvfrom(4096)
                except (BlockingIOError, ConnectionError):
                    break
                if sender[:2] != self.server:
                    continue
                try:
                    later, later_values = wire.parse(data)
                except wire.WireError:
                    continue
                if later is wire.END or (later is wire.MEASUREMENT and layout is wire.MEASUREMENT
                                         and later_values["seq"] > values["seq"]):
                    self.skipped += layout is wire.MEASUREMENT and later is wire.MEASUREMENT
                    layout, values = later, later_values
        finally:
            self._sock.setblocking(True)
        return layout, values

    def send(self, seq: int, duties: tuple[float, float]) -> None:
        """The COMMAND for tick `seq`."""
        u0, u1 = duties
        command = wire.pack(wire.COMMAND, self.welcome.token, seq=seq, duty_flexor=float(u0), duty_extensor=float(u1))
        self._last = (seq, command)
        self._sock.sendto(command, self.server)

    def _receive(self, until: float) -> tuple | None:
        """The next valid datagram from the server before `until` (``time.monotonic``), or None."""
        while True:
            remaining = until - time.monotonic()
            if remaining <= 0.0:
                return None
            self._sock.settimeout(remaining)
            try:
                data, sender = self._sock.recvfrom(4096)
            except socket.timeout:
                return None
            except ConnectionError:  # no server listening yet (an ICMP refusal): keep waiting
                time.sleep(min(0.05, max(0.0, until - time.monotonic())))
                continue
            if sender[:2] != self.server:
                continue
            try:
                return wire.parse(data)
            except wire.WireError as exc:  # a server of another version still says so
                reject = wire.parse_reject(data) if exc.reason == "wrong_version" else None
                if reject is not None:
                    return wire.REJECT, reject
                continue

    def _where(self) -> str:
        return f"{self.server[0]}:{self.server[1]}"


def _named(code: int, table: tuple[str, ...]) -> str:
    """The name of a 0-based code of the server's, or ``unknown(code)`` for one this client does not know."""
    return table[code] if code < len(table) else f"unknown({code})"


def _tick(v: dict) -> Tick:
    measurement = Measurement(time=v["measured_time"], knee=v["knee"], knee_velocity=v["knee_velocity"], hip=v["hip"],
                              cable_forces=np.array([v["force_flexor"], v["force_extensor"]]),
                              pressures_bar=np.array([v["pressure_flexor"], v["pressure_extensor"]]))
    reference = ReferenceSample(**{name: v[slot] for slot, name in wire.REFERENCE_SLOTS.items()})
    return Tick(v["seq"], v["time"], measurement, reference, wire.name_of(v["safe_state"], wire.SAFE_STATE_CODES),
                wire.name_of(v["last_cause"], wire.CAUSE_CODES))


__all__ = ["BridgeClient", "BridgeError", "Welcome", "Tick", "Summary", "Policy"]
