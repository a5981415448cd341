"""``hurex-mj drive SCENARIO --controller NAME``: a shipped controller as the external client of ``hurex-mj serve``."""

from __future__ import annotations

import argparse

from hurex_mj.bridge.client import BridgeError
from hurex_mj.bridge.drive import drive
from hurex_mj.bridge.settings import BridgeSettings
from hurex_mj.cli.common import EXIT_OK, Command, CommandFailed, field_type
from hurex_mj.cli.serve import address_type
from hurex_mj.controllers import CONTROLLERS
from hurex_mj.core.fields import Choice, Field, declared
from hurex_mj.sim.scenario import load_scenario

TIMEOUT = Field("s", 0.0, 3600.0, "chosen", low_open=True)
#: The server's port: the bridge's ports but 0 (nothing can be sent to port 0).
PORT = Field("-", 1, 65535, "UDP", integer=True)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    specs = declared(BridgeSettings)
    parser.add_argument("scenario", help="the scenario the server serves (its controller is built from it)")
    parser.add_argument("--controller", required=True, type=field_type(Choice(tuple(CONTROLLERS)), "a controller name"),
                        help=f"controller name, one of {', '.join(CONTROLLERS)}")
    parser.add_argument("--host", type=address_type(specs["host"]), default=BridgeSettings.host,
                        help=f"the server's address (default {BridgeSettings.host})")
    parser.add_argument("--port", type=field_type(PORT, "a port"), default=BridgeSettings.port,
                        help=f"the server's UDP port (default {BridgeSettings.port})")
    parser.add_argument("--timeout", type=field_type(TIMEOUT, "a number of seconds"), default=10.0,
                        help=f"silence from the server that ends the client, s ({TIMEOUT.range_text()}; default 10)")


def handle(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    try:
        summary = drive(scenario, args.controller, args.host, args.port, args.timeout)
    except BridgeError as exc:
        raise CommandFailed(str(exc)) from None
    print(f"{scenario.name} / {args.controller} over the bridge: {summary.ticks} ticks answered, the server ended "
          f"({summary.reason}) after {summary.server_ticks} ticks")
    if summary.reason != "done":
        raise CommandFailed(f"the server ended the session early: {summary.reason}")
    return EXIT_OK


COMMAND = Command("run a shipped controller as the external client of `hurex-mj serve`", add_arguments, handle)
