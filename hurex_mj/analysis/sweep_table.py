"""The sweep's result table: one row per case x controller, written as Parquet (pyarrow) and CSV.

Columns, in order: `case`, `controller`, one column per swept axis named by its key
(e.g. `plant.shank_mass_scale`), `status` (`ok` or `failed`), `error_type`, `error`,
`physically_impossible`, every metric of a run record (:func:`hurex_mj.analysis.metrics.compute_metrics`,
plus `valve_area_max_m2`; empty for a failed run), `wall_s` and `hash` (the run's
identity). Both files are written atomically. pyarrow is the optional extra ``sweep``
(:func:`hurex_mj.core.extras.install_hint`).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any, Iterable, Sequence

from hurex_mj.core.extras import install_hint
from hurex_mj.core.files import atomic_write

LEAD = ("case", "controller")
STATUS = ("status", "error_type", "error", "physically_impossible")
TAIL = ("wall_s", "hash")


class MissingPyarrow(RuntimeError):
    """pyarrow, the Parquet writer, is not installed."""


def require_pyarrow() -> Any:
    """The pyarrow module; :class:`MissingPyarrow` naming the extra when it is not installed."""
    try:
        import pyarrow
        import pyarrow.parquet  # noqa: F401 - the writer used below
    except ImportError:
        raise MissingPyarrow(f"the sweep's Parquet table needs pyarrow: {install_hint('sweep')}") from None
    return pyarrow


def rows(records: Iterable[dict[str, Any]], keys: Sequence[str]) -> list[dict[str, Any]]:
    """Table rows from run files (the records of :mod:`hurex_mj.experiments.sweep.run`)."""
    table = []
    for record in records:
        error = record.get("error") or {}
        row = {"case": record["case"], "controller": record["controller"]}
        row.update({k: record["values"].get(k) for k in keys})
        row.update({"status": record["status"], "error_type": error.get("type", ""), "error": error.get("message", ""),
                    "physically_impossible": bool(error.get("physically_impossible", False))})
        for name, value in (record.get("metrics") or {}).items():
            if name not in row:
                row[name] = value
        row.update({"wall_s": record.get("wall_s"), "hash": record.get("hash")})
        table.append(row)
    return table


def columns(table: Sequence[dict[str, Any]]) -> list[str]:
    """Every column, in the module's order (a metric first seen in a later row is appended)."""
    names: list[str] = []
    for row in table:
        for name in row:
            if name not in names and name not in TAIL:
                names.append(name)
    return names + list(TAIL)


def _number(value: Any) -> float | None:
    return None if value is None or (isinstance(value, float) and not math.isfinite(value)) else value


def write_csv(table: Sequence[dict[str, Any]], path: Path) -> Path:
    names = columns(table)

    def write(tmp: Path) -> None:
        with tmp.open("w", newline="", encoding="utf-8") as handle:
            writer = csv.DictWriter(handle, fieldnames=names, extrasaction="ignore")
            writer.writeheader()
            for row in table:
                writer.writerow({k: "" if row.get(k) is None else row.get(k) for k in names})
    return atomic_write(path, write)


def write_parquet(table: Sequence[dict[str, Any]], path: Path) -> Path:
    pa = require_pyarrow()
    import pyarrow.parquet as pq

    names = columns(table)
    arrays = {}
    for name in names:
        values = [_number(row.get(name)) for row in table]
        present = [v for v in values if v is not None]
        if present and all(isinstance(v, bool) for v in present):
            kind = pa.bool_()
        elif present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
            kind = pa.int64()
        elif present and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
            kind, values = pa.float64(), [None if v is None else float(v) for v in values]
        else:
            kind, values = pa.string(), [None if v is None else str(v) for v in values]
        arrays[name] = pa.array(values, type=kind)
    return atomic_write(path, lambda tmp: pq.write_table(pa.table(arrays), tmp))


def write_table(table: Sequence[dict[str, Any]], folder: Path) -> dict[str, Path]:
    """results.parquet and results.csv in `folder`; returns their paths."""
    return {"parquet": write_parquet(table, folder / "results.parquet"), "csv": write_csv(table, folder / "results.csv")}


def read_parquet(path: Path | str) -> list[dict[str, Any]]:
    """The rows of a results.parquet (for tests and notebooks)."""
    require_pyarrow()
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pylist()


__all__ = ["rows", "columns", "write_table", "write_csv", "write_parquet", "read_parquet", "require_pyarrow",
           "MissingPyarrow"]
