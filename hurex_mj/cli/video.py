"""The ``hurex-mj video`` subcommand: render a run of a scenario to a video file, or measure rendering speed.

``hurex-mj video SCENARIO [--controller NAME] [--out FILE] [--fps 30] [--camera NAME]
[--size WxH] [--duration S] [--quality fast|high]``; ``--benchmark`` measures the
rendering speed. Exit status as ``hurex-mj``: 0 written, 2 bad input, 3 a physically
impossible state or a failed run (the video up to it is kept), 1 no OpenGL context.
"""

from __future__ import annotations

import argparse
import sys

from hurex_mj.cli.common import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_IMPOSSIBLE, EXIT_OK, Command, field_type
from hurex_mj.cli.progress import progress_bar
from hurex_mj.core.fields import InputError
from hurex_mj.plant.twin import PhysicallyImpossibleState
from hurex_mj.sim.runner import RunFailed
from hurex_mj.sim.schema import DURATION
from hurex_mj.video.options import (
    DEFAULT_CAMERA,
    DEFAULT_FPS,
    DEFAULT_QUALITY,
    DEFAULT_SIZE,
    FPS,
    MAX_GIF_FPS,
    parse_size,
)
from hurex_mj.video.recorder import record_scenario
from hurex_mj.video.render_speed import benchmark_render, benchmark_text
from hurex_mj.video.scene import QUALITIES, gl_available

PROG = "hurex-mj video"
DESCRIPTION = ("Render a closed-loop run of a scenario to a video (headless; MUJOCO_GL=egl). "
               "The format follows the extension of --out: .mp4 (default), .gif or .webp.")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``hurex-mj video`` (its parser is kept as ``args.video_parser`` for usage errors)."""
    parser.add_argument("scenario", nargs="?", help="scenario name (see `hurex-mj scenarios`) or path to a .toml file")
    parser.add_argument("--controller", help="controller name (default: the scenario's first controller)")
    parser.add_argument("--out", help="output file (default: <scenario>_<controller>.mp4 in the current directory)")
    parser.add_argument("--fps", type=field_type(FPS, "a number of frames per second"), default=DEFAULT_FPS,
                        help=f"frames per second, {FPS.range_text(with_unit=False)} (default {DEFAULT_FPS:g}; "
                             f"GIF at most {MAX_GIF_FPS:g})")
    parser.add_argument("--camera", default=DEFAULT_CAMERA,
                        help="camera: side, three_quarter, knee_closeup (the scene's), device_side, device_closeup "
                             f"(mirrored views from the device's side: pulley and cables in front); default "
                             f"{DEFAULT_CAMERA}")
    parser.add_argument("--size", default=f"{DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]}", type=str,
                        help="WIDTHxHEIGHT in pixels, up to 1280x720, even for MP4 "
                             f"(default {DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]})")
    parser.add_argument("--duration", type=field_type(DURATION, "a number of seconds"),
                        help=f"simulated seconds, {DURATION.range_text()} (default: the scenario's run length)")
    parser.add_argument("--quality", choices=QUALITIES, default=DEFAULT_QUALITY,
                        help="fast: no shadows/reflections/MSAA (default); high: the scene's settings")
    parser.add_argument("--benchmark", action="store_true",
                        help="measure the rendering speed (frames/s) for both qualities and exit")
    parser.set_defaults(video_parser=parser)


def _usage_error(args: argparse.Namespace, message: str) -> int:
    """Usage and `message` on stderr, exit status 2, as argparse reports bad options."""
    parser = getattr(args, "video_parser", None)
    if parser is not None:
        parser.error(message)  # raises SystemExit(2)
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def handle(args: argparse.Namespace) -> int:
    """Render the run `args` ask for, or the benchmark; the exit status."""
    try:
        size = parse_size(args.size)
    except ValueError as exc:
        return _usage_error(args, str(exc))
    ok, why = gl_available()
    if not ok:
        print(f"{PROG}: error: {why}; on a headless machine set MUJOCO_GL=egl", file=sys.stderr)
        return EXIT_FAILED
    if args.benchmark:
        results = benchmark_render(size=size, camera=args.camera)
        print(benchmark_text(results, size))
        return EXIT_OK
    if not args.scenario:
        return _usage_error(args, "the scenario is required (a name or a .toml path), unless --benchmark")
    try:
        info = record_scenario(args.scenario, args.controller, args.out, duration=args.duration, fps=args.fps,
                               camera=args.camera, size=size, quality=args.quality,
                               progress=progress_bar("rendering"))
    except InputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (PhysicallyImpossibleState, RunFailed) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_IMPOSSIBLE
    print(info.summary())
    return EXIT_OK


COMMAND = Command("render a video of a run", add_arguments, handle)
