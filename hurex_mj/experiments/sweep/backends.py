"""Sweep backends: where the runs of a sweep execute (this machine's cores, or a Ray cluster), behind one interface and one registry.

A backend takes the sweep's :class:`~hurex_mj.experiments.sweep.task.Task` s and yields
one outcome dict per task as the tasks finish, in any order (:meth:`Backend.run`). The
unit of work a backend sends to a worker is a *group* of tasks, run by a group runner
(:func:`~hurex_mj.experiments.sweep.task.run_group` one after the other, or
:func:`~hurex_mj.experiments.sweep.lockstep.run_lockstep_group` stepped together).
**A new backend** is a class with ``name`` and ``run(tasks)`` plus a factory
``(workers, address) -> Backend`` registered in :data:`SWEEP_BACKENDS`: the CLI's choices are
that registry, and :func:`make_backend` builds from it (any other name is an error
naming the registered ones).

Every run builds its own twin in the worker (the twin's MuJoCo callbacks are
process-global; each worker installs them after compiling, as the twin does). The local
backend runs on :mod:`hurex_mj.experiments.worker_pool`: a worker process that dies
(killed, crashed) raises :class:`~hurex_mj.experiments.worker_pool.WorkerDied` after the
outcomes already received: the sweep stops and a rerun runs what is left. Ray retries a
task whose worker died (Ray's own `max_retries`); a task still lost is reported the same way.
"""

from __future__ import annotations

import contextlib
import logging
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Protocol, Sequence

import hurex_mj
from hurex_mj.core.extras import install_hint
from hurex_mj.core.fields import Choice, InputError
from hurex_mj.experiments.sweep.lockstep import GROUP_SIZE, run_lockstep_group
from hurex_mj.experiments.sweep.task import GroupRunner, Task, run_group
from hurex_mj.experiments.worker_pool import IN_FLIGHT_PER_WORKER, WorkerDied, as_finished, check_workers


class MissingExtra(RuntimeError):
    """An optional dependency of the chosen output or backend is not installed."""


class ClusterUnreachable(RuntimeError):
    """The Ray cluster named by ``--address`` cannot be reached (a failed run, not a bug)."""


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
    """This machine's cores: the groups on :func:`hurex_mj.experiments.worker_pool.as_finished`
    (`workers` spawned processes; 1 runs in this process)."""

    workers: int = 1
    group_size: int = 1
    runner: GroupRunner = run_group
    name: str = "local"

    def run(self, tasks: Sequence[Task]) -> Iterator[dict[str, Any]]:
        workers = check_workers(self.workers)
        for outcomes in as_finished(self.runner, _groups(tasks, self.group_size, workers), workers):
            yield from outcomes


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
                    try:
                        ray.init(address=self.address, log_to_driver=False, logging_level=logging.WARNING)
                    except (ConnectionError, TimeoutError, ValueError) as exc:  # no cluster there: not a bug
                        raise ClusterUnreachable(f"no Ray cluster at --address {self.address}: "
                                                 f"{' '.join(str(exc).split())[:300]}") from None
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
        raise MissingExtra(f"the ray backend needs Ray: {install_hint('ray')}") from None
    return ray


#: A backend's factory: (workers, Ray's address or None) -> the backend.
BackendFactory = Callable[[int, "str | None"], Backend]


def _local(workers: int, address: str | None) -> Backend:
    return LocalBackend(workers=workers, group_size=GROUP_SIZE, runner=run_lockstep_group)


def _processes(workers: int, address: str | None) -> Backend:
    return LocalBackend(workers=workers, name="processes")


def _ray(workers: int, address: str | None) -> Backend:
    import_ray()  # before any case runs: a missing extra is said at once
    return RayBackend(workers=workers, address=address, group_size=GROUP_SIZE, runner=run_lockstep_group)


#: Every backend by name: what ``hurex-mj sweep --backend`` offers and what :func:`make_backend` builds.
#: ``local``: this machine's cores, one process per worker, each stepping groups of runs in
#: lockstep; ``processes``: the same pool with one run at a time per worker; ``ray``: groups
#: in lockstep as Ray tasks.
SWEEP_BACKENDS: dict[str, BackendFactory] = {"local": _local, "processes": _processes, "ray": _ray}


def make_backend(name: str, workers: int, address: str | None = None) -> Backend:
    """The backend `name` of :data:`SWEEP_BACKENDS` with `workers` processes; `address` is Ray's.
    A FieldError naming the registered backends for any other name."""
    Choice(tuple(SWEEP_BACKENDS)).check("backend", name)
    if address is not None and name != "ray":
        raise InputError(f"--address {address} is a Ray cluster's address: it needs --backend ray "
                         f"(the {name} backend would ignore it)")
    return SWEEP_BACKENDS[name](check_workers(workers), address)


__all__ = ["Backend", "BackendFactory", "LocalBackend", "RayBackend", "SWEEP_BACKENDS", "make_backend", "ClusterUnreachable",
           "MissingExtra", "import_ray"]
