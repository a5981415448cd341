"""The "did you mean" hint for a mistyped name: the closest of the allowed names."""

from __future__ import annotations

import difflib
from collections.abc import Sequence


def closest(word: str, names: Sequence[str], n: int = 3) -> list[str]:
    """Up to `n` names of `names` that read most like `word` (difflib's ratio, its default
    cut-off 0.6), best first."""
    return difflib.get_close_matches(str(word), list(names), n=n)


def did_you_mean(word: str, names: Sequence[str], n: int = 1) -> str:
    """`` (did you mean 'x'?)`` or `` (did you mean 'x', 'y'?)``; empty when nothing is close."""
    close = closest(word, names, n)
    return f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ""
