"""Many closed-loop runs in lockstep: each tick the N controllers run in Python, the N twins step together.

:func:`run_lockstep` gives, for every (twin, controller, reference), the RunLog that
:func:`hurex_mj.sim.runner.run` gives for it alone, bit for bit (each twin keeps its own
state; only the physics calls are batched). With two or more threads the twins are split
into two groups that alternate: while one group's physics runs on the worker threads
(spinning in compiled code, never taking the GIL: :class:`hurex_mj.plant.twin_batch.Background`),
this thread runs the other group's sensors, controllers and logs, so the Python work and
the physics overlap.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from hurex_mj.core.fields import InputError
from hurex_mj.plant.twin_batch import TwinBatch
from hurex_mj.sim.runlog import RunLog
from hurex_mj.sim.runner import ClosedLoop


@dataclass(frozen=True)
class LoopSpec:
    """One run of a lockstep batch: the objects of :func:`hurex_mj.sim.runner.run`."""

    twin: Any
    controller: Any
    reference: Any
    duration: float
    initial_mean_force: float | None = None
    supervisor: Any = None
    faults: Any = None

    @classmethod
    def of(cls, setup: Any) -> "LoopSpec":
        """The run of a built scenario (a :class:`hurex_mj.sim.build.Setup`), its supervisor and faults included."""
        return cls(setup.twin, setup.controller, setup.reference, setup.duration, setup.initial_mean_force,
                   setup.supervisor, setup.faults)


def run_lockstep(runs: Sequence[LoopSpec], threads: int = 1, progress: Callable[[float], None] | None = None,
                 errors: str = "raise") -> list[RunLog | Exception]:
    """Run every closed loop of `runs` together; returns their RunLogs in order.

    All runs must share the controller period; they may last different times (a finished
    run stops stepping). A run that raises (e.g. PhysicallyImpossibleState) stops; with
    ``errors="raise"`` its exception is raised once the others have finished, with
    ``errors="return"`` it takes the run's place in the result. Either way it carries the
    run's index as ``batch_index``.
    """
    if errors not in ("raise", "return"):
        raise InputError(f"errors = {errors!r} must be 'raise' or 'return'")
    if not runs:
        return []
    periods = {spec.controller.sample_time for spec in runs}
    if len(periods) != 1:
        raise InputError(f"the runs of a lockstep batch must share one controller period, got {sorted(periods)} s")
    period = periods.pop()
    loops = [ClosedLoop(s.twin, s.controller, s.reference, s.duration, initial_mean_force=s.initial_mean_force,
                        supervisor=s.supervisor, faults=s.faults) for s in runs]
    failures: dict[int, Exception] = {}
    with TwinBatch([s.twin for s in runs], threads) as batch, batch.callbacks():
        everyone = np.arange(len(loops))
        total, tick = max(loop.n_ticks for loop in loops), 0

        def post(rows: np.ndarray) -> np.ndarray:
            """The Python half of a tick for `rows`, whose physics is done: the next rows to step."""
            return _decide(loops, rows, batch, period, failures, after_step=True)

        if threads == 1 or len(loops) < 2:
            pending = _decide(loops, everyone, batch, period, failures)
            while len(pending):
                batch.advance_parallel(pending)
                pending = post(pending)
                tick += 1
                _report(progress, tick, total)
        else:
            first, second = np.array_split(everyone, 2)
            later = _decide(loops, second, batch, period, failures)
            batch.advance_parallel(later)  # the second group starts one half-tick ahead
            sooner = _decide(loops, first, batch, period, failures)
            with contextlib.ExitStack() as stack:
                workers = [stack.enter_context(batch.background()) for _ in range(threads - 1)]
                while len(sooner) or len(later):
                    _start(workers, sooner)  # one group's physics on the workers ...
                    later = post(later)  # ... while this thread runs the other group's Python
                    _wait(workers)
                    _start(workers, later)
                    sooner = post(sooner)
                    _wait(workers)
                    tick += 1
                    _report(progress, tick, total)
    if progress is not None:
        progress(1.0)
    if failures and errors == "raise":
        raise failures[min(failures)]
    return [failures[k] if k in failures else loop.run_log() for k, loop in enumerate(loops)]


def _start(workers: list, rows: np.ndarray) -> None:
    for worker, part in zip(workers, np.array_split(rows, len(workers))):
        worker.start(part)


def _wait(workers: list) -> None:
    for worker in workers:
        worker.wait()


def _report(progress: Callable[[float], None] | None, tick: int, total: int) -> None:
    if progress is not None and tick % max(1, total // 100) == 0:
        progress(min(1.0, tick / total))


def _decide(loops: list[ClosedLoop], rows: np.ndarray, batch: TwinBatch, period: float,
            failures: dict[int, Exception], after_step: bool = False) -> np.ndarray:
    """For each run of `rows` (after its step when `after_step`: checks and sensors), log a
    tick and begin its next step; returns the rows that step next. A run that raises is
    recorded in `failures` and leaves the batch."""
    stepping = []
    batch.check_installed()
    for row in rows.tolist():
        loop = loops[row]
        try:
            if after_step:
                batch.finish_one(row, period)
                loop.observe()
            pair = loop.decide()
            if pair is not None:
                batch.begin_one(row, pair, period)
                stepping.append(row)
        except Exception as exc:  # noqa: BLE001 - any error ends this run only; the caller decides
            exc.batch_index = row
            failures[row] = exc
    return np.array(stepping, dtype=np.int64)
