"""The server's UDP socket: the handshake, one measurement out and one command in per tick, and the count of every datagram dropped.

Only datagrams from the address that said HELLO and carrying the session token can reach
the valves; every other datagram is dropped before its duties are read, and counted by
why (:data:`DROPS`). Nothing a peer sends raises out of here.
"""

from __future__ import annotations

import errno
import math
import secrets
import socket
import time
from dataclasses import dataclass, field

from hurex_mj.bridge import wire
from hurex_mj.bridge.settings import BridgeSettings
from hurex_mj.core.fields import FieldError

#: Why a datagram was dropped: the wire's own reasons, then the session's.
DROPS = wire.MALFORMED + ("wrong_sender", "wrong_token", "unexpected_kind", "late", "replayed", "future")
#: A receive buffer larger than any valid datagram, so an oversized one is seen as such.
_BUFFER = 4096


class NoClient(RuntimeError):
    """No valid HELLO arrived within the connect timeout."""


@dataclass
class Counts:
    """The bridge's figures of one session (mutable: the endpoint adds to them)."""

    measurements_sent: int = 0
    resent: int = 0
    welcomes_resent: int = 0
    commands_accepted: int = 0
    clipped: int = 0
    dropped: dict[str, int] = field(default_factory=lambda: dict.fromkeys(DROPS, 0))

    def as_dict(self) -> dict:
        return {"measurements_sent": self.measurements_sent, "resent": self.resent,
                "welcomes_resent": self.welcomes_resent,
                "commands_accepted": self.commands_accepted, "clipped": self.clipped,
                "dropped": dict(self.dropped), "dropped_total": sum(self.dropped.values())}


@dataclass(frozen=True)
class Command:
    """An accepted command: its duties and its arrival (``time.perf_counter`` s)."""

    duties: tuple[float, float]
    arrival: float


class ServerEndpoint:
    """The bound socket of one session; a context manager that closes it."""

    def __init__(self, settings: BridgeSettings) -> None:
        family = socket.AF_INET6 if ":" in settings.host else socket.AF_INET
        self._sock = socket.socket(family, socket.SOCK_DGRAM)
        try:
            self._sock.bind((settings.host, settings.port))
        except OSError as exc:
            self._sock.close()
            if exc.errno == errno.EADDRNOTAVAIL:
                raise FieldError("bridge.host", settings.host, "an address of this machine",
                                 f"bridge.host = {settings.host!r} is not an address of this machine: choose another "
                                 "--host") from None
            why = "is in use" if exc.errno == errno.EADDRINUSE else f"cannot be bound ({exc.strerror})"
            raise FieldError("bridge.port", settings.port, "a free UDP port, or 0 for any",
                             f"port {settings.port} on {settings.host} {why}: choose another --port, or 0 for any "
                             "free one") from None
        self.host, self.port = self._sock.getsockname()[:2]
        self.counts = Counts()
        self.client: tuple | None = None
        self.token = 0
        self._answered = bytearray()
        self._measurement = self._welcome = b""
        self._nonce: int | None = None

    def __enter__(self) -> "ServerEndpoint":
        return self

    def __exit__(self, *exc) -> None:
        self._sock.close()

    # ---- the handshake ----
    def accept(self, timeout: float, *, sample_time: float, n_ticks: int, clock: str, deadline: float,
               held_ticks: int, scenario: str) -> tuple:
        """Wait up to `timeout` s for a HELLO of this version; answer WELCOME (a fresh token) and
        return the client's address. A HELLO of another version gets REJECT; anything else is
        dropped. :class:`NoClient` when none came."""
        until = time.perf_counter() + timeout
        while True:
            got = self._receive(until)
            if got is None:
                raise NoClient(f"no client said HELLO within {timeout:g} s on {self.host}:{self.port}")
            data, sender = got
            version = wire.hello_version(data)
            if version is not None and version != wire.VERSION:
                self._reject(data, sender, "wrong_version")
                self.counts.dropped["wrong_version"] += 1
                continue
            message = self._parsed(data)
            if message is None:
                continue
            layout, values = message
            if layout is not wire.HELLO:
                self.counts.dropped["unexpected_kind"] += 1
                continue
            self.token = secrets.randbits(64) | 1  # a secret, not a simulation draw: never 0, the HELLO's token
            self.client = sender
            self._answered = bytearray(n_ticks)
            self._nonce = values["nonce"]
            self._welcome = wire.pack(wire.WELCOME, self.token, nonce=self._nonce, sample_time=sample_time,
                                      n_ticks=n_ticks, clock=wire.CLOCKS.index(clock), deadline=deadline,
                                      held_ticks=held_ticks, scenario=wire.encode_name(scenario))
            self._sock.sendto(self._welcome, sender)
            return sender

    def _reject(self, data: bytes, sender: tuple, reason: str) -> None:
        """REJECT a HELLO (of any version: its nonce sits where every version's HELLO has it)."""
        nonce = int.from_bytes(data[16:24], "little") if len(data) >= wire.HELLO.size else 0
        self._sock.sendto(wire.pack(wire.REJECT, nonce=nonce, server_version=wire.VERSION,
                                    reason=wire.REJECT_REASONS.index(reason)), sender)

    # ---- one tick ----
    def send_measurement(self, seq: int, values: dict) -> float:
        """Send tick `seq`'s MEASUREMENT (`values`: every slot after ``seq``); returns the send time."""
        self._measurement = wire.pack(wire.MEASUREMENT, self.token, seq=seq, **values)
        self._sock.sendto(self._measurement, self.client)
        self.counts.measurements_sent += 1
        return time.perf_counter()

    def resend_measurement(self) -> None:
        """The last MEASUREMENT again (lockstep, when its COMMAND is overdue: a datagram can be lost)."""
        self._sock.sendto(self._measurement, self.client)
        self.counts.resent += 1

    def receive_command(self, seq: int, until: float, strict: bool = False) -> Command | None:
        """The client's COMMAND for tick `seq` arriving before `until` (``perf_counter`` s), or
        None; every other datagram meanwhile is dropped and counted. `strict` (real time): a
        command read off the socket after `until` (the server was descheduled) is late too."""
        while True:
            got = self._receive(until)
            if got is None:
                return None
            data, sender = got
            command = self._command(data, sender, seq)
            if command is not None and strict and time.perf_counter() > until:  # read after its deadline
                self.counts.dropped["late"] += 1
                continue
            if command is not None:
                self._answered[seq] = 1
                self.counts.commands_accepted += 1
                if any(math.isfinite(u) and abs(u) > 1.0 for u in command):
                    self.counts.clipped += 1
                return Command(command, time.perf_counter())

    def _command(self, data: bytes, sender: tuple, seq: int) -> tuple[float, float] | None:
        drop = self.counts.dropped
        if sender[:2] != self.client[:2]:
            drop["wrong_sender"] += 1
            if wire.hello_version(data) is not None:  # a second client: say why
                self._reject(data, sender, "busy")
            return None
        message = self._parsed(data)
        if message is None:
            return None
        layout, values = message
        if layout is wire.HELLO and values["nonce"] == self._nonce:  # our WELCOME was lost: the same again
            self._sock.sendto(self._welcome, sender)
            self.counts.welcomes_resent += 1
            return None
        if layout is not wire.COMMAND:
            drop["unexpected_kind"] += 1
            return None
        if values["token"] != self.token:
            drop["wrong_token"] += 1
            return None
        got = values["seq"]
        if got != seq:
            if got > seq or got >= len(self._answered):
                drop["future"] += 1
            else:
                drop["replayed" if self._answered[got] else "late"] += 1
            return None
        return values["duty_flexor"], values["duty_extensor"]

    def end(self, reason: str, ticks: int) -> None:
        """END, three times (a datagram can be lost; a client stops at the first)."""
        if self.client is None:
            return
        message = wire.pack(wire.END, self.token, ticks=ticks, reason=wire.END_REASONS.index(reason))
        for _ in range(3):
            try:
                self._sock.sendto(message, self.client)
            except OSError:  # the client's side is gone: nothing to tell
                return

    # ---- datagrams ----
    def _receive(self, until: float) -> tuple[bytes, tuple] | None:
        while True:
            remaining = until - time.perf_counter()
            if remaining <= 0.0:
                return None
            self._sock.settimeout(remaining)
            try:
                return self._sock.recvfrom(_BUFFER)
            except socket.timeout:
                return None
            except ConnectionError:  # an ICMP error from an earlier send (Windows reports it here)
                continue

    def _parsed(self, data: bytes) -> tuple | None:
        try:
            return wire.parse(data)
        except wire.WireError as exc:
            self.counts.dropped[exc.reason] += 1
            return None


__all__ = ["ServerEndpoint", "Counts", "Command", "NoClient", "DROPS"]
