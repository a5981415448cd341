"""The lockstep batch: every run equals the same run alone, bit for bit; one failing run stops alone."""

from __future__ import annotations

import numpy as np
import pytest

import hurex_mj
from hurex_mj.core.fields import InputError
from hurex_mj.plant.twin_batch import TwinBatch
from hurex_mj.sim import runner
from hurex_mj.sim.build import build
from hurex_mj.sim.lockstep import LoopSpec, run_lockstep
from hurex_mj.sim.scenario import load_scenario

_FIELDS = ("time", "knee", "knee_measured", "hip", "pressures_bar", "cable_forces", "duties", "air_used")


def _specs(items):
    out = []
    for name, controller, duration in items:
        setup = build(load_scenario(name), controller, duration=duration)
        out.append(LoopSpec(setup.twin, setup.controller, setup.reference, setup.duration, setup.initial_mean_force))
    return out


_RUNS = [("nominal_sine", "pid", 1.0), ("nominal_sine", "ff_pid", 1.5), ("gait_spastic", "ff_pid", 0.7),
         ("sine_position_noise", "pid", 1.2), ("torque_disturbance", "ff_pid", 1.0)]


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_every_run_equals_the_run_alone(threads):
    alone = [runner.run(s.twin, s.controller, s.reference, s.duration, initial_mean_force=s.initial_mean_force)
             for s in _specs(_RUNS)]
    together = run_lockstep(_specs(_RUNS), threads=threads)
    assert len(together) == len(alone)
    for k, (a, b) in enumerate(zip(alone, together)):
        assert len(b.time) == len(a.time)
        for field in _FIELDS:
            assert np.array_equal(getattr(a, field), getattr(b, field)), (k, field)


class _FailsAt:
    """A controller that raises at a given time (a crashing user controller)."""

    def __init__(self, inner, when: float) -> None:
        self.inner, self.when, self.sample_time = inner, when, inner.sample_time

    def reset(self) -> None:
        self.inner.reset()

    def step(self, t, measurement, reference):
        if t >= self.when:
            raise RuntimeError("controller crashed")
        return self.inner.step(t, measurement, reference)


def test_a_failing_run_stops_alone_and_is_returned_or_raised():
    specs = _specs(_RUNS[:3])
    broken = specs[1]
    specs[1] = LoopSpec(broken.twin, _FailsAt(broken.controller, 0.3), broken.reference, broken.duration,
                        broken.initial_mean_force)
    results = run_lockstep(specs, threads=2, errors="return")
    assert isinstance(results[1], RuntimeError) and results[1].batch_index == 1
    alone = [runner.run(s.twin, s.controller, s.reference, s.duration, initial_mean_force=s.initial_mean_force)
             for s in _specs([_RUNS[0], _RUNS[2]])]
    assert np.array_equal(results[0].knee, alone[0].knee) and np.array_equal(results[2].knee, alone[1].knee)
    specs = _specs(_RUNS[:2])
    specs[0] = LoopSpec(specs[0].twin, _FailsAt(specs[0].controller, 0.1), specs[0].reference, specs[0].duration)
    with pytest.raises(RuntimeError, match="controller crashed"):
        run_lockstep(specs, threads=1)


def test_the_batch_refuses_what_cannot_run_without_the_gil():
    with pytest.raises(InputError, match="native backend"):
        TwinBatch([hurex_mj.KneeTwin(backend="python")])
    with pytest.raises(ValueError, match="threads = 0"):
        TwinBatch([hurex_mj.KneeTwin()], threads=0)
    with pytest.raises(InputError, match="share one controller period"):
        specs = _specs(_RUNS[:2])
        specs[0].controller.sample_time = 0.02
        run_lockstep(specs)


def test_the_batch_steps_only_with_the_compiled_callbacks_installed():
    batch = TwinBatch([hurex_mj.KneeTwin(), hurex_mj.KneeTwin()])
    with pytest.raises(RuntimeError, match="batch.callbacks"):
        batch.step(np.zeros((2, 2)), 0.01)
    with batch.callbacks():
        batch.step(np.array([[0.5, -0.5], [-0.5, 0.5]]), 0.05)
        with pytest.raises(InputError, match=r"shape \(2, 2\)"):
            batch.step(np.zeros(2), 0.01)
    a, b = batch.twins
    assert a.knee > 0.0 > b.knee  # opposite duties, opposite motions
    batch.close()
