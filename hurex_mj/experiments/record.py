"""A finished run's record, assembled once: the fields of a paper run's metrics.json and of a sweep run's file.

:func:`run_record` is the whole record (labels, every metric, the valve size, the
supervisor's events); :func:`table_metrics` is its part that the sweep's table has as
columns (the record without its labels and the list of events, which the sweep keeps
beside it).
"""

from __future__ import annotations

from typing import Any

from hurex_mj.analysis.metrics import compute_metrics, event_metrics

#: The record's fields that name the run rather than measure it, and its list of events.
NOT_IN_TABLE = ("scenario", "controller", "set", "events")


def run_record(log: Any, scenario: Any, controller: str, set_name: str | None = None) -> dict[str, Any]:
    """`scenario` (a loaded Scenario) x `controller`'s record from its RunLog: ``scenario``,
    ``controller``, ``set`` (default: the scenario's own), every metric of
    :func:`~hurex_mj.analysis.metrics.compute_metrics`, ``valve_area_max_m2`` and the
    supervisor's events (:func:`~hurex_mj.analysis.metrics.event_metrics`)."""
    plant = scenario.plant
    return {"scenario": scenario.name, "controller": controller, "set": set_name or scenario.set_name,
            **compute_metrics(log, plant.supply_pressure_bar),
            "valve_area_max_m2": float(plant.valve_area_max),
            **event_metrics(log)}


def table_metrics(record: dict[str, Any]) -> dict[str, Any]:
    """The measured fields of `record` (:data:`NOT_IN_TABLE` left out), in the record's order."""
    return {k: v for k, v in record.items() if k not in NOT_IN_TABLE}


__all__ = ["NOT_IN_TABLE", "run_record", "table_metrics"]
