"""Layer 8, cli: the ``hurex-mj`` command line, one argparse tree for every subcommand."""

from hurex_mj.cli.commands import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_IMPOSSIBLE, EXIT_OK, main

__all__ = ["main", "EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT", "EXIT_IMPOSSIBLE"]
