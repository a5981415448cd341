"""The one process pool: a function over many items on this machine's cores, each result handed back as it finishes.

The paper's runs, the gain study and the sweep's local backend all run here, so they share
one check of the worker count (:data:`WORKERS`), one start method (spawn: a worker
inherits no state of the parent; MuJoCo's callbacks are process-global), and one
behaviour on interruption: results come back one by one as their item finishes
(:func:`as_finished`), so a caller that writes each result at once keeps every finished
one when Ctrl-C, an exception or a dead worker stops the pool. On any exit the items not
yet started are cancelled and the pool is shut down without waiting. A worker process
that dies (killed, out of memory, crashed) raises :class:`WorkerDied` after the results
already received.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Callable, Generic, Iterator, Sequence, TypeVar

from hurex_mj.core.fields import Field

#: Worker processes: 1 runs in the calling process; 1024 bounds a typo, not a machine.
WORKERS = Field("", 1, 1024, "processes", integer=True)
#: Items kept in flight per worker (enough to keep a worker busy while results travel back,
#: few enough that an interruption cancels the rest before they start).
IN_FLIGHT_PER_WORKER = 2

Item = TypeVar("Item")
Result = TypeVar("Result")


class WorkerDied(RuntimeError):
    """A worker process died mid-run (killed, out of memory, crashed): its items are lost,
    the finished ones were handed back; a rerun of the same command runs the rest."""


def check_workers(workers: Any) -> int:
    """`workers` as a count of processes (:data:`WORKERS`); a FieldError naming ``workers`` otherwise."""
    return int(WORKERS.check("workers", workers))


def as_finished(work: Callable[[Item], Result], items: Sequence[Item], workers: int = 1) -> Iterator[Result]:
    """``work(item)`` of every item, yielded as each finishes (any order) on `workers`
    processes; in this process, in order, when `workers` is 1 or there is one item.
    `work` and the items must pickle (a module-level function and plain values)."""
    workers = check_workers(workers)
    items = list(items)
    if workers == 1 or len(items) <= 1:
        for item in items:
            yield work(item)
        return
    pool = ProcessPoolExecutor(max_workers=min(workers, len(items)), mp_context=multiprocessing.get_context("spawn"))
    pending: set[Future] = set()
    queue = iter(items)
    try:
        while True:
            while len(pending) < IN_FLIGHT_PER_WORKER * workers:
                item = next(queue, _END)
                if item is _END:
                    break
                pending.add(pool.submit(work, item))
            if not pending:
                return
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                try:
                    result = future.result()
                except BrokenProcessPool:
                    raise WorkerDied("a worker process died (killed or crashed) while running a case") from None
                yield result
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def in_order(work: Callable[[Item], Result], items: Sequence[Item], workers: int = 1) -> list[Result]:
    """``[work(item) for item in items]``, computed by :func:`as_finished`."""
    items = list(items)
    results: list[Any] = [None] * len(items)
    for k, result in as_finished(_Numbered(work), list(enumerate(items)), workers):
        results[k] = result
    return results


_END = object()


@dataclass(frozen=True)
class _Numbered(Generic[Item, Result]):
    """``work`` on a (position, item) pair, the position handed back with the result (picklable)."""

    work: Callable[[Item], Result]

    def __call__(self, numbered: tuple[int, Item]) -> tuple[int, Result]:
        position, item = numbered
        return position, self.work(item)


__all__ = ["WORKERS", "IN_FLIGHT_PER_WORKER", "WorkerDied", "check_workers", "as_finished", "in_order"]
