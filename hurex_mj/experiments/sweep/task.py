"""One run of a sweep (a :class:`Task`) and its outcome, the unit every backend and group runner hands back.

A run that raises (a physically impossible state, or any exception) is an outcome with
status ``failed`` and its error, never an exception of the sweep. The run's record is
:func:`hurex_mj.experiments.record.run_record`: its measured fields are the outcome's
``metrics`` (the sweep table's columns), its events the outcome's ``events``.
"""

from __future__ import annotations

import time
import traceback
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from hurex_mj.experiments.record import run_record, table_metrics
from hurex_mj.plant.twin import PhysicallyImpossibleState
from hurex_mj.sim.build import run_scenario
from hurex_mj.sim.scenario import Scenario


@dataclass(frozen=True)
class Task:
    """One run: case id, controller, the checked scenario and the run's identity hash."""

    case_id: str
    controller: str
    scenario: Scenario
    identity: str


def run_metrics(log: Any, scenario: Scenario, controller: str) -> dict[str, Any]:
    """A finished run's outcome fields from its record (:func:`run_record`): ``metrics``
    (every measured field: table columns) and ``events`` (the supervisor's events, kept
    in the run's file)."""
    record = run_record(log, scenario, controller)
    return {"metrics": table_metrics(record), "events": record["events"]}


def failure(exc: BaseException) -> dict[str, Any]:
    """The outcome's ``error`` for a run that raised `exc`."""
    return {"type": type(exc).__name__, "message": str(exc),
            "physically_impossible": isinstance(exc, PhysicallyImpossibleState),
            "traceback": "".join(traceback.format_exception(exc))}


def run_task(task: Task) -> dict[str, Any]:
    """Run one task; never raises for the run's own failure. Returns {"case", "controller",
    "hash", "status": "ok" | "failed", "wall_s", and "metrics" and "events"
    (:func:`run_metrics`) or "error" ({"type", "message", "physically_impossible", "traceback"})}."""
    tic = time.perf_counter()
    outcome: dict[str, Any] = {"case": task.case_id, "controller": task.controller, "hash": task.identity}
    try:
        log = run_scenario(task.scenario, task.controller)
        outcome.update(status="ok", **run_metrics(log, task.scenario, task.controller))
    except Exception as exc:  # recorded with the case; the sweep goes on
        outcome.update(status="failed", error=failure(exc))
    outcome["wall_s"] = time.perf_counter() - tic
    return outcome


#: A group runner: one outcome per task, in order (:func:`run_group`, or the lockstep batch).
GroupRunner = Callable[[Sequence[Task]], list[dict[str, Any]]]


def run_group(tasks: Sequence[Task]) -> list[dict[str, Any]]:
    """Run a group of tasks one after the other: one outcome per task, in order. A lockstep
    batch replaces this with N twins stepped together (:mod:`hurex_mj.experiments.sweep.lockstep`)."""
    return [run_task(task) for task in tasks]


__all__ = ["Task", "GroupRunner", "run_metrics", "failure", "run_task", "run_group"]
