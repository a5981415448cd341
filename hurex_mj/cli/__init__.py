"""Layer 9, cli: the ``hurex-mj`` command line, one argparse tree for every subcommand (:mod:`hurex_mj.cli.app`)."""

from __future__ import annotations

import importlib.util
import os
import sys
from typing import Sequence

from hurex_mj.cli.common import (
    AT_ONCE,
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_IMPOSSIBLE,
    EXIT_INTERRUPTED,
    EXIT_OK,
    signal_handlers,
)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``hurex-mj``; returns the exit status."""
    # Headless rendering: MuJoCo picks its OpenGL backend when it is first imported, so
    # the variable is set here, the one place, before the command tree imports MuJoCo.
    os.environ.setdefault("MUJOCO_GL", "egl")
    if importlib.util.find_spec("hurex_mj.controllers") is None:  # a source checkout that is not installed
        print("hurex-mj: error: hurex_mj.controllers is not found: this hurex_mj is a source checkout that is not "
              "installed; install it (`pip install -e .`, or `make install`), or run from another folder",
              file=sys.stderr)
        return EXIT_FAILED
    with signal_handlers(AT_ONCE):  # Ctrl-C while MuJoCo, numba, ... load: one line, exit 130, at once
        from hurex_mj.cli.app import run_command  # deferred until MUJOCO_GL is set (see above)

    return run_command(sys.argv[1:] if argv is None else argv)


__all__ = ["main", "EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT", "EXIT_IMPOSSIBLE", "EXIT_INTERRUPTED"]
