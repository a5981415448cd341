"""Run records (metrics dicts) keyed by run, and the controllers' display names."""

from __future__ import annotations

from typing import Any, Iterable

RunKey = tuple[str, str]

_CONTROLLER_LABELS = {"pid": "PID", "ff_pid": "FF+PID"}


def index_runs(records: Iterable[dict[str, Any]]) -> dict[RunKey, dict[str, Any]]:
    """(scenario, controller) -> record; a later record of the same run wins."""
    return {(r["scenario"], r["controller"]): r for r in records}


def controller_label(name: str) -> str:
    """Display name of a controller ("FF+PID" for ff_pid, else the name)."""
    return _CONTROLLER_LABELS.get(name, name)
