"""``hurex-mj drive SCENARIO --controller NAME``: a shipped controller as the external client of ``hurex-mj serve``."""

from __future__ import annotations

import argparse

from hurex_mj.bridge.client import BridgeError
from hurex_mj.bridge.drive import drive
from hurex_mj.bridge.settings import ClientSettings
from hurex_mj.cli.common import EXIT_OK, Command, CommandFailed, field_type
from hurex_mj.controllers import CONTROLLERS
from hurex_mj.core.fields import Choice, declared, declared_docs
from hurex_mj.sim.scenario import load_scenario


def add_arguments(parser: argparse.ArgumentParser) -> None:
    specs, docs = declared(ClientSettings), declared_docs(ClientSettings)
    parser.add_argument("scenario", help="the scenario the server serves (its controller is built from it)")
    parser.add_argument("--controller", required=True, type=field_type(Choice(tuple(CONTROLLERS)), "a controller name"),
                        help=f"controller name, one of {', '.join(CONTROLLERS)}")
    for name in ("host", "port", "timeout"):
        spec = specs[name]
        parser.add_argument(f"--{name}", type=field_type(spec, f"a value for --{name}"),
                            default=getattr(ClientSettings, name),
                            help=f"{docs[name]} ({spec.describe()}; default {getattr(ClientSettings, name)})")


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
