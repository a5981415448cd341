"""``hurex-mj paper``: the paper set, then the extended set, with both controllers; metrics.json and REPORT.md."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from hurex_mj.analysis.report import command_line
from hurex_mj.analysis.sweep_table import MissingPyarrow
from hurex_mj.cli.common import PROG, Command, CommandFailed, field_type, one_line, output_path
from hurex_mj.core.fields import Choice, FieldError, InputError
from hurex_mj.experiments.paper import run_paper
from hurex_mj.experiments.runs import VIDEO_FPS, VIDEO_SIZE, VideoSettings, VideoUnavailable
from hurex_mj.experiments.sets import SET_CHOICES
from hurex_mj.experiments.sweep.paper import add_to_report, check_shipped_sweeps, report_section, run_shipped_sweeps
from hurex_mj.experiments.worker_pool import WORKERS, WorkerDied
from hurex_mj.plant.layout import BACKENDS
from hurex_mj.sim.schema import DURATION
from hurex_mj.video.options import FPS, parse_size

#: Fields of the video settings -> the `paper` option that sets them (for error messages).
VIDEO_OPTIONS = {"size": "--video-size", "fps": "--video-fps"}


def _size(text: str) -> tuple[int, int]:
    try:
        return parse_size(text)
    except FieldError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=output_path, default=Path("out/paper"), help="output folder (default: out/paper)")
    parser.add_argument("--set", dest="set_name", choices=SET_CHOICES, default=None,
                        help="paper: the paper's experiments (with the targets); extended: beyond the paper (step, "
                             "chirp, gait trainer, patient); all: both, the paper set first (default); faults: the "
                             "fault set (scenarios/faults, with REPORT.md's fault table)")
    parser.add_argument("--backend", type=field_type(Choice(BACKENDS), "a backend name"), default=None,
                        help="physics callbacks: native (numba-compiled) or python (the reference, same results, "
                             "slower); default: each scenario's [run] backend, native unless it says otherwise")
    parser.add_argument("--duration", type=field_type(DURATION, "a number of seconds"),
                        help=f"override every run's length, s, {DURATION.range_text()} (quick check)")
    parser.add_argument("--workers", type=field_type(WORKERS, "an integer"), default=min(2, os.cpu_count() or 1),
                        help=f"worker processes, {WORKERS.range_text()} (default: min(2, CPUs)); 1 runs in this "
                             "process")
    parser.add_argument("--scenario", action="append", dest="scenarios", metavar="SCENARIO",
                        help="run only this scenario (name or path; repeatable; default: every scenario of --set); "
                             "with --set, it must belong to that set")
    parser.add_argument("--no-figures", action="store_true", help="skip every PNG figure")
    parser.add_argument("--no-gain-study", action="store_true",
                        help="skip the gain study of the noise claim (both controllers at 0.1-1x the feedback gains "
                             "on the nominal, noise and +-50 %% runs)")
    parser.add_argument("--sweeps", action="store_true",
                        help="also run the shipped sweeps (scenarios/sweeps: robustness, valve_sizing) into "
                             "<out>/sweeps/ and add their summaries to REPORT.md (long: the full robustness study; "
                             "resumable)")
    parser.add_argument("--video", action="store_true",
                        help="also render each run to <out>/<scenario>/<controller>/video.mp4 (each run is "
                             "simulated once, while rendering; needs an OpenGL context: MUJOCO_GL=egl)")
    parser.add_argument("--video-size", type=_size, default=None, metavar="WxH",
                        help=f"video size in pixels, even, up to 1280x720 (default {VIDEO_SIZE[0]}x{VIDEO_SIZE[1]})")
    parser.add_argument("--video-fps", type=field_type(FPS, "a number of frames per second"), default=None,
                        metavar="FPS", help=f"video frames per second, {FPS.range_text(with_unit=False)} "
                                            f"(default {VIDEO_FPS:g})")


def handle(args: argparse.Namespace) -> int:
    if not args.video and (args.video_size is not None or args.video_fps is not None):
        raise InputError("--video-size and --video-fps need --video")
    video = (VideoSettings(size=args.video_size or VIDEO_SIZE, fps=args.video_fps or VIDEO_FPS)
             if args.video else None)
    specs = check_shipped_sweeps(args.out, duration=args.duration) if args.sweeps else []
    try:
        result = run_paper(args.out, duration=args.duration, backend=args.backend, workers=args.workers,
                           scenarios=args.scenarios,
                           figures=not args.no_figures, command=command_line(args.argv), sets=args.set_name,
                           video=video, with_gain_study=not args.no_gain_study)
    except VideoUnavailable as exc:
        hint = ("EGL needs libEGL with a Mesa or GPU driver" if os.environ.get("MUJOCO_GL") == "egl"
                else "on a headless machine set MUJOCO_GL=egl")
        raise CommandFailed(f"--video: {one_line(exc)}; {hint}") from None
    except FieldError as exc:
        if video is not None and exc.field in VIDEO_OPTIONS:
            raise InputError(f"{VIDEO_OPTIONS[exc.field]}: {one_line(exc)}") from None
        if exc.field == "scenario":
            raise InputError(f"--scenario / --set: {one_line(exc)}") from None
        raise
    for failure in result.failures:
        print(f"{PROG}: {failure['scenario']} / {failure['controller']} failed: {failure['type']}: "
              f"{failure['message']}", file=sys.stderr)
    status = result.exit_code
    if specs:
        try:
            done = run_shipped_sweeps(specs, args.out, workers=args.workers, duration=args.duration,
                                      say=lambda line: print(line, file=sys.stderr, flush=True))
        except (MissingPyarrow, WorkerDied) as exc:
            raise CommandFailed(f"--sweeps: {one_line(exc)}") from None
        add_to_report(result.report, report_section(done, args.out))
        status = status or max(r.exit_code for _, r in done)
    print(result.report)
    return status


COMMAND = Command("the paper's experiments with both controllers: metrics.json and REPORT.md", add_arguments, handle)
