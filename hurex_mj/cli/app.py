"""The one argparse tree of ``hurex-mj``: every subcommand, the dispatch and its exit statuses.

| command | module |
|---|---|
| `run SCENARIO` | :mod:`hurex_mj.cli.run` |
| `paper` | :mod:`hurex_mj.cli.paper` |
| `scenarios`, `params`, `schema` | :mod:`hurex_mj.cli.info` |
| `demo` | :mod:`hurex_mj.cli.demo` |
| `bench`, `bench-bridge` | :mod:`hurex_mj.cli.bench` |
| `soak` | :mod:`hurex_mj.cli.soak` |
| `video SCENARIO` | :mod:`hurex_mj.cli.video` |
| `identify pma`, `identify device` | :mod:`hurex_mj.cli.identify` |
| `sweep SPEC`, `sweep-schema` | :mod:`hurex_mj.cli.sweep` |
| `serve SCENARIO`, `drive SCENARIO` | :mod:`hurex_mj.cli.serve`, :mod:`hurex_mj.cli.drive` |
| `wire` | :mod:`hurex_mj.cli.wire` |
| `results` | :mod:`hurex_mj.cli.results` |

Exit status: 0 success; 2 bad input (scenario file, option value: any
:class:`~hurex_mj.core.fields.InputError`), with a one-line message naming the file, the
key and the allowed range; 3 a failed run: a physically impossible state, or a run without
the supervisor whose controller raised or answered non-finite duties (the message names the
scenario, the controller and the time; the run up to then is kept in ``<controller>.partial``); 1 other failures (e.g. `paper --video` where no
OpenGL context can be made, reported before any run) and internal errors (a bug: the
traceback is printed); 130 interrupted (Ctrl-C, also while the modules load); 143 terminated
(SIGTERM, which takes Ctrl-C's path: the results written before are kept, temporary files
removed); 141 the reader of the output went away (``hurex-mj scenarios | head -1``: quiet, as
a Unix tool stopped by SIGPIPE). A new
subcommand is a module with a ``Command`` registered in :data:`COMMANDS`.
"""

from __future__ import annotations

import argparse
import sys
import time
import traceback
import warnings
from typing import Sequence

from hurex_mj import __version__
from hurex_mj.cli import bench, demo, drive, identify, info, paper, results, run, serve, soak, video, wire
from hurex_mj.cli import sweep as sweep_cli
from hurex_mj.cli.common import (
    AS_EXCEPTIONS,
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_IMPOSSIBLE,
    EXIT_INTERRUPTED,
    EXIT_TERMINATED,
    PROG,
    Command,
    CommandFailed,
    Parser,
    Terminated,
    one_line,
    quiet_broken_pipe,
    reader_gone,
    signal_handlers,
)
from hurex_mj.core.fields import InputError
from hurex_mj.plant.twin import PhysicallyImpossibleState
from hurex_mj.sim.runner import RunFailed

COMMANDS: dict[str, Command] = {
    "run": run.COMMAND,
    "paper": paper.COMMAND,
    "scenarios": info.SCENARIOS,
    "params": info.PARAMS,
    "schema": info.SCHEMA,
    "demo": demo.COMMAND,
    "bench": bench.COMMAND,
    "bench-bridge": bench.BRIDGE,
    "soak": soak.COMMAND,
    "video": video.COMMAND,
    "identify": identify.COMMAND,
    "sweep": sweep_cli.COMMAND,
    "sweep-schema": sweep_cli.SCHEMA,
    "serve": serve.COMMAND,
    "drive": drive.COMMAND,
    "wire": wire.COMMAND,
    "results": results.COMMAND,
}


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog=PROG, description="MuJoCo digital twin of the HuREx knee exoskeleton.")
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)
    for name, command in COMMANDS.items():
        command.add_arguments(sub.add_parser(name, help=command.help, description=command.help))
    return parser


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning (e.g. a video fallback) as one line on stderr."""
    print(f"{PROG}: warning: {message}", file=sys.stderr)


def run_command(argv: Sequence[str]) -> int:
    """Parse `argv` and run its subcommand; returns the exit status.

    Ctrl-C and SIGTERM raise (KeyboardInterrupt, :class:`~hurex_mj.cli.common.Terminated`)
    so that every command leaves its files as an interruption does; a reader of the output
    that went away (``| head``) ends the command quietly, as a Unix tool stopped by SIGPIPE.
    """
    with signal_handlers(AS_EXCEPTIONS):
        try:
            status = _dispatch(list(argv))
            sys.stdout.flush()  # here, not at exit: a reader gone away is reported below, not ignored
        except BrokenPipeError:
            if not reader_gone():  # a socket's or a child's pipe: a defect, with its traceback
                return _internal_error()
            return quiet_broken_pipe()
        except Terminated:
            print(f"{PROG}: terminated (SIGTERM); the results written before are kept", file=sys.stderr)
            return EXIT_TERMINATED
        except KeyboardInterrupt:
            print(f"{PROG}: interrupted; the results written before are kept", file=sys.stderr)
            return EXIT_INTERRUPTED
    return status


def _dispatch(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    args.argv = argv
    tic = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warning
            status = COMMANDS[args.command].handler(args)
    except PhysicallyImpossibleState as exc:
        print(f"{PROG}: physically impossible state: {exc}", file=sys.stderr)
        return EXIT_IMPOSSIBLE
    except RunFailed as exc:  # a run without the supervisor whose controller failed: a failed run
        print(f"{PROG}: run failed: {one_line(exc)}", file=sys.stderr)
        return EXIT_IMPOSSIBLE
    except InputError as exc:  # the user's input (a bad value, a missing file): one line
        print(f"{PROG}: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except CommandFailed as exc:
        print(f"{PROG}: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_FAILED
    except BrokenPipeError:
        raise  # the output's reader went away (or a defect): decided in run_command
    except Exception:  # a defect of hurex-mj, not of the input: say so, with the traceback
        return _internal_error()
    if args.command in ("run", "paper", "sweep"):
        print(f"{PROG} {args.command}: {time.perf_counter() - tic:.1f} s", file=sys.stderr)
    return status


def _internal_error() -> int:
    exc = sys.exc_info()[1]
    traceback.print_exc(file=sys.stderr)
    print(f"{PROG}: internal error ({type(exc).__name__}: {one_line(exc)}); this is a bug, please report it "
          "with the traceback above", file=sys.stderr)
    return EXIT_FAILED
