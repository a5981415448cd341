"""``python -m hurex_mj``: the ``hurex-mj`` command line (see :mod:`hurex_mj.cli.app`)."""

from __future__ import annotations

import sys

from hurex_mj.cli import main

if __name__ == "__main__":
    sys.exit(main())
