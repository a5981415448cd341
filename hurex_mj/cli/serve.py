"""``hurex-mj serve SCENARIO``: the scenario's plant closing its loop on an external controller over UDP."""

from __future__ import annotations

import argparse
import ipaddress
import sys
import warnings
from pathlib import Path
from typing import Callable

from hurex_mj.bridge.endpoint import NoClient
from hurex_mj.bridge.serve import FOLDER, ClientLost, serve
from hurex_mj.bridge.settings import BridgeSettings
from hurex_mj.cli.common import EXIT_OK, PROG, Command, CommandFailed, field_type, output_path
from hurex_mj.controllers import CONTROLLERS
from hurex_mj.core.fields import Choice, Text, declared, declared_docs
from hurex_mj.core.files import writable_folder
from hurex_mj.experiments.runs import run_folder
from hurex_mj.sim.scenario import load_scenario
from hurex_mj.sim.schema import DURATION

#: The settings given on the command line (every one of BridgeSettings), flag -> field.
FLAGS = {"--host": "host", "--port": "port", "--clock": "clock", "--connect-timeout": "connect_timeout",
         "--client-timeout": "client_timeout", "--deadline": "deadline", "--held-ticks": "held_ticks"}


def address_type(spec: Text) -> Callable[[str], str]:
    """An argparse ``type=`` for ``--host``: `spec`'s text that is also an IP address (`spec`'s pattern
    lets through text such as ``1.2.3`` that is not one)."""
    text_type = field_type(spec, "an address")

    def parse(text: str) -> str:
        value = text_type(text)
        try:
            ipaddress.ip_address(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an IP address: {spec.describe()}") from None
        return value
    parse.__name__ = "an address"
    return parse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="shipped scenario name (see `hurex-mj scenarios`) or path to a .toml file")
    parser.add_argument("--controller", type=field_type(Choice(tuple(CONTROLLERS)), "a controller name"),
                        help="the scenario's controller whose period and initial co-contraction the plant takes "
                             "(default: the first the scenario lists); the controller itself is the client")
    specs, docs = declared(BridgeSettings), declared_docs(BridgeSettings)
    for flag, name in FLAGS.items():
        spec = specs[name]
        kind = address_type(spec) if name == "host" else field_type(spec, f"a value for {flag}")
        parser.add_argument(flag, dest=name, type=kind, default=None,
                            help=f"{docs[name]} "
                                 f"({spec.describe()}; default {getattr(BridgeSettings(), name)})")
    parser.add_argument("--allow-remote", action="store_true",
                        help="allow --host to be an address other than loopback (anything that reaches it can "
                             "move the valves: only on a network you trust)")
    parser.add_argument("--out", type=output_path, default=Path("out/serve"), help="output folder (default: out/serve)")
    parser.add_argument("--duration", type=field_type(DURATION, "a number of seconds"),
                        help=f"override the run length, s, {DURATION.range_text()}")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")


def handle(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    given = {name: getattr(args, name) for name in FLAGS.values() if getattr(args, name) is not None}
    settings = BridgeSettings(**given, allow_remote=args.allow_remote)
    controller = args.controller or scenario.run.controllers[0]
    writable_folder(args.out, "--out")
    run_folder(args.out, scenario.name, FOLDER)  # reached through no link: checked before the client comes

    def ready(host: str, port: int) -> None:
        if not settings.loopback:
            warnings.warn(f"bound to {host}, not loopback: any host that reaches it can send commands (they still "
                          "need the session's token)")
        print(f"{PROG} serve: listening on {host}:{port}", file=sys.stderr, flush=True)

    try:
        record = serve(scenario, controller, settings, args.out, figures=not args.no_figures,
                       duration=args.duration, on_ready=ready)
    except NoClient as exc:
        raise CommandFailed(str(exc)) from None
    except ClientLost as exc:
        raise CommandFailed(str(exc)) from None
    print(summary_line(scenario.name, record))
    return EXIT_OK


def summary_line(name: str, record: dict) -> str:
    b = record["bridge"]
    jitter = b.get("period_jitter_us", {})
    timing = f", period jitter p99 {jitter['p99']:.0f} us" if jitter.get("count") else ""
    return (f"{name} / bridge ({b['clock']}): RMSE {record['rmse_deg']:.4f} deg, {b['ticks_run']} of "
            f"{b['ticks_planned']} ticks, {b['commands_accepted']} commands, {b['held_ticks']} held, "
            f"{b['missed_ticks']} missed, {b['dropped_total']} datagrams dropped{timing}, "
            f"{record['event_count']} supervisor event(s); files in {record['folder']}")


COMMAND = Command("serve one scenario's plant to an external controller over UDP (lockstep or real time)",
                  add_arguments, handle)
