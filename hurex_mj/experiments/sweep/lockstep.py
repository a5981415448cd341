"""The sweep's group runner on the lockstep batch: a group of runs stepped together in one process.

:func:`run_lockstep_group` is a :data:`~hurex_mj.experiments.sweep.task.GroupRunner`:
it builds every task's twin, controller and reference, runs those that can share a batch
(native backend, compiled hip and loads, the same controller period) through
:func:`hurex_mj.sim.lockstep.run_lockstep`, and the others one by one
(:func:`~hurex_mj.experiments.sweep.task.run_task`). Each run gives the metrics it
gives alone (the batch is bit-identical per run). ``wall_s`` of a batched run is the
group's wall time shared equally among its runs.
"""

from __future__ import annotations

import time
from typing import Any, Sequence

from hurex_mj.experiments.sweep.task import Task, failure, run_metrics, run_task
from hurex_mj.plant.twin import PhysicallyImpossibleState
from hurex_mj.sim.build import build
from hurex_mj.sim.lockstep import LoopSpec, run_lockstep

#: Runs per lockstep group: enough to amortise the per-tick Python overhead, few enough
#: that an interrupted sweep loses little (each group's outcomes are written as it ends).
GROUP_SIZE = 16


def _batchable(setup: Any) -> bool:
    callbacks = setup.twin._callbacks
    return setup.twin.backend == "native" and bool(getattr(callbacks, "native_control", False))


def run_lockstep_group(tasks: Sequence[Task], threads: int = 1) -> list[dict[str, Any]]:
    """One outcome per task, in order (the keys of :func:`run_task`)."""
    tic = time.perf_counter()
    outcomes: list[dict[str, Any] | None] = [None] * len(tasks)
    batched: list[tuple[int, Any]] = []
    for k, task in enumerate(tasks):
        try:
            setup = build(task.scenario, task.controller)
        except Exception as exc:  # recorded with the case; the sweep goes on
            outcomes[k] = {"case": task.case_id, "controller": task.controller, "hash": task.identity,
                           "status": "failed", "error": failure(exc), "wall_s": 0.0}
            continue
        if _batchable(setup) and (not batched or
                                  setup.controller.sample_time == batched[0][1].controller.sample_time):
            batched.append((k, setup))
        else:
            outcomes[k] = run_task(task)
    if batched:
        specs = [LoopSpec.of(s) for _, s in batched]
        logs = run_lockstep(specs, threads=threads, errors="return")
        share = (time.perf_counter() - tic) / len(batched)
        for (k, setup), log in zip(batched, logs):
            task = tasks[k]
            outcome: dict[str, Any] = {"case": task.case_id, "controller": task.controller, "hash": task.identity,
                                       "wall_s": share}
            if isinstance(log, Exception):
                if isinstance(log, PhysicallyImpossibleState):
                    log = log.during(task.scenario.name, task.controller, setup.twin.time)
                outcome.update(status="failed", error=failure(log))
            else:
                outcome.update(status="ok", **run_metrics(log, task.scenario, task.controller))
            outcomes[k] = outcome
    return outcomes  # type: ignore[return-value]
