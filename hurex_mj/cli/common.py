"""What every subcommand shares: exit statuses, the one-line error, and argument types from declared fields."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from hurex_mj.core.fields import Field, FieldError, Spec

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_IMPOSSIBLE = 0, 1, 2, 3
#: 128 + SIGINT, as a shell reports a command stopped by Ctrl-C.
EXIT_INTERRUPTED = 130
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


__all__ = ["Parser", "output_path", "EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT", "EXIT_IMPOSSIBLE", "EXIT_INTERRUPTED", "PROG", "CommandFailed", "Command",
           "one_line", "field_type"]
