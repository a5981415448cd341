"""TOML text from a mapping of plain values: what a written-out scenario file needs (no TOML writer in the stdlib).

Handles tables (dicts, written as ``[a.b]`` headers), arrays of tables (lists of dicts,
``[[a]]``), and strings, booleans, integers, floats (``repr``: read back bit-identical,
``inf`` and ``nan`` as TOML spells them) and lists of those. Keys that are not bare TOML
keys are quoted.
"""

from __future__ import annotations

import json
import math
import re
from typing import Any, Mapping

_BARE = re.compile(r"[A-Za-z0-9_-]+")


def _key(name: str) -> str:
    return name if _BARE.fullmatch(name) else json.dumps(name)


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a JSON string is a TOML basic string
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} {value!r} as a TOML value")


def _is_table_array(value: Any) -> bool:
    return isinstance(value, (list, tuple)) and bool(value) and all(isinstance(v, dict) for v in value)


def _table(lines: list[str], path: tuple[str, ...], table: Mapping[str, Any]) -> None:
    for name, value in table.items():
        if not isinstance(value, dict) and not _is_table_array(value):
            lines.append(f"{_key(name)} = {_value(value)}")
    for name, value in table.items():
        inner = path + (name,)
        header = ".".join(_key(p) for p in inner)
        if isinstance(value, dict):
            lines += ["", f"[{header}]"]
            _table(lines, inner, value)
        elif _is_table_array(value):
            for entry in value:
                lines += ["", f"[[{header}]]"]
                _table(lines, inner, entry)


def dumps(data: Mapping[str, Any], header: str = "") -> str:
    """`data` as TOML text, after `header` (comment lines, each starting with '#')."""
    lines = [line for line in header.splitlines()]
    _table(lines, (), data)
    return "\n".join(lines).strip("\n") + "\n"


__all__ = ["dumps"]
