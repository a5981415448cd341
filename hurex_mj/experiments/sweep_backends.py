"""Sweep backends: where the runs of a sweep execute (this machine's cores, or a Ray cluster), behind one interface.

A backend takes the sweep's :class:`Task` s and yields one outcome dict per task as the
tasks finish, in any order (:meth:`Backend.run`). The unit of work a backend sends to a
worker is a *group* of tasks, run by :func:`run_group`; the process pool and Ray send
groups of one. **The seam for a lockstep batch** (N twins stepped together): a backend
whose groups are N tasks and whose group runner steps them at once, returning one outcome
per task as :func:`run_group` does (see :func:`run_task` for the outcome's keys); register
it in :data:`BACKENDS`.

Every run builds its own twin in the worker (the twin's MuJoCo callbacks are
process-global; each worker installs them after compiling, as the twin does). A run that
raises (a physically impossible state, or any exception) is an outcome with status
``failed`` and its error, never an exception of the sweep. A worker process that dies
(killed, crashed) makes the local backend raise :class:`WorkerDied` after the outcomes
already received: the sweep stops and a rerun runs what is left. Ray retries a task whose
worker died (Ray's own `max_retries`); a task still lost is reported the same way.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import tempfile
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Protocol, Sequence

import hurex_mj
from hurex_mj.analysis.metrics import compute_metrics, event_metrics
from hurex_mj.plant.twin import PhysicallyImpossibleState
from hurex_mj.sim.build import run_scenario
from hurex_mj.sim.scenario import Scenario

#: Groups kept in flight per worker (enough to keep a worker busy while results travel back).
IN_FLIGHT_PER_WORKER = 2


@dataclass(frozen=True)
class Task:
    """One run: case id, controller, the checked scenario and the run's identity hash."""

    case_id: str
    controller: str
    scenario: Scenario
    identity: str


class WorkerDied(RuntimeError):
    """A worker process died mid-run (killed, out of memory, crashed): its runs are lost,
    the finished ones are kept; a rerun of the same command runs the rest."""


class MissingExtra(RuntimeError):
    """An optional dependency of the chosen output or backend is not installed."""


def run_metrics(log: Any, scenario: Scenario) -> dict[str, Any]:
    """A finished run's record fields: ``metrics`` (:func:`compute_metrics`, the valve area
    and the supervisor's event count, first event time and cause: table columns) and
    ``events`` (the supervisor's events themselves, kept in the run's file)."""
    plant = scenario.plant
    metrics = compute_metrics(log, plant.supply_pressure_bar)
    metrics["valve_area_max_m2"] = float(plant.valve_area_max)
    events = event_metrics(log)
    metrics.update({k: events[k] for k in ("supervised", "event_count", "first_event_s", "first_event_cause")})
    return {"metrics": metrics, "events": events["events"]}


def run_task(task: Task) -> dict[str, Any]:
    """Run one task; never raises for the run's own failure. Returns {"case", "controller",
    "hash", "status": "ok" | "failed", "wall_s", and "metrics" (the run record of
    :func:`hurex_mj.analysis.metrics.compute_metrics`, plus `valve_area_max_m2`) or "error"
    ({"type", "message", "physically_impossible", "traceback"})}."""
    tic = time.perf_counter()
    outcome: dict[str, Any] = {"case": task.case_id, "controller": task.controller, "hash": task.identity}
    try:
        log = run_scenario(task.scenario, task.controller)
        outcome.update(status="ok", **run_metrics(log, task.scenario))
    except Exception as exc:  # recorded with the case; the sweep goes on
        outcome.update(status="failed", error={"type": type(exc).__name__, "message": str(exc),
                                               "physically_impossible": isinstance(exc, PhysicallyImpossibleState),
                                               "traceback": traceback.format_exc()})
    outcome["wall_s"] = time.perf_counter() - tic
    return outcome


GroupRunner = Callable[[Sequence[Task]], list[dict[str, Any]]]


def run_group(tasks: Sequence[Task]) -> list[dict[str, Any]]:
    """Run a group of tasks one after the other: one outcome per task, in order. A lockstep
    batch replaces this with N twins stepped together (module docstring)."""
    return [run_task(task) for task in tasks]


class Backend(Protocol):
    """Runs tasks; yields one outcome per task as they finish."""

    name: str

    def run(self, tasks: Sequence[Task]) -> Iterator[dict[str, Any]]: ...


def _groups(tasks: Sequence[Task], size: int, workers: int = 1) -> list[list[Task]]:
    """Groups of at most `size` tasks, small enough that each of `workers` gets several (results
    arrive, and an interruption loses, a group at a time)."""
    size = max(1, min(size, -(-len(tasks) // (4 * max(1, workers)))))  # four groups per worker at least
    return [list(tasks[k:k + size]) for k in range(0, len(tasks), size)]


@dataclass
class LocalBackend:
    """A process pool over this machine's cores (`workers` processes, spawned: no state of
    the parent is inherited; 1 runs in this process)."""

    workers: int = 1
    group_size: int = 1
    runner: GroupRunner = run_group
    name: str = "local"

    def run(self, tasks: Sequence[Task]) -> Iterator[dict[str, Any]]:
        groups = _groups(tasks, self.group_size, self.workers)
        if self.workers <= 1 or len(groups) <= 1:
            for group in groups:
                yield from self.runner(group)
            return
        pool = ProcessPoolExecutor(max_workers=min(self.workers, len(groups)),
                                   mp_context=multiprocessing.get_context("spawn"))
        pending: set = set()
        queue = iter(groups)
        try:
            while True:
                while len(pending) < IN_FLIGHT_PER_WORKER * self.workers:
                    group = next(queue, None)
                    if group is None:
                        break
                    pending.add(pool.submit(self.runner, group))
                if not pending:
                    return
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    try:
                        outcomes = future.result()
                    except BrokenProcessPool:
                        raise WorkerDied("a worker process died (killed or crashed) while running a case") from None
                    yield from outcomes
        finally:
            pool.shutdown(wait=False, cancel_futures=True)


@dataclass
class RayBackend:
    """Ray tasks on the cluster at `address` (e.g. ``ray://host:10001`` or ``auto``), or on a
    local Ray started for the sweep with `workers` CPUs when no address is given. Each
    worker of the cluster needs hurex-mj installed (the same version)."""

    workers: int = 1
    address: str | None = None
    group_size: int = 1
    runner: GroupRunner = run_group
    name: str = "ray"

    def run(self, tasks: Sequence[Task]) -> Iterator[dict[str, Any]]:
        ray = import_ray()
        started = not ray.is_initialized()
        if started:
            with _outside_a_checkout():
                if self.address:
                    ray.init(address=self.address, log_to_driver=False, logging_level=logging.WARNING)
                else:
                    ray.init(num_cpus=self.workers, include_dashboard=False, log_to_driver=False,
                             logging_level=logging.WARNING)
        remote = ray.remote(num_cpus=1)(self.runner)
        capacity = max(1, int(ray.cluster_resources().get("CPU", self.workers)))
        queue = iter(_groups(tasks, self.group_size, capacity))
        pending: dict[Any, list[Task]] = {}
        try:
            while True:
                while len(pending) < IN_FLIGHT_PER_WORKER * capacity:
                    group = next(queue, None)
                    if group is None:
                        break
                    pending[remote.remote(group)] = group
                if not pending:
                    return
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    pending.pop(ref)
                    try:
                        outcomes = ray.get(ref)
                    except (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError) as exc:
                        raise WorkerDied(f"a Ray worker died while running a case ({type(exc).__name__})") from None
                    yield from outcomes
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)
            if started:
                ray.shutdown()


@contextlib.contextmanager
def _outside_a_checkout() -> Iterator[None]:
    """Ray puts the driver's working folder first on its workers' import path: run from a
    source checkout, its ``hurex_mj/`` folder would shadow the installed package (which maps
    ``controllers/`` and ``scenarios/`` into it). So Ray starts from the temporary folder
    when the working folder holds a ``hurex_mj`` that is not the one imported here."""
    here = Path.cwd()
    package = Path(hurex_mj.__file__).resolve().parent
    if not (here / "hurex_mj").is_dir() or (here / "hurex_mj").resolve() == package:
        yield
        return
    os.chdir(tempfile.gettempdir())
    try:
        yield
    finally:
        os.chdir(here)


def import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise MissingExtra("the ray backend needs Ray: pip install hurex-mj[ray]") from None
    return ray


#: ``local``: this machine's cores, one process per worker, each stepping groups of runs in
#: lockstep; ``processes``: the same pool with one run at a time per worker; ``ray``: groups
#: in lockstep as Ray tasks.
BACKENDS: dict[str, type] = {"local": LocalBackend, "processes": LocalBackend, "ray": RayBackend}


def make_backend(name: str, workers: int, address: str | None = None) -> Backend:
    """The backend `name` (:data:`BACKENDS`) with `workers` processes; `address` is Ray's."""
    from hurex_mj.experiments.sweep_lockstep import GROUP_SIZE, run_lockstep_group  # it imports this module

    if name == "ray":
        import_ray()  # before any case runs: a missing extra is said at once
        return RayBackend(workers=workers, address=address, group_size=GROUP_SIZE, runner=run_lockstep_group)
    if name == "processes":
        return LocalBackend(workers=workers, name="processes")
    return LocalBackend(workers=workers, group_size=GROUP_SIZE, runner=run_lockstep_group)


__all__ = ["Task", "Backend", "LocalBackend", "RayBackend", "BACKENDS", "make_backend", "run_task", "run_group",
           "WorkerDied", "MissingExtra", "GroupRunner", "import_ray"]
