"""Closed-loop runner: twin + controller + reference -> time-series log.

At every controller tick (the controller's ``sample_time``): read the sensors, ask the
controller for two duties, hold them (zero-order hold) for one sample time on the twin.
The run starts at rest on the reference: the knee at the reference's initial angle with
the pressures that hold it statically with the requested mean cable tension.
"""

from __future__ import annotations

import dataclasses
import time as wallclock
from typing import Callable, Protocol

import numpy as np

from hurex_mj.controllers.base import Controller, ReferenceSample
from hurex_mj.core.fields import FieldError, check_number
from hurex_mj.physics.statics import DEFAULT_MEAN_FORCE_N, holding_pressures_bar
from hurex_mj.plant.faults import FaultSchedule
from hurex_mj.plant.twin import KneeTwin
from hurex_mj.plant.valves import clip_duty
from hurex_mj.sim.faulty import FaultyController
from hurex_mj.sim.runlog import RunLog
from hurex_mj.sim.supervisor import Supervisor


class Reference(Protocol):
    def sample(self, t: float) -> ReferenceSample:
        """The desired knee (and the prescribed hip) motion at time t s."""
        ...


def reset_on_reference(twin: KneeTwin, reference: Reference, mean_force: float = DEFAULT_MEAN_FORCE_N,
                       seed: int | None = None):
    """Reset `twin` at rest at the reference's initial angle, with the pressures that hold
    it statically at mean cable tension `mean_force` N (clipped to [0, supply]), the sensor
    noise re-seeded with `seed` (None: the twin's own seed); returns the first measurement."""
    start = reference.sample(0.0)
    limit = twin.params.knee_limit  # before the statics, which a non-finite angle would break
    check_number("reference angle at t = 0", start.angle, -limit, limit, "rad")
    pressures = holding_pressures_bar(twin.params, start.angle, twin.hip_trajectory.state(0.0)[0], mean_force,
                                      twin.muscle)
    return twin.reset(knee=start.angle, pressures_bar=tuple(np.clip(pressures, 0.0, twin.params.supply_pressure_bar)),
                      seed=seed)


def run(twin: KneeTwin, controller: Controller, reference: Reference, duration: float, *,
        initial_mean_force: float | None = None,
        progress: Callable[[float], None] | None = None,
        on_tick: Callable[[KneeTwin, ReferenceSample], None] | None = None,
        supervisor: Supervisor | None = None, faults: FaultSchedule | None = None) -> RunLog:
    """Run `controller` on `twin` tracking `reference` for `duration` s from rest on the reference.

    `initial_mean_force` (N) is the mean cable tension of the initial static state (the
    plant's, chosen by the caller: a scenario sets it from its [run] table or its
    controllers' co-contraction; the runner never asks the controller; None:
    :data:`~hurex_mj.physics.statics.DEFAULT_MEAN_FORCE_N`).
    `progress`, if given, is called with the fraction done about every 1 % of the run.
    `on_tick`, the run's observer (the video recorder is one), is called at every tick
    (including the final state) with the twin and the reference sample, after the tick's
    log row. `supervisor` (:mod:`hurex_mj.sim.supervisor`) stands between the controller and
    the valves; `faults` (:class:`hurex_mj.plant.faults.FaultSchedule`) are injected.
    """
    loop = ClosedLoop(twin, controller, reference, duration, initial_mean_force=initial_mean_force,
                      supervisor=supervisor, faults=faults)
    report_every = max(1, loop.n_ticks // 100)
    with twin.callbacks():
        for k in range(loop.n_ticks + 1):
            duties = loop.decide()
            if on_tick is not None:
                on_tick(twin, loop.reference_sample)
            if duties is None:
                break
            twin.step(duties, loop.sample_time)
            loop.observe()
            if progress is not None and k % report_every == 0:
                progress(k / loop.n_ticks)
    if progress is not None:
        progress(1.0)
    return loop.run_log()


class ClosedLoop:
    """One closed-loop run, tick by tick: :meth:`decide` (reference, controller, log row) and,
    after the caller has stepped the twin by :attr:`sample_time`, :meth:`observe` (sensors).

    :func:`run` drives one; :mod:`hurex_mj.sim.batch` drives many in lockstep. Construction
    resets the twin at rest on the reference and the controller.
    """

    def __init__(self, twin: KneeTwin, controller: Controller, reference: Reference, duration: float, *,
                 initial_mean_force: float | None = None, supervisor: Supervisor | None = None,
                 faults: FaultSchedule | None = None) -> None:
        if faults is not None and faults.controller:
            controller = FaultyController(controller, faults.controller)
        ts = controller.sample_time
        twin.params.steps_in(ts, "the controller's period")  # the twin must hold each duty for a whole tick
        n_ticks = int(round(duration / ts))
        if n_ticks < 1:
            raise FieldError("duration", duration, f"[{ts:g}, inf) s",
                             f"duration = {duration!r} s is outside the allowed range [{ts:g}, inf) s")
        self.twin, self.controller, self.reference = twin, controller, reference
        self.sample_time, self.n_ticks = ts, n_ticks
        self.supervisor, self.faults = supervisor, faults
        if faults is not None:
            faults.reset()
        if supervisor is not None:
            supervisor.reset()
        self._measurement = self._sensed(reset_on_reference(
            twin, reference, DEFAULT_MEAN_FORCE_N if initial_mean_force is None else initial_mean_force))
        controller.reset()
        self._held = (0.0, 0.0)
        self._log = _Log(n_ticks + 1)
        self._truth = twin.truth_sample()
        self._tick = 0
        self.reference_sample: ReferenceSample | None = None

    def decide(self) -> tuple | None:
        """Log this tick and return the duties to hold for the next sample time (None after the last tick)."""
        truth, k = self._truth, self._tick
        t = truth[0]
        ref = self.reference_sample = self.reference.sample(t)
        last = k == self.n_ticks
        tic = wallclock.perf_counter()
        if last:
            duties = tuple(self.twin.duties)
        elif self.supervisor is None:
            duties = self.controller.step(t, self._measurement, ref)
            if duties is None:  # a missed tick: the valves hold the last duties
                duties = self._held
        else:
            try:
                answer = self.controller.step(t, self._measurement, ref)
            except Exception as exc:  # noqa: BLE001 - the watchdog's to handle: an event and a safe state
                answer = exc
            duties = self.supervisor.filter(t, self._measurement, answer, getattr(self.controller, "latency", 0.0))
        elapsed = wallclock.perf_counter() - tic
        if self.faults is not None and not last:
            duties = self.faults.valve_duties(duties, t, self.sample_time)
            self.faults.apply_plant(self.twin, t)
        self._held = duties
        self._log.record(k, truth, self.twin.air_used, ref.angle, self._measurement.knee, duties, elapsed)
        return None if last else duties

    def _sensed(self, measurement):
        return measurement if self.faults is None or not self.faults.sensors else self.faults.measure(measurement)

    @property
    def events(self) -> list:
        """The supervisor's events so far (empty without a supervisor)."""
        return [] if self.supervisor is None else list(self.supervisor.events)

    def observe(self) -> None:
        """Read the sensors after the twin was stepped by one sample time."""
        self._truth = truth = self.twin.truth_sample()
        self._measurement = self._sensed(self.twin.measure_sample(truth))
        self._tick += 1

    def run_log(self) -> RunLog:
        log = self._log.run_log()
        if self.supervisor is None:
            return log
        return dataclasses.replace(log, events=tuple(e.as_dict() for e in self.supervisor.events),
                                   supervised=True)


class _Log:
    """The run's time series, preallocated and filled with plain floats, one row per tick."""

    def __init__(self, rows: int) -> None:
        self.scalars = np.empty((rows, 8))  # time, reference, knee, knee measured, knee velocity, hip, air, tick s
        self.pairs = np.empty((rows, 6))  # pressures bar (2), cable forces N (2), duties (2)

    def record(self, k: int, truth: tuple, air_used: float, reference: float, knee_measured: float, duties,
               elapsed: float) -> None:
        t, knee, knee_velocity, hip, f0, f1, p0, p1 = truth
        self.scalars[k] = (t, reference, knee, knee_measured, knee_velocity, hip, air_used, elapsed)
        self.pairs[k] = (p0, p1, f0, f1, clip_duty(float(duties[0])), clip_duty(float(duties[1])))

    def run_log(self) -> RunLog:
        s, pairs = self.scalars, self.pairs
        return RunLog(time=s[:, 0].copy(), reference=s[:, 1].copy(), knee=s[:, 2].copy(),
                      knee_measured=s[:, 3].copy(), knee_velocity=s[:, 4].copy(), hip=s[:, 5].copy(),
                      pressures_bar=pairs[:, 0:2].copy(), cable_forces=pairs[:, 2:4].copy(),
                      duties=pairs[:, 4:6].copy(), air_used=s[:, 6].copy(), compute_time=s[:, 7].copy())
