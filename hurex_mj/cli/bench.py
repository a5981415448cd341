"""``hurex-mj bench`` and ``hurex-mj bench-bridge``: the twin's speed figures, and the bridge's real-time figures, each as a table and as JSON."""

from __future__ import annotations

import argparse
from pathlib import Path

from hurex_mj.bench.speed import format_table, run_all
from hurex_mj.bridge import benchmark
from hurex_mj.cli.common import EXIT_OK, Command, CommandFailed, field_type, output_path
from hurex_mj.cli.progress import progress_bar
from hurex_mj.core.fields import Field
from hurex_mj.core.files import writable_file, writable_folder, write_json
from hurex_mj.core.units import LONGEST_RUN_S
from hurex_mj.sim.schema import DURATION

SECONDS = Field("s", 0.0, LONGEST_RUN_S, "simulated seconds per stepping case and per batch run", low_open=True)
LOOP_SECONDS = Field("s", 0.0, LONGEST_RUN_S, "simulated seconds of the closed-loop case", low_open=True)
REPEATS = Field("", 1, 100, "repeats per stepping case, the best kept", integer=True)
BATCH = Field("", 1, 4096, "closed loops in the lockstep batch", integer=True)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=field_type(SECONDS, "a number of seconds"), default=10.0,
                        help=f"simulated seconds per stepping case and per batch run, {SECONDS.range_text()} "
                             "(default 10)")
    parser.add_argument("--loop-seconds", type=field_type(LOOP_SECONDS, "a number of seconds"), default=60.0,
                        help=f"simulated seconds of the paper's closed loop, {LOOP_SECONDS.range_text()} (default 60)")
    parser.add_argument("--repeats", type=field_type(REPEATS, "an integer"), default=3,
                        help=f"repeats per stepping case (the best is kept), {REPEATS.range_text()} (default 3)")
    parser.add_argument("--batch", type=field_type(BATCH, "an integer"), default=64,
                        help=f"closed loops in the lockstep batch, {BATCH.range_text()} (default 64)")
    parser.add_argument("--json", type=output_path, default=Path("out/bench/bench.json"),
                        help="where the figures are written as JSON (default: out/bench/bench.json)")


def handle(args: argparse.Namespace) -> int:
    writable_file(args.json, "--json")  # before the minutes of measuring
    figures = run_all(args.seconds, args.repeats, args.batch, args.loop_seconds, progress=progress_bar("bench"))
    print(format_table(figures))
    write_json(args.json, {**figures, "lockstep": {str(k): v for k, v in figures["lockstep"].items()}})
    print(f"\nfigures written to {args.json}")
    return EXIT_OK


COMMAND = Command("speed benchmark of the twin (native and Python backends, batch, compile time)", add_arguments,
                  handle)


def add_bridge_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--duration", type=field_type(DURATION, "a number of seconds"), default=20.0,
                        help=f"simulated seconds per served run, {DURATION.range_text()} (default 20; a "
                             "real-time run lasts as many wall seconds)")
    parser.add_argument("--out", type=output_path, default=Path("out/bench/bridge"),
                        help="folder of the served runs' files, one per clock (default: out/bench/bridge)")
    parser.add_argument("--json", type=output_path, default=Path("out/bench/bridge.json"),
                        help="where the figures are written as JSON (default: out/bench/bridge.json)")


def handle_bridge(args: argparse.Namespace) -> int:
    writable_file(args.json, "--json")  # before the minutes of measuring
    writable_folder(args.out, "--out")
    try:
        figures = benchmark.run_benchmark(args.duration, args.out)
    except benchmark.BenchmarkError as exc:
        raise CommandFailed(str(exc)) from None
    print(benchmark.format_table(figures))
    write_json(args.json, figures)
    print(f"\nfigures written to {args.json}")
    return EXIT_OK


BRIDGE = Command("real-time benchmark of the bridge (serve + drive at 100 Hz and 1 kHz, lockstep and real time: "
                 "period jitter, command latency, RMSE)", add_bridge_arguments, handle_bridge)
