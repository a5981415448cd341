"""Atomic file writes: a result is either complete on disk or absent, never half written."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any, Callable


def file_mode() -> int:
    """The permissions of a newly created file under the process umask (mkstemp makes its
    temporary files 0600; the renamed results get these, like files opened normally)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write(path: Path | str, write: Callable[[Path], Any]) -> Path:
    """Call ``write(tmp)`` on a temporary path in `path`'s folder, then rename it to `path`.

    The temporary name starts with ``.tmp-`` and ends with `path`'s name, so writers that
    add or expect a suffix (``numpy.savez``, matplotlib's format from the extension) keep it.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=".tmp-", suffix=f"-{path.name}", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        os.chmod(tmp, file_mode())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_text(path: Path | str, text: str) -> Path:
    """Write `text` (UTF-8) to `path` atomically."""
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_json(path: Path | str, value: Any) -> Path:
    """Write `value` as indented JSON (no NaN or infinity) to `path` atomically."""
    return write_text(path, json.dumps(value, indent=2, allow_nan=False) + "\n")
