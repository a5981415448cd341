"""``hurex-mj run SCENARIO``: one scenario with one or all of its controllers; log, metrics.json, PNGs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hurex_mj.analysis.plots import plot_comparison
from hurex_mj.analysis.records import controller_label
from hurex_mj.cli.common import EXIT_OK, Command, field_type, output_path
from hurex_mj.cli.progress import progress_bar
from hurex_mj.controllers import CONTROLLERS
from hurex_mj.core.fields import Choice
from hurex_mj.core.files import refuse_links, writable_folder
from hurex_mj.experiments.runs import execute
from hurex_mj.plant.layout import BACKENDS
from hurex_mj.sim.runlog import RunLog
from hurex_mj.sim.scenario import load_scenario
from hurex_mj.sim.schema import DURATION


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="shipped scenario name (see `hurex-mj scenarios`) or path to a .toml file")
    parser.add_argument("--controller", type=field_type(Choice(tuple(CONTROLLERS)), "a controller name"),
                        help=f"controller name, one of {', '.join(CONTROLLERS)} (default: every controller the "
                             "scenario lists)")
    parser.add_argument("--out", type=output_path, default=Path("out/run"), help="output folder (default: out/run)")
    parser.add_argument("--backend", type=field_type(Choice(BACKENDS), "a backend name"), default=None,
                        help="physics callbacks: native (numba-compiled) or python (the reference, same results, "
                             "slower); default: each scenario's [run] backend, native unless it says otherwise")
    parser.add_argument("--duration", type=field_type(DURATION, "a number of seconds"),
                        help=f"override the run length, s, {DURATION.range_text()} (quick runs)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")


def handle(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    writable_folder(args.out, "--out")  # before anything runs
    controllers = [args.controller] if args.controller else list(scenario.run.controllers)
    comparison = refuse_links(args.out, args.out / scenario.name / "comparison.png")
    if comparison.exists():  # it compares runs about to be replaced: it says so until a new one is made
        comparison.replace(comparison.with_name("comparison_stale.png"))
    records = []
    for name in controllers:
        print(f"running {scenario.name} with {controller_label(name)} ...", file=sys.stderr, flush=True)
        record = execute(str(scenario.source), name, args.out, duration=args.duration, backend=args.backend,
                         figures=not args.no_figures, progress=progress_bar(f"{scenario.name} / {name}"))
        records.append(record)
        print(f"{scenario.name} / {name}: RMSE {record['rmse_deg']:.4f} deg, max {record['max_abs_error_deg']:.4f} deg, "
              f"lag {record['phase_lag_s']:.4f} s, air {record['air_used_g']:.3f} g ({record['air_used_nl']:.2f} NL), "
              f"{record['valve_reversals']} reversals, tick {record['tick_mean_us']:.1f} us, "
              f"files in {args.out / record['folder']}")
        print(f"{scenario.name} / {name}: {_events_line(record)}")
    if len(records) > 1 and not args.no_figures:
        logs = {r["controller"]: RunLog.load_npz(args.out / r["folder"] / "log.npz") for r in records}
        path = plot_comparison(logs, comparison, f"{scenario.name}: " + " vs ".join(controller_label(c) for c in logs))
        comparison.with_name("comparison_stale.png").unlink(missing_ok=True)
        print(f"comparison figure: {path}")
    return EXIT_OK


def _events_line(record: dict) -> str:
    """The supervisor's events of a run in one line (their list is in metrics.json)."""
    if not record.get("supervised"):
        return "no safety supervisor ([safety] enabled = false)"
    if not record.get("events"):
        return "safety supervisor: no event"
    shown = "; ".join(f"{e['time_s']:.2f} s {e['cause']} ({e['reaction']})" for e in record["events"][:3])
    more = f"; and {record['event_count'] - 3} more" if record["event_count"] > 3 else ""
    return f"safety supervisor: {record['event_count']} event(s): {shown}{more}"


COMMAND = Command("run one scenario with one or all of its controllers", add_arguments, handle)
