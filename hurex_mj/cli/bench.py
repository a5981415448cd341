"""``hurex-mj bench``: the twin's speed against built-in actuators, and one controller tick, in one run."""

from __future__ import annotations

import argparse

from hurex_mj.cli.common import EXIT_OK, Command, field_type
from hurex_mj.core.fields import Field
from hurex_mj.core.units import LONGEST_RUN_S
from hurex_mj.sim.bench import controller_ticks_us, format_table, measure

SECONDS = Field("s", 0.0, LONGEST_RUN_S, "simulated seconds per case", low_open=True)
REPEATS = Field("", 1, 100, "repeats per case, the best kept", integer=True)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=field_type(SECONDS, "a number of seconds"), default=10.0,
                        help=f"simulated seconds per case, {SECONDS.range_text()} (default 10)")
    parser.add_argument("--repeats", type=field_type(REPEATS, "an integer"), default=3,
                        help=f"repeats per case (the best is kept), {REPEATS.range_text()} (default 3)")


def handle(args: argparse.Namespace) -> int:
    print(format_table(measure(args.seconds, args.repeats), args.seconds))
    print("\n| controller | median tick (us, Python) | target |\n|---|---|---|")
    for name, tick in controller_ticks_us().items():
        print(f"| {name} | {tick:.1f} | <= 100 |")
    return EXIT_OK


COMMAND = Command("speed benchmark of the twin", add_arguments, handle)
