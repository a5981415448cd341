"""The one worker pool: results as they finish, the count checked once, a dead worker said, the order kept when asked."""

from __future__ import annotations

import math
import os

import pytest

from hurex_mj.core.fields import FieldError
from hurex_mj.experiments.worker_pool import WorkerDied, as_finished, check_workers, in_order


def test_one_worker_runs_in_this_process_in_order() -> None:
    seen = []

    def work(item: int) -> int:
        seen.append(os.getpid())
        return item * item

    assert list(as_finished(work, [3, 1, 2], 1)) == [9, 1, 4]
    assert set(seen) == {os.getpid()}


def test_processes_give_every_result_and_in_order_keeps_the_items_order() -> None:
    items = [-3.0, -1.0, -2.0, 5.0, -7.0]
    assert sorted(as_finished(abs, items, 2)) == [1.0, 2.0, 3.0, 5.0, 7.0]
    assert in_order(math.fabs, items, 2) == [3.0, 1.0, 2.0, 5.0, 7.0]


@pytest.mark.parametrize("workers", [0, -1, 1025, 2.5, "2"])
def test_the_worker_count_is_checked_in_one_place(workers) -> None:
    with pytest.raises(FieldError, match="workers"):
        check_workers(workers)
    with pytest.raises(FieldError, match="workers"):
        list(as_finished(abs, [1, 2], workers))


def test_a_dead_worker_is_said_not_waited_for() -> None:
    with pytest.raises(WorkerDied, match="worker process died"):
        list(as_finished(os._exit, [1, 1, 1], 2))


def test_an_interrupted_caller_keeps_what_came_back() -> None:
    kept = []
    with pytest.raises(KeyboardInterrupt):
        for result in as_finished(abs, [-1, -2, -3, -4], 1):
            kept.append(result)
            if len(kept) == 2:
                raise KeyboardInterrupt
    assert kept == [1, 2]
