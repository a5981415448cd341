"""Atomic file writes: a result is either complete on disk or absent, never half written."""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any, Callable

from hurex_mj.core.fields import InputError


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


def json_safe(value: Any) -> Any:
    """`value` with every non-finite float (NaN, +-inf) as None, at any depth of dicts,
    lists and tuples (tuples become lists, as JSON writes them): strict JSON has no NaN,
    and a metric with nothing to measure (no phase lag, no event, the reading that
    tripped the supervisor) is NaN."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def write_json(path: Path | str, value: Any) -> Path:
    """Write `value` as indented, strict JSON to `path` atomically; every non-finite float
    is written as null (:func:`json_safe`)."""
    return write_text(path, json.dumps(json_safe(value), indent=2, allow_nan=False) + "\n")


# ---- whole results: a folder or a file is the old one or the complete new one ----

PARTIAL = ".partial"


def refuse_links(root: Path | str, path: Path | str) -> Path:
    """`path`, a place inside the output folder `root`, checked to pass through no symbolic
    link below `root` (`root` itself may be one: the user chose it); an InputError naming
    the link otherwise. A result replaces and deletes what is under its folder: through a
    link those would be another folder's files."""
    root, path = Path(root), Path(path)
    current = root
    for part in path.relative_to(root).parts:
        current = current / part
        if current.is_symlink():
            raise InputError(f"{current} is a symbolic link (to {os.readlink(current)}) inside the output folder "
                             f"{root}: hurex-mj does not write through links there (it would replace or delete "
                             "files elsewhere); remove the link, or choose another --out")
        if not current.exists():  # nothing deeper exists yet: hurex-mj makes it, as real folders
            break
    return path


def _refuse_link(path: Path) -> None:
    if path.is_symlink():
        raise InputError(f"{path} is a symbolic link (to {os.readlink(path)}): hurex-mj does not write a result "
                         "through a link (it would replace or delete files elsewhere); remove the link")


def staging_folder(final: Path) -> Path:
    """An empty folder ``<final>.partial`` beside `final`, for a result being written; a
    leftover of an interrupted earlier attempt is removed first. `final` or its staging
    name being a symbolic link is an InputError naming it (the result is written through
    no link: :func:`refuse_links`)."""
    staging = final.with_name(final.name + PARTIAL)
    _refuse_link(final)
    _refuse_link(staging)
    if staging.exists():
        shutil.rmtree(staging)
    staging.mkdir(parents=True)
    return staging


def replace_folder(staging: Path, final: Path) -> Path:
    """Put the complete `staging` folder in `final`'s place; the old `final` is removed only
    once the new one is in place (two renames: a crash between them leaves the old folder
    as ``.<final>.old-<pid>``, never a mix)."""
    old = None
    if final.exists():
        old = final.with_name(f".{final.name}.old-{os.getpid()}")
        if old.exists():
            shutil.rmtree(old)
        os.replace(final, old)
    os.replace(staging, final)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return final


def partial_name(final: Path) -> Path:
    """Where the partial output of an unfinished `final` file is kept: ``<stem>_partial<ext>``."""
    return final.with_name(f"{final.stem}_partial{final.suffix}")


def writable_folder(path: Path | str, what: str) -> Path:
    """`path` as an output folder that exists (made if needed) and can be written; an
    InputError naming `what` otherwise. Checked before any simulation runs."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{what} = {path} is a file; it must be a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".tmp-probe-", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"{what} = {path} cannot be written: {exc.strerror or exc}") from None
    return path


def writable_file(path: Path | str, what: str) -> Path:
    """`path` as an output file whose folder can be written and that is not a folder."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{what} = {path} is a folder; it must be a file name")
    writable_folder(path.parent if str(path.parent) else Path("."), f"the folder of {what}")
    return path
