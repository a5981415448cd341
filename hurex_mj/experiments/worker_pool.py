"""The one process pool: a function over many items on this machine's cores, each result handed back as it finishes.

The paper's runs, the gain study and the sweep's local backend all run here, so they share
one check of the worker count (:data:`WORKERS`), one start method (spawn: a worker
inherits no state of the parent; MuJoCo's callbacks are process-global), and one
behaviour on interruption: results come back one by one as their item finishes
(:func:`as_finished`), so a caller that writes each result at once keeps every finished
one when Ctrl-C, an exception or a dead worker stops the pool. On any exit the items not
yet started are cancelled and the pool is shut down without waiting. A worker process
that dies (killed, out of memory, crashed) raises :class:`WorkerDied` after the results
already received. A worker ends with the process that started it, also when that one is
killed outright (``kill -9``: no ``finally`` runs): see :func:`_end_with_parent`.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Callable, Generic, Iterator, Sequence, TypeVar

from hurex_mj.core.fields import Field

#: Worker processes: 1 runs in the calling process; 1024 bounds a typo, not a machine.
WORKERS = Field("", 1, 1024, "processes", integer=True)
#: How often a worker looks whether the process that started it is still there, s (a
#: worker left behind holds a core; chosen: ends it within a blink, costs nothing).
PARENT_CHECK_S = 0.2
#: Linux prctl option: the signal a process gets when the thread that started it ends.
_PR_SET_PDEATHSIG = 1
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
    # the kernel's death signal follows the starting thread: safe only when that is the main thread
    by_kernel = threading.current_thread() is threading.main_thread()
    pool = ProcessPoolExecutor(max_workers=min(workers, len(items)), mp_context=multiprocessing.get_context("spawn"),
                               initializer=_end_with_parent, initargs=(os.getpid(), by_kernel))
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


def _end_with_parent(parent: int, by_kernel: bool) -> None:
    """A worker's initializer: end this process as soon as `parent` (the pid that started
    it) is gone. A killed parent runs no clean-up, and its workers (and the resource
    tracker, which ends when no process holds its pipe) would live on under init.
    On Linux, when the pool was made on `parent`'s main thread (`by_kernel`), the kernel
    kills the worker with its parent (PR_SET_PDEATHSIG); everywhere a daemon thread also
    checks every :data:`PARENT_CHECK_S` s (the kernel's signal follows the starting thread,
    not the process, so it is not asked for a pool started on another thread)."""
    if by_kernel and sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # no prctl in this libc: the thread below still watches
            pass
    if os.getppid() != parent:  # the parent died before the signal was asked for
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent,), name="hurex-mj-parent-watch", daemon=True).start()


def _watch_parent(parent: int) -> None:
    """End this process once its parent is no longer `parent` (the orphan was adopted)."""
    while os.getppid() == parent:
        time.sleep(PARENT_CHECK_S)
    os._exit(1)


@dataclass(frozen=True)
class _Numbered(Generic[Item, Result]):
    """``work`` on a (position, item) pair, the position handed back with the result (picklable)."""

    work: Callable[[Item], Result]

    def __call__(self, numbered: tuple[int, Item]) -> tuple[int, Result]:
        position, item = numbered
        return position, self.work(item)


__all__ = ["WORKERS", "IN_FLIGHT_PER_WORKER", "PARENT_CHECK_S", "WorkerDied", "check_workers", "as_finished", "in_order"]
