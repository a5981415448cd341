"""Closed-loop runner: twin + controller (or an outside agent) + reference -> time-series log.

At every controller tick (the controller's ``sample_time``): read the sensors, ask the
controller for two duties, hold them (zero-order hold) for one sample time on the twin.
The run starts at rest on the reference: the knee at the reference's initial angle with
the pressures that hold it statically with the requested mean cable tension.
:class:`ClosedLoop` is the tick itself, for every driver (this runner, the lockstep batch,
the environments, the soak).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import time as wallclock
from typing import Callable, Protocol

import numpy as np

from hurex_mj.controllers.base import Controller, ReferenceSample
from hurex_mj.core.fields import FieldError, InputError, check_number
from hurex_mj.physics.statics import DEFAULT_MEAN_FORCE_N, holding_pressures_bar
from hurex_mj.plant.faults import FaultSchedule
from hurex_mj.plant.twin import KneeTwin
from hurex_mj.plant.valves import clip_duty
from hurex_mj.sim.faulty import FaultyController
from hurex_mj.sim.runlog import RunLog
from hurex_mj.sim.supervisor import Supervisor


class RunFailed(RuntimeError):
    """A run without the safety supervisor (``[safety] enabled = false``) that cannot go on:
    its controller raised, or answered something that is not two finite duties. (With a
    supervisor the watchdog turns either into an event and a safe state.) Not the user's bad
    input (the run's controller supplied the value) and not a defect of hurex-mj: a failed
    run, as a physically impossible state is.

    ``time`` is the simulated time (s); ``log`` the RunLog up to the failure (its last row
    the state then; None for a loop that keeps no log); ``scenario``, ``controller`` and
    ``kept_in`` (where the partial output was written) are set by the caller that knows them.
    """

    def __init__(self, reason: str, *, time: float, log: RunLog | None = None, scenario: str | None = None,
                 controller: str | None = None, kept_in: str | None = None) -> None:
        message = reason
        if scenario is not None:
            message = f"scenario {scenario!r}, controller {controller!r}, t = {time:.3f} s: {message}"
        else:
            message = f"t = {time:.3f} s: {message}"
        if kept_in is not None:
            message += f" (the run up to then is in {kept_in})"
        super().__init__(message)
        self.reason, self.time, self.log = reason, time, log
        self.scenario, self.controller, self.kept_in = scenario, controller, kept_in

    def _with(self, **changes) -> "RunFailed":
        fields = {"time": self.time, "log": self.log, "scenario": self.scenario, "controller": self.controller,
                  "kept_in": self.kept_in, **changes}
        return RunFailed(self.reason, **fields)

    def during(self, scenario: str, controller: str) -> "RunFailed":
        """The same failure, named with the scenario and the controller."""
        return self._with(scenario=scenario, controller=controller)

    def kept(self, where: str | None) -> "RunFailed":
        """The same failure, saying where the run up to it was written (None: nowhere)."""
        return self._with(kept_in=where)


#: Why a run without a supervisor stops on a failing controller (the end of RunFailed's reason).
_BARE = "and no safety supervisor stands between it and the valves ([safety] enabled = false)"


def _two_finite_duties(answer) -> bool:
    try:
        first, second = answer
    except (TypeError, ValueError):
        return False
    return all(type(u) is float or isinstance(u, numbers.Real) and not isinstance(u, bool)
               for u in (first, second)) and math.isfinite(first) and math.isfinite(second)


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
                                      (twin.muscle_law, twin.muscle))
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
    """One closed-loop run, tick by tick: the only place the order of a tick is written.

    A tick, from the state the twin is in at the tick's time ``t``:

    1. :meth:`observe` (or :meth:`reset` for the first tick): the sensors are read and the
       sensor faults applied (:attr:`measurement`), the reference is sampled
       (:attr:`reference_sample`);
    2. the answer: in controller mode, :meth:`decide` asks the controller (wrapped with the
       controller faults); in agent mode (``controller=None``) an outside caller (an
       environment's agent, an external controller) reads those two and passes its answer to
       :meth:`act`; nothing else differs;
    3. :meth:`act`: the supervisor and its watchdog (latency included) turn the answer into
       duties, the valve faults act on them, the plant faults are written into the twin,
       the tick's log row is recorded; returns the duties the valves hold;
    4. the caller steps the twin by :attr:`sample_time` (at once, in physics steps, or in a
       lockstep batch) and calls :meth:`observe`.

    After the last tick :meth:`finish` logs the final state (:meth:`decide` does it itself).
    :func:`run` drives one loop; :mod:`hurex_mj.sim.lockstep` many in lockstep; the environments
    (:mod:`hurex_mj.envs.dm_env`, :mod:`hurex_mj.envs.gym_env`) one per env in agent mode; the
    soak (:mod:`hurex_mj.bench.soak`) one without a log, its faults swapped by
    :meth:`set_faults`. Construction resets (:meth:`reset`).
    """

    def __init__(self, twin: KneeTwin, controller: Controller | None, reference: Reference, duration: float, *,
                 initial_mean_force: float | None = None, supervisor: Supervisor | None = None,
                 faults: FaultSchedule | None = None, sample_time: float | None = None, log: bool = True) -> None:
        """`controller` None is agent mode, which needs `sample_time` (s, the agent's period);
        in controller mode the period is the controller's. ``log=False`` records no rows (a
        run too long to keep its log: :meth:`run_log` refuses)."""
        if (controller is None) == (sample_time is None):
            raise InputError("a ClosedLoop takes a controller (controller mode) or a sample_time (agent mode), "
                             f"not {'both' if controller is not None else 'neither'}")
        self.twin, self.inner, self.reference = twin, controller, reference
        self.supervisor = supervisor
        self.set_faults(faults)
        ts = controller.sample_time if controller is not None else float(sample_time)
        twin.params.steps_in(ts, "the controller's period")  # the twin must hold each duty for a whole tick
        n_ticks = int(round(duration / ts))
        if n_ticks < 1:
            raise FieldError("duration", duration, f"[{ts:g}, inf) s",
                             f"duration = {duration!r} s is outside the allowed range [{ts:g}, inf) s")
        self.sample_time, self.n_ticks = ts, n_ticks
        self.initial_mean_force = DEFAULT_MEAN_FORCE_N if initial_mean_force is None else initial_mean_force
        self._logging = log
        self.reset()

    def set_faults(self, faults: FaultSchedule | None) -> None:
        """Swap the fault schedule (not reset: a fresh schedule starts clean): it reads the
        sensors from the next :meth:`observe` on (so, swapped between the step and the
        reading, a sensor fault acts on that reading) and acts from the next :meth:`act`. In
        controller mode the controller is re-wrapped with its controller faults; in agent
        mode those do not apply: the agent is the controller."""
        self.faults = faults
        inner = self.inner
        self.controller = (FaultyController(inner, faults.controller)
                           if inner is not None and faults is not None and faults.controller else inner)

    def reset(self, seed: int | None = None) -> None:
        """The run's start: the faults', the supervisor's and the controller's state cleared,
        the twin at rest on the reference (:func:`reset_on_reference`, sensor noise seed
        `seed`, None: the twin's own), the first tick's reading taken, the log emptied."""
        if self.faults is not None:
            self.faults.reset()
        if self.supervisor is not None:
            self.supervisor.reset()
        measurement = reset_on_reference(self.twin, self.reference, self.initial_mean_force, seed=seed)
        if self.controller is not None:
            self.controller.reset()
        self._held = self.commanded = (0.0, 0.0)
        self._log = _Log(self.n_ticks + 1) if self._logging else None
        self._tick = 0
        self._read(self.twin.truth_sample(), measurement)

    # ---- the tick ----
    def decide(self) -> tuple | None:
        """Controller mode: ask the controller and :meth:`act` on its answer; returns the duties
        to hold for the next sample time (None after the last tick, whose state it logs).
        Without a supervisor, a controller that raises or answers anything but two finite
        duties ends the run: :class:`RunFailed`, with the log up to this tick."""
        if self._tick == self.n_ticks:
            self.finish()
            return None
        t, measurement, controller = self._truth[0], self._measurement, self.controller
        tic = wallclock.perf_counter()
        if self.supervisor is None:  # nothing to hand a failure to: it ends the run, a failed run
            try:
                answer = controller.step(t, measurement, self.reference_sample)
            except Exception as exc:  # noqa: BLE001 - the controller's failure, not hurex-mj's
                raise self._failed(f"the controller raised {type(exc).__name__}: "
                                   f"{' '.join(str(exc).split())}, {_BARE}") from exc
            if answer is not None and not _two_finite_duties(answer):  # None: a missed tick, the valves hold
                raise self._failed(f"the controller answered valves = {answer!r}, not two finite duties, {_BARE}")
        else:
            try:
                answer = controller.step(t, measurement, self.reference_sample)
            except Exception as exc:  # noqa: BLE001 - the watchdog's to handle: an event and a safe state
                answer = exc
        return self._apply(answer, getattr(controller, "latency", 0.0), tic)

    def _failed(self, reason: str) -> RunFailed:
        """The run stops on this tick's failing answer: the state now is the log's last row."""
        self.finish()
        return RunFailed(reason, time=self.time, log=self.run_log() if self._log is not None else None)

    def act(self, answer, latency: float = 0.0) -> tuple[float, float]:
        """This tick's duties for the valves given `answer`, what the controller would have
        answered: two duties, None for a missed tick (without a supervisor the valves hold the
        last duties) or the exception it raised (the watchdog's event; without a supervisor
        it is raised), `latency` s after the reading (the watchdog's late tick)."""
        if self._tick >= self.n_ticks:
            raise RuntimeError(f"the run's {self.n_ticks} ticks are done: reset() for another")
        if self.supervisor is None and isinstance(answer, BaseException):
            raise answer
        return self._apply(answer, latency, wallclock.perf_counter())

    def _apply(self, answer, latency: float, tic: float) -> tuple[float, float]:
        t = self._truth[0]
        if self.supervisor is None:
            duties = self._held if answer is None else answer  # a missed tick: the valves hold the last duties
        else:
            duties = self.supervisor.filter(t, self._measurement, answer, latency, self.reference_sample)
        elapsed = wallclock.perf_counter() - tic
        self.commanded = duties
        if self.faults is not None:
            duties = self.faults.valve_duties(duties, t, self.sample_time)
            self.faults.apply_plant(self.twin, t)
        self._held = duties
        if self._log is not None:
            self._log.record(self._tick, self._truth, self.twin.air_used, self.reference_sample.angle,
                             self._measurement.knee, duties, elapsed)
        return duties

    def observe(self) -> None:
        """Read the sensors and the reference after the twin was stepped by one sample time."""
        truth = self.twin.truth_sample()
        self._tick += 1
        self._read(truth, self.twin.measure_sample(truth))

    def _read(self, truth: tuple, measurement) -> None:
        self._truth = truth
        faults = self.faults
        self._measurement = measurement if faults is None or not faults.sensors else faults.measure(measurement)
        self.reference_sample = self.reference.sample(truth[0])
        if self.supervisor is not None and self._tick < self.n_ticks:  # the final state is logged, not acted on
            # the supervisor checks the reading as it is taken: an agent is shown the reading
            # that trips it with the trip (the env's step ends there), as a run refuses the
            # answer to it
            self.supervisor.inspect(truth[0], self._measurement, self.reference_sample)

    def finish(self) -> None:
        """Log the final state (the run's last row, with the duties the valves hold now)."""
        if self._log is not None:
            self._log.record(self._tick, self._truth, self.twin.air_used, self.reference_sample.angle,
                             self._measurement.knee, tuple(self.twin.duties), 0.0)

    # ---- what a driver reads ----
    @property
    def measurement(self):
        """The reading of this tick, the sensor faults applied: what the controller or agent acts on."""
        return self._measurement

    @property
    def time(self) -> float:
        """This tick's time, s."""
        return self._truth[0]

    @property
    def tick(self) -> int:
        """This tick's index (0 after a reset; :attr:`n_ticks` once every tick has run)."""
        return self._tick

    @property
    def events(self) -> list:
        """The supervisor's events so far (empty without a supervisor)."""
        return [] if self.supervisor is None else list(self.supervisor.events)

    def run_log(self) -> RunLog:
        """The rows logged so far (every tick and the final state once the run is done)."""
        if self._log is None:
            raise RuntimeError("this ClosedLoop was made with log=False: it keeps no log")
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
        self.rows = 0

    def record(self, k: int, truth: tuple, air_used: float, reference: float, knee_measured: float, duties,
               elapsed: float) -> None:
        t, knee, knee_velocity, hip, f0, f1, p0, p1 = truth
        self.scalars[k] = (t, reference, knee, knee_measured, knee_velocity, hip, air_used, elapsed)
        self.pairs[k] = (p0, p1, f0, f1, clip_duty(float(duties[0])), clip_duty(float(duties[1])))
        self.rows = k + 1

    def run_log(self) -> RunLog:
        n = self.rows
        s, pairs = self.scalars[:n], self.pairs[:n]
        return RunLog(time=s[:, 0].copy(), reference=s[:, 1].copy(), knee=s[:, 2].copy(),
                      knee_measured=s[:, 3].copy(), knee_velocity=s[:, 4].copy(), hip=s[:, 5].copy(),
                      pressures_bar=pairs[:, 0:2].copy(), cable_forces=pairs[:, 2:4].copy(),
                      duties=pairs[:, 4:6].copy(), air_used=s[:, 6].copy(), compute_time=s[:, 7].copy())
