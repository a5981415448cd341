"""The one progress bar of the command line: a ``progress(fraction)`` callback drawn by tqdm on a terminal."""

from __future__ import annotations

import sys
from typing import Callable

from tqdm import tqdm

ProgressCallback = Callable[[float], None]


def progress_bar(label: str, stream=None) -> ProgressCallback | None:
    """A callback taking the fraction done (0-1) that draws a tqdm bar on `stream` (default
    stderr), or None when `stream` is not a terminal (logs and pipes get no bar). The bar
    closes itself at 1.0."""
    stream = sys.stderr if stream is None else stream
    if not stream.isatty():
        return None
    bar = tqdm(total=1000, desc=label, file=stream, leave=False, bar_format="{desc} {percentage:5.1f} % |{bar}| {elapsed} elapsed, {remaining} left")

    def show(fraction: float) -> None:
        bar.n = min(1000, max(0, int(round(1000 * fraction))))
        bar.refresh()
        if fraction >= 1.0:
            bar.close()
    return show
