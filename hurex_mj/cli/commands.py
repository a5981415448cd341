"""The ``hurex-mj`` command line (also ``python -m hurex_mj``).

| command | what it does |
|---|---|
| `hurex-mj run SCENARIO [--controller NAME] [--out DIR] [--duration S]` | one scenario (name or path) with one or all of its controllers: log (npz + csv), metrics.json, PNGs |
| `hurex-mj paper [--out DIR] [--set paper/extended/all] [--scenario S ...] [--duration S] [--workers N] [--video [--video-size WxH] [--video-fps F]]` | the paper set, then the extended set (gait trainer, patient), with both controllers: DIR/metrics.json and DIR/REPORT.md, optionally a video per run |
| `hurex-mj scenarios [FILE ...]` | list the shipped scenarios, or validate scenario files |
| `hurex-mj params [--scenario S]` | the parameter table (nominal, or a scenario's plant) |
| `hurex-mj demo [--out DIR]` | open loop: the twin under a fixed valve sequence, one PNG (no controller needed) |
| `hurex-mj bench ...`, `hurex-mj video ...` | delegated to ``hurex_mj.sim.bench.main(argv)`` / ``hurex_mj.video.legacy.main(argv)`` when installed |

Exit status: 0 success; 2 bad input (scenario file, option value), with a one-line
message naming the file, the key and the allowed range; 3 a physically impossible state
(the message names the scenario, the controller and the time); 1 other failures (e.g.
`paper --video` where no OpenGL context can be made, reported before any run).

New subcommands register in :data:`COMMANDS` (built-in: a parser builder and a handler)
or :data:`DELEGATED` (a module with ``main(argv) -> int``, imported only when used).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_IMPOSSIBLE = 0, 1, 2, 3
PROG = "hurex-mj"


class CommandFailed(RuntimeError):
    """A handler's failure reported as one line, exit status 1 (e.g. no OpenGL for --video)."""


@dataclass(frozen=True)
class Command:
    """A built-in subcommand: help line, argument builder, handler(args) -> exit status."""

    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    handler: Callable[[argparse.Namespace], int]


# ---------------------------------------------------------------------------------------------
# Argument types
# ---------------------------------------------------------------------------------------------

def positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    # The same range as a scenario's [run] duration_s: at least one 10 ms controller tick.
    if not (0.01 <= value <= 3600.0):
        raise argparse.ArgumentTypeError(f"{value:g} s is outside the allowed range [0.01, 3600] s")
    return value


def video_size(text: str) -> tuple[int, int]:
    """'480x360' -> (480, 360): even width and height of at least 16 px (the upper bound,
    the scene's offscreen buffer, is checked before the first run)."""
    parts = text.lower().split("x")
    try:
        width, height = (int(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not WIDTHxHEIGHT in pixels (e.g. 480x360)") from None
    if width < 16 or height < 16:
        raise argparse.ArgumentTypeError(f"{width}x{height} is outside the allowed range: at least 16x16 px")
    if width % 2 or height % 2:
        raise argparse.ArgumentTypeError(f"{width}x{height}: MP4 (H.264, yuv420p) needs an even width and height")
    return width, height


def video_fps(text: str) -> float:
    from hurex_mj.video.legacy import MAX_FPS

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of frames per second") from None
    if not (0.0 < value <= MAX_FPS):
        raise argparse.ArgumentTypeError(f"{value:g} is outside the allowed range (0, {MAX_FPS:g}] frames/s")
    return value


def worker_count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 1 <= value <= 64:
        raise argparse.ArgumentTypeError(f"{value} is outside the allowed range [1, 64]")
    return value


# ---------------------------------------------------------------------------------------------
# run
# ---------------------------------------------------------------------------------------------

def _add_run(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="shipped scenario name (see `hurex-mj scenarios`) or path to a .toml file")
    parser.add_argument("--controller", help="controller name (default: every controller the scenario lists)")
    parser.add_argument("--out", type=Path, default=Path("out/run"), help="output folder (default: out/run)")
    parser.add_argument("--duration", type=positive_seconds, help="override the run length, s (quick runs)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")


def _run(args: argparse.Namespace) -> int:
    from hurex_mj.experiments.pipeline import execute
    from hurex_mj.analysis.plots import controller_label, plot_comparison
    from hurex_mj.sim.runner import RunLog
    from hurex_mj.sim.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    controllers = [args.controller] if args.controller else list(scenario.run.controllers)
    records = []
    for name in controllers:
        print(f"running {scenario.name} with {controller_label(name)} ...", file=sys.stderr, flush=True)
        record = execute(str(scenario.source), name, args.out, duration=args.duration,
                         figures=not args.no_figures, progress=_progress_bar())
        records.append(record)
        print(f"{scenario.name} / {name}: RMSE {record['rmse_deg']:.4f} deg, max {record['max_abs_error_deg']:.4f} deg, "
              f"lag {record['phase_lag_s']:.4f} s, air {record['air_used_g']:.3f} g ({record['air_used_nl']:.2f} NL), "
              f"{record['valve_reversals']} reversals, tick {record['tick_mean_us']:.1f} us, "
              f"files in {args.out / record['folder']}")
    if len(records) > 1 and not args.no_figures:
        logs = {r["controller"]: RunLog.load_npz(args.out / r["folder"] / "log.npz") for r in records}
        path = plot_comparison(logs, args.out / scenario.name / "comparison.png",
                               f"{scenario.name}: " + " vs ".join(controller_label(c) for c in logs))
        print(f"comparison figure: {path}")
    return EXIT_OK


def _progress_bar() -> Callable[[float], None] | None:
    """A progress callback drawing a percentage on stderr, only when it is a terminal."""
    if not sys.stderr.isatty():
        return None

    def show(fraction: float) -> None:
        end = "\n" if fraction >= 1.0 else ""
        print(f"\r  {100.0 * fraction:5.1f} %", end=end, file=sys.stderr, flush=True)
    return show


# ---------------------------------------------------------------------------------------------
# paper
# ---------------------------------------------------------------------------------------------

def _add_paper(parser: argparse.ArgumentParser) -> None:
    from hurex_mj.experiments.pipeline import SET_CHOICES, VIDEO_FPS, VIDEO_SIZE

    parser.add_argument("--out", type=Path, default=Path("out/paper"), help="output folder (default: out/paper)")
    parser.add_argument("--set", dest="set_name", choices=SET_CHOICES, default=None,
                        help="paper: the paper's experiments (with the targets); extended: beyond the paper (step, "
                             "chirp, gait trainer, patient); all: both, the paper set first (default)")
    parser.add_argument("--duration", type=positive_seconds, help="override every run's length, s (quick check)")
    parser.add_argument("--workers", type=worker_count, default=min(2, os.cpu_count() or 1),
                        help="worker processes (default: min(2, CPUs)); 1 runs in this process")
    parser.add_argument("--scenario", action="append", dest="scenarios", metavar="SCENARIO",
                        help="run only this scenario (name or path; repeatable; default: every scenario of --set); "
                             "with --set, it must belong to that set")
    parser.add_argument("--no-figures", action="store_true", help="skip every PNG figure")
    parser.add_argument("--video", action="store_true",
                        help="also render each run to <out>/<scenario>/<controller>/video.mp4 (each run is "
                             "simulated once, while rendering; needs an OpenGL context: MUJOCO_GL=egl)")
    parser.add_argument("--video-size", type=video_size, default=None, metavar="WxH",
                        help=f"video size in pixels, even, up to 1280x720 (default {VIDEO_SIZE[0]}x{VIDEO_SIZE[1]})")
    parser.add_argument("--video-fps", type=video_fps, default=None, metavar="FPS",
                        help=f"video frames per second, (0, 120] (default {VIDEO_FPS:g})")


#: Fields of the video settings -> the `paper` option that sets them (for error messages).
_VIDEO_OPTIONS = {"size": "--video-size", "fps": "--video-fps"}


def _paper(args: argparse.Namespace) -> int:
    from hurex_mj.experiments.pipeline import VIDEO_FPS, VIDEO_SIZE, VideoSettings, VideoUnavailable, run_paper
    from hurex_mj.analysis.report import command_line

    if not args.video and (args.video_size is not None or args.video_fps is not None):
        raise ValueError("--video-size and --video-fps need --video")
    video = (VideoSettings(size=args.video_size or VIDEO_SIZE, fps=args.video_fps or VIDEO_FPS)
             if args.video else None)
    try:
        result = run_paper(args.out, duration=args.duration, workers=args.workers, scenarios=args.scenarios,
                           figures=not args.no_figures, command=command_line(args.argv), sets=args.set_name,
                           video=video)
    except VideoUnavailable as exc:
        hint = ("EGL needs libEGL with a Mesa or GPU driver" if os.environ.get("MUJOCO_GL") == "egl"
                else "on a headless machine set MUJOCO_GL=egl")
        raise CommandFailed(f"--video: {_one_line(exc)}; {hint}") from None
    except ValueError as exc:
        message = _one_line(exc)
        field = message.split(" ", 1)[0]
        if video is not None and field in _VIDEO_OPTIONS:
            raise ValueError(f"{_VIDEO_OPTIONS[field]}: {message}") from None
        if message.startswith("scenario ") and " is not in set " in message:
            raise ValueError(f"--scenario / --set: {message}") from None
        raise
    for failure in result.failures:
        print(f"{PROG}: {failure['scenario']} / {failure['controller']} failed: {failure['type']}: "
              f"{failure['message']}", file=sys.stderr)
    print(result.report)
    return result.exit_code


# ---------------------------------------------------------------------------------------------
# scenarios, params
# ---------------------------------------------------------------------------------------------

def _add_scenarios(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="*", help="scenario files (or names) to validate instead of listing")


def _scenarios(args: argparse.Namespace) -> int:
    from hurex_mj.sim.scenario import load_scenario, shipped_scenarios

    if args.files:
        for spec in args.files:
            scenario = load_scenario(spec)
            print(f"{scenario.source}: ok ({scenario.name}: {scenario.description})")
        return EXIT_OK
    for path in shipped_scenarios():
        scenario = load_scenario(path, check_components=False)
        print(f"{scenario.name:24s} {scenario.description}")
    return EXIT_OK


def _add_params(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", help="show this scenario's plant (the twin) instead of the nominal model")


def _params(args: argparse.Namespace) -> int:
    from hurex_mj.physics.params import parameter_table

    if args.scenario:
        from hurex_mj.sim.scenario import load_scenario

        scenario = load_scenario(args.scenario, check_components=False)
        print(f"plant of scenario {scenario.name} (controllers use the nominal model):\n")
        print(parameter_table(scenario.plant))
    else:
        print(parameter_table())
    return EXIT_OK


# ---------------------------------------------------------------------------------------------
# demo (open loop, no controller)
# ---------------------------------------------------------------------------------------------

#: Open-loop demo: (duration s, flexor duty, extensor duty), applied in order.
DEMO_SEQUENCE = ((1.0, 0.0, 0.0), (1.5, 0.3, -0.3), (1.0, 0.0, 0.0), (3.0, -0.3, 0.3), (1.0, 0.0, 0.0),
                 (1.5, 0.3, -0.3), (1.0, 0.0, 0.0))


def _add_demo(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("out/demo"), help="output folder (default: out/demo)")


def _demo(args: argparse.Namespace) -> int:
    from hurex_mj.analysis.plots import save_figure
    from hurex_mj.plant.twin import KneeTwin

    twin = KneeTwin()
    twin.reset(knee=0.0, pressures_bar=(2.0, 2.0))
    rows = [(twin.time, twin.knee, *twin.pressures_bar, 0.0, 0.0)]
    with twin.callbacks():
        for seconds, flexor, extensor in DEMO_SEQUENCE:
            for _ in range(int(round(seconds / 0.01))):
                twin.step((flexor, extensor), 0.01)
                rows.append((twin.time, twin.knee, *twin.pressures_bar, flexor, extensor))
    path = save_figure(_demo_figure(rows), args.out / "demo.png")
    print(f"open-loop demo: {len(rows) - 1} ticks of 10 ms, final knee {rows[-1][1]:.3f} rad, "
          f"air {1000 * twin.air_used:.2f} g; figure {path}")
    return EXIT_OK


def _demo_figure(rows: list[tuple[float, ...]]):
    import numpy as np
    from matplotlib.figure import Figure

    data = np.array(rows)
    figure = Figure(figsize=(8.0, 7.0), layout="constrained")
    axes = figure.subplots(3, 1, sharex=True)
    axes[0].plot(data[:, 0], np.degrees(data[:, 1]))
    axes[0].set_ylabel("knee (deg)")
    axes[0].set_title("Open-loop demo: fixed valve sequence")
    axes[1].plot(data[:, 0], data[:, 2], label="flexor")
    axes[1].plot(data[:, 0], data[:, 3], label="extensor")
    axes[1].set_ylabel("pressure (bar gauge)")
    axes[2].plot(data[:, 0], data[:, 4], label="flexor")
    axes[2].plot(data[:, 0], data[:, 5], label="extensor")
    axes[2].set_ylabel("duty")
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[1].legend()
    axes[2].legend()
    return figure


# ---------------------------------------------------------------------------------------------
# Registry
# ---------------------------------------------------------------------------------------------

COMMANDS: dict[str, Command] = {
    "run": Command("run one scenario with one or all of its controllers", _add_run, _run),
    "paper": Command("the paper's experiments with both controllers: metrics.json and REPORT.md", _add_paper, _paper),
    "scenarios": Command("list the shipped scenarios, or validate scenario files", _add_scenarios, _scenarios),
    "params": Command("print the parameter table", _add_params, _params),
    "demo": Command("open-loop demo with a fixed valve sequence (writes a PNG)", _add_demo, _demo),
}

#: Subcommands implemented elsewhere: name -> (module with main(argv) -> int, help line).
DELEGATED: dict[str, tuple[str, str]] = {
    "bench": ("hurex_mj.sim.bench", "speed benchmark of the twin"),
    "video": ("hurex_mj.video.legacy", "render a video of a run"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description="MuJoCo digital twin of the HuREx knee exoskeleton.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, command in COMMANDS.items():
        command.add_arguments(sub.add_parser(name, help=command.help, description=command.help))
    for name, (module, help_line) in DELEGATED.items():
        available = importlib.util.find_spec(module) is not None
        sub.add_parser(name, help=help_line + ("" if available else " (not installed)"), add_help=False)
    return parser


def _delegate(name: str, argv: Sequence[str]) -> int:
    module_name, _ = DELEGATED[name]
    if importlib.util.find_spec(module_name) is None:
        print(f"{PROG}: error: the {name!r} command is not available in this installation ({module_name} is missing)",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    entry = getattr(importlib.import_module(module_name), "main", None)
    if not callable(entry):
        print(f"{PROG}: error: the {name!r} command is not available yet ({module_name} has no main(argv))",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    status = entry(list(argv))
    return EXIT_OK if status is None else int(status)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``hurex-mj``; returns the exit status."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in DELEGATED:
        return _delegate(argv[0], argv[1:])
    args = build_parser().parse_args(argv)
    args.argv = argv
    return _dispatch(args)


def _dispatch(args: argparse.Namespace) -> int:
    from hurex_mj.plant.twin import PhysicallyImpossibleState

    tic = time.perf_counter()
    try:
        status = COMMANDS[args.command].handler(args)
    except PhysicallyImpossibleState as exc:
        print(f"{PROG}: physically impossible state: {exc}", file=sys.stderr)
        return EXIT_IMPOSSIBLE
    except (ValueError, FileNotFoundError) as exc:
        print(f"{PROG}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except CommandFailed as exc:
        print(f"{PROG}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_FAILED
    if args.command in ("run", "paper"):
        print(f"{PROG} {args.command}: {time.perf_counter() - tic:.1f} s", file=sys.stderr)
    return status


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


