"""``hurex-mj soak``: the soak benchmark (an hour of supervised gait with random faults), its figures and JSON."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from hurex_mj.bench.soak import run_soak
from hurex_mj.bench.soak_plan import SoakSettings
from hurex_mj.cli.common import EXIT_OK, Command, field_type, output_path
from hurex_mj.cli.progress import progress_bar
from hurex_mj.core.fields import declared
from hurex_mj.core.files import writable_file, write_json

SPECS = declared(SoakSettings)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--duration", type=field_type(SPECS["duration"], "a number of seconds"), default=3600.0,
                        help=f"simulated seconds, {SPECS['duration'].range_text()} (default 3600: one hour)")
    parser.add_argument("--seed", type=field_type(SPECS["seed"], "an integer"), default=0,
                        help=f"seed of the faults and disturbances, {SPECS['seed'].range_text()} (default 0)")
    parser.add_argument("--no-tracemalloc", action="store_true",
                        help="do not trace the Python heap (much faster; the RSS is still read)")
    parser.add_argument("--json", type=output_path, default=Path("out/bench/soak.json"),
                        help="where the figures are written as JSON (default: out/bench/soak.json)")


def handle(args: argparse.Namespace) -> int:
    writable_file(args.json, "--json")  # before the minutes of running
    settings = SoakSettings(duration=args.duration, seed=args.seed, trace_python=not args.no_tracemalloc)
    result = run_soak(settings, progress=progress_bar("soak"))
    print("\n".join(result.lines()))
    write_json(args.json, {
        "settings": dataclasses.asdict(settings), "scenario": result.scenario, "controller": result.controller,
        "simulated_s": result.simulated_s, "wall_s": result.wall_s, "air_balance": result.balance,
        "memory": result.memory, "faults": [{**dataclasses.asdict(f), "detection_s": f.detection_s}
                                            for f in result.faults],
        "events_outside_faults": result.outside})
    print(f"\nfigures written to {args.json}")
    return EXIT_OK


COMMAND = Command("soak benchmark: an hour of supervised gait with random faults (air balance, memory, events)",
                  add_arguments, handle)
