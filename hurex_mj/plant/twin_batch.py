"""TwinBatch: many twins stepped together, the physics on threads without the GIL.

Each twin keeps its own mjModel/mjData and its own checks, so a twin in a batch gives
bit for bit what it gives alone: the batch only moves the ``mj_step`` calls of the
native backend into compiled code that releases the GIL (:func:`step_many`), so that
``threads`` of them run at once. The step API is split so that a caller can overlap the
physics of one group of twins with Python work on another (:mod:`hurex_mj.sim.lockstep`):

    batch.begin(rows, duties, duration)   # checks, duties into ctrl (Python)
    batch.advance(rows)                   # physics, no GIL (any thread)
    batch.finish(rows)                    # sensor history, state checks (Python)

Every twin must run the native backend with its compiled control callback (a Python
callback cannot run without the GIL).
"""

from __future__ import annotations

import concurrent.futures
import ctypes
import threading
from pathlib import Path
from typing import Sequence

import mujoco
import numpy as np

from hurex_mj.core.fields import FieldError, InputError
from hurex_mj.plant.native.entry_points import address, native_stepper
from hurex_mj.plant.twin import KneeTwin


def _mj_step_address() -> int:
    """Address of ``mj_step`` in the libmujoco the bindings use (the one whose callbacks are set)."""
    library = next(Path(mujoco.__file__).parent.glob("libmujoco.so*"), None)
    if library is None:
        raise RuntimeError(f"no libmujoco shared library beside {mujoco.__file__}")
    return ctypes.cast(ctypes.CDLL(str(library)).mj_step, ctypes.c_void_p).value


class TwinBatch:
    """N twins (each fully independent) stepped together on `threads` threads."""

    def __init__(self, twins: Sequence[KneeTwin], threads: int = 1) -> None:
        self.twins = tuple(twins)
        if not self.twins:
            raise InputError("a batch needs at least one twin")
        if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
            raise FieldError("threads", threads, "an integer >= 1", f"threads = {threads!r} must be an integer >= 1")
        for k, twin in enumerate(self.twins):
            if twin.backend != "native" or not twin._callbacks.native_control:
                raise InputError(f"twin {k} runs {'Python' if twin.backend != 'native' else 'a Python control'} "
                                 "callback, which cannot run without the GIL: a batch needs the native backend "
                                 "with a compiled hip trajectory and compiled knee loads")
        self.threads = threads
        self._models = np.array([address(t.model) for t in self.twins], dtype=np.uint64)
        self._datas = np.array([address(t.data) for t in self.twins], dtype=np.uint64)
        self._steps = np.zeros(len(self.twins), dtype=np.int64)
        self._step_many = native_stepper()
        self._mj_step = _mj_step_address()
        self._pool = concurrent.futures.ThreadPoolExecutor(threads - 1) if threads > 1 else None

    def __len__(self) -> int:
        return len(self.twins)

    def close(self) -> None:
        """Stop the worker threads."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def __enter__(self) -> "TwinBatch":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---- the split step ----
    def begin(self, rows: Sequence[int], duties: Sequence[Sequence[float]], duration: float) -> None:
        """Check and write the duties of twins `rows` (one pair of duties per row) for `duration` s."""
        self.check_installed()
        for row, pair in zip(rows, duties):
            self.begin_one(row, pair, duration)

    def begin_one(self, row: int, pair: Sequence[float], duration: float) -> None:
        """begin() of one twin, without the check of the installed callbacks."""
        twin = self.twins[row]
        n = twin._begin_step(pair, duration)
        self._steps[row] = n - min(n, twin._recorded_steps)

    def advance(self, rows: np.ndarray) -> None:
        """The physics of twins `rows` (an int array) since their begin(); releases the GIL."""
        self._step_many(self._mj_step, self._models[rows], self._datas[rows], self._steps[rows])

    def finish(self, rows: Sequence[int], duration: float) -> None:
        """The steps the delayed sensors record, then every check, for twins `rows`."""
        for row in rows:
            self.finish_one(row, duration)

    def finish_one(self, row: int, duration: float) -> None:
        """finish() of one twin."""
        twin = self.twins[row]
        twin._advance(twin._steps_for(duration), unrecorded_done=True)
        twin._finish_step()

    def step(self, duties: np.ndarray, duration: float) -> None:
        """Hold duties[k] (two duties) on twin k for `duration` s, all twins at once.

        Must run inside :meth:`callbacks` (the native callbacks installed)."""
        duties = np.asarray(duties, float)
        if duties.shape != (len(self.twins), 2):
            raise InputError(f"duties must have shape ({len(self.twins)}, 2), got {duties.shape}")
        rows = np.arange(len(self.twins))
        self.begin(rows, duties.tolist(), duration)
        self.advance_parallel(rows)
        self.finish(rows, duration)

    def advance_parallel(self, rows: np.ndarray) -> None:
        """advance() with the rows split over every thread (this one included)."""
        if self._pool is None or len(rows) < 2:
            self.advance(rows)
            return
        parts = np.array_split(rows, self.threads)
        futures = [self._pool.submit(self.advance, part) for part in parts[1:]]
        self.advance(parts[0])
        for future in futures:
            future.result()

    def check_installed(self) -> None:
        """RuntimeError unless the compiled callbacks are the installed ones."""
        compiled = self.twins[0]._callbacks._compiled
        installed = (mujoco.get_mjcb_act_dyn(), mujoco.get_mjcb_act_gain(), mujoco.get_mjcb_act_bias(),
                     mujoco.get_mjcb_control())
        if installed != (compiled.dyn, compiled.gain, compiled.bias, compiled.control):
            raise RuntimeError("a batch steps only inside `with batch.callbacks():` with the compiled callbacks "
                               "installed (other callbacks are installed: a Python one cannot run without the GIL)")

    def background(self) -> "Background":
        """A worker thread that steps rows of this batch while this thread does other work,
        without the GIL at any point (so it starts at once); use as a context manager."""
        return Background(self)

    def callbacks(self):
        """The native callbacks installed for the block (one twin's block serves them all:
        the compiled callbacks read each model's own parameters)."""
        return self.twins[0].callbacks()


class Background:
    """One worker thread spinning in compiled code (:func:`hurex_mj.plant.native.compiled.spin_worker`):
    ``start(rows)`` hands it rows to advance, ``wait()`` returns when they are done.

    A thread pool hands work over through the GIL, which the thread doing Python work
    holds: the worker would start a Python switch interval late, often after that work is
    done. This one never needs the GIL; it holds its core while it waits.
    """

    def __init__(self, batch: TwinBatch) -> None:
        from hurex_mj.plant.native.compiled import spin_worker  # numba, as the batch's stepper

        self._batch = batch
        self._control = np.zeros(3, dtype=np.int64)
        self._rows = np.zeros(len(batch.twins), dtype=np.int64)
        self._job = 0
        self._thread = threading.Thread(
            target=spin_worker, daemon=True,
            args=(np.uint64(self._control.ctypes.data), np.uint64(batch._mj_step), batch._models, batch._datas,
                  batch._steps, self._rows))

    def __enter__(self) -> "Background":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._control[0] = -1
        self._thread.join()

    def start(self, rows: np.ndarray) -> None:
        """Advance `rows` (their begin() done) on the worker."""
        self._rows[:len(rows)] = rows
        self._control[1] = len(rows)
        self._job += 1
        self._control[0] = self._job  # last: the worker reads the rows after it sees the job

    def wait(self) -> None:
        """Until the worker has taken every step of the last start()."""
        control, job = self._control, self._job
        while control[2] != job:
            pass
