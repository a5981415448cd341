"""The bridge's settings (address, clock mode, deadlines), each declared once with unit, range and source."""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass

from hurex_mj.bridge.wire import CLOCKS
from hurex_mj.core.fields import Choice, Field, FieldError, Flag, Text, check_declared, declare, declared

#: The port `hurex-mj serve` listens on unless told (an unassigned one, above the registered range's usual picks).
DEFAULT_PORT = 47800


@dataclass(frozen=True)
class BridgeSettings:
    """How ``hurex-mj serve`` exchanges a run's ticks with its client."""

    host: str = declare("127.0.0.1", Text(r"[0-9A-Fa-f:.]+", "an IPv4 or IPv6 address (numbers, no host name)",
                                          "chosen: loopback, so nothing off this machine reaches the valves"),
                        "address the server binds to; one that is not loopback needs `allow_remote` (--allow-remote)")
    port: int = declare(DEFAULT_PORT, Field("", 0, 65535, "UDP; 0: any free port (printed when ready)",
                                            integer=True), "UDP port the server binds to")
    allow_remote: bool = declare(False, Flag("chosen: a stray sender off this machine must not reach the valves "
                                             "by a typo"), "allow binding to an address that is not loopback")
    clock: str = declare("lockstep", Choice(CLOCKS), "lockstep: the plant waits for each command (deterministic); "
                         "realtime: the plant advances at wall-clock rate")
    connect_timeout: float = declare(60.0, Field("s", 0.0, 86400.0, "chosen: time to start a client by hand",
                                                 low_open=True), "longest wait for the client's HELLO")
    client_timeout: float = declare(5.0, Field("s", 0.0, 3600.0, "chosen: far beyond any tick, short enough that a "
                                               "crashed client does not hang a test", low_open=True),
                                    "no valid command for this long: the client is lost and the run ends "
                                    "(in lockstep, the wait for one command)")
    deadline: float = declare(0.8, Field("-", 0.0, 1.0, "chosen: the rest of the tick is the plant's own "
                                         "computation", low_open=True),
                              "real time: fraction of the tick period a command may take after its measurement")
    held_ticks: int = declare(1, Field("ticks", 0, 1000, "chosen: a vanished client reaches the safe state within "
                                       "two ticks", integer=True),
                              "real time: ticks the valves hold the last duties without a command before the "
                              "supervisor's missed-tick safe state")

    def __post_init__(self) -> None:
        check_declared(self, prefix="bridge.")
        try:
            address = ipaddress.ip_address(self.host)
        except ValueError:
            raise FieldError("bridge.host", self.host, declared(BridgeSettings)["host"].describe(),
                             f"bridge.host = {self.host!r} is not an IP address") from None
        if not address.is_loopback and not self.allow_remote:
            raise FieldError("bridge.host", self.host, "a loopback address (127.0.0.1, ::1) unless allow_remote",
                             f"bridge.host = {self.host!r} is not a loopback address: anything that reaches it "
                             "could move the valves; pass --allow-remote to bind it anyway")

    @property
    def loopback(self) -> bool:
        return ipaddress.ip_address(self.host).is_loopback


@dataclass(frozen=True)
class ClientSettings:
    """Where a bridge client finds its server, and how long it waits for it."""

    host: str = declare("127.0.0.1", Text(r"[0-9A-Za-z:._-]+", "an IP address or a host name",
                                          "the server's default address"), "the server's address")
    port: int = declare(DEFAULT_PORT, Field("", 1, 65535, "the server's default port", integer=True),
                        "the server's UDP port")
    timeout: float = declare(10.0, Field("s", 0.0, 3600.0, "chosen: longer than the server's lockstep wait for "
                                         "a command", low_open=True),
                             "silence from the server (or no answer to HELLO) that ends the client")

    def __post_init__(self) -> None:
        check_declared(self, prefix="client.")


__all__ = ["BridgeSettings", "ClientSettings", "DEFAULT_PORT"]
