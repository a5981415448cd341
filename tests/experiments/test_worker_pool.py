"""The one worker pool: results as they finish, the count checked once, a dead worker said, the order kept when asked."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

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


def _children(pid: int) -> set[int]:
    """The pids whose parent is `pid` (Linux /proc)."""
    found = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # the process ended while listed
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            found.add(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc to list a process's children")
def test_workers_and_the_resource_tracker_end_when_the_parent_is_killed() -> None:
    """kill -9 of the process running the pool (issue 26 item 7): its workers were left
    running under init for a minute and more, and the resource tracker with them."""
    script = ("import time\nfrom hurex_mj.experiments.worker_pool import as_finished\n"
              "list(as_finished(time.sleep, [60.0] * 4, 2))\n")
    parent = subprocess.Popen([sys.executable, "-c", script], cwd=tempfile.gettempdir())
    try:
        until = time.monotonic() + 60.0
        children: set[int] = set()
        while time.monotonic() < until and len(children) < 3:  # two workers and the resource tracker
            time.sleep(0.1)
            children = _children(parent.pid)
        assert len(children) >= 3, f"the pool did not start: children {children}"
        time.sleep(0.5)  # the workers have run their initializer and taken an item
        parent.kill()
        parent.wait(10)
        until = time.monotonic() + 10.0
        while time.monotonic() < until and any(_alive(p) for p in children):
            time.sleep(0.1)
        left = [p for p in children if _alive(p)]
    finally:
        parent.kill()
    for pid in left:
        os.kill(pid, 9)
    assert not left, f"processes left behind by the killed parent: {left}"
