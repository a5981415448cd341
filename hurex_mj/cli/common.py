"""What every subcommand shares: exit statuses, signals, the one-line error, argument types from declared fields."""

from __future__ import annotations

import argparse
import contextlib
import multiprocessing
import os
import select
import signal
import sys
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

from hurex_mj.core.fields import Field, FieldError, Spec

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_IMPOSSIBLE = 0, 1, 2, 3
#: 128 + SIGINT, as a shell reports a command stopped by Ctrl-C.
EXIT_INTERRUPTED = 130
#: 128 + SIGTERM, as a shell reports a command stopped by ``kill``.
EXIT_TERMINATED = 143
#: 128 + SIGPIPE, as a shell reports a writer whose reader went away (``hurex-mj scenarios | head -1``).
EXIT_BROKEN_PIPE = 141
PROG = "hurex-mj"


class CommandFailed(RuntimeError):
    """A handler's failure reported as one line, exit status 1 (e.g. no OpenGL for --video)."""


@dataclass(frozen=True)
class Command:
    """A subcommand: help line, argument builder, handler(args) -> exit status."""

    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    handler: Callable[[argparse.Namespace], int]


class Parser(argparse.ArgumentParser):
    """argparse, with a usage error as one line (the usage is in --help) and exit 2."""

    def error(self, message: str):  # noqa: D401 - argparse's hook
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see --help)\n")


class Terminated(KeyboardInterrupt):
    """SIGTERM (``kill PID``) as an interruption: a KeyboardInterrupt, so it takes Ctrl-C's
    path everywhere (every ``except KeyboardInterrupt`` and ``finally`` cleans up as for
    Ctrl-C: partial files kept or removed, workers stopped), and exit status 143."""


def _raise_terminated(signum: int, frame: Any) -> None:
    """SIGTERM reaches this process only, where Ctrl-C reaches the whole foreground process
    group: the worker processes (``--workers``) get it as their Ctrl-C, so they stop their
    runs as they would for one, and this process does not wait for runs nobody will read."""
    for child in multiprocessing.active_children():
        with contextlib.suppress(OSError):
            os.kill(child.pid, signal.SIGINT)
    raise Terminated()


def _quit_at_once(signum: int, frame: Any) -> None:
    """Ctrl-C or SIGTERM while the command's modules load: nothing is written yet, so the
    process ends here, one line. Raising instead would surface inside whatever C call the
    import is in (e.g. ``ctypes.ArgumentError: argument 2: KeyboardInterrupt``)."""
    what, status = (("interrupted", EXIT_INTERRUPTED) if signum == signal.SIGINT
                    else ("terminated", EXIT_TERMINATED))
    os.write(2, f"{PROG}: {what} while starting; nothing was written\n".encode())
    os._exit(status)


#: Ctrl-C and SIGTERM while a command runs: exceptions, so the command cleans up on its way out.
AS_EXCEPTIONS = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: _raise_terminated}
#: Ctrl-C and SIGTERM while the command's modules load: the process ends at once.
AT_ONCE = {signal.SIGINT: _quit_at_once, signal.SIGTERM: _quit_at_once}


@contextlib.contextmanager
def signal_handlers(handlers: dict[int, Callable]) -> Iterator[None]:
    """Install `handlers` for the block and restore the previous ones after it. A signal
    the process was started ignoring (``nohup``, a background job's SIGINT) stays ignored;
    outside the main thread (where Python cannot set handlers) nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    try:
        for number, handler in handlers.items():
            if signal.getsignal(number) is not signal.SIG_IGN:
                previous[number] = signal.signal(number, handler)
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)


def reader_gone() -> bool:
    """Whether standard output (or error) is a pipe whose reader has gone (``| head``): the
    pipe reports an error to poll(2) (where there is no poll, a flush of what is left fails)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            if hasattr(select, "poll"):
                poller = select.poll()
                poller.register(stream.fileno(), select.POLLOUT)
                if any(events & select.POLLERR for _, events in poller.poll(0)):
                    return True
            else:
                stream.flush()
        except BrokenPipeError:
            return True
        except (OSError, ValueError, AttributeError):  # closed or replaced (no file descriptor): not a pipe
            continue
    return False


def quiet_broken_pipe() -> int:
    """After the reader of the output went away: point standard output and error at
    /dev/null (the Python documentation's recipe for SIGPIPE, so the interpreter's final
    flush raises nothing) and return the exit status of a writer stopped by SIGPIPE."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError, AttributeError):
            os.dup2(devnull, stream.fileno())
    os.close(devnull)
    return EXIT_BROKEN_PIPE


def output_path(text: str) -> Path:
    """An argparse ``type=`` for an output location: any path but an empty one (which
    would silently mean the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path; give a folder or file name")
    return Path(text)


def one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def field_type(spec: Spec, what: str = "a number") -> Callable[[str], Any]:
    """An argparse ``type=`` that parses a flag's text and checks it with the flag's
    declaration: bad input is argparse's usage error (exit 2) naming the allowed range."""
    def parse(text: str) -> Any:
        value: Any = text
        if isinstance(spec, Field):
            try:
                value = int(text) if spec.integer else float(text)
            except ValueError:
                raise argparse.ArgumentTypeError(f"{text!r} is not {what}") from None
        try:
            return spec.check("value", value)
        except FieldError as exc:
            if isinstance(spec, Field):
                raise argparse.ArgumentTypeError(f"{text} is outside the allowed range {exc.allowed}") from None
            raise argparse.ArgumentTypeError(f"{text!r} is not allowed: {exc.allowed}") from None
    parse.__name__ = what
    return parse


__all__ = ["Parser", "output_path", "EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT", "EXIT_IMPOSSIBLE", "EXIT_INTERRUPTED",
           "EXIT_TERMINATED", "EXIT_BROKEN_PIPE", "PROG", "CommandFailed", "Command", "Terminated", "AS_EXCEPTIONS",
           "AT_ONCE", "signal_handlers", "reader_gone", "quiet_broken_pipe", "one_line", "field_type"]
