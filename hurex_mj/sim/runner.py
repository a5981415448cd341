"""Closed-loop runner: twin + controller + reference -> time-series log.

At every controller tick (the controller's ``sample_time``): read the sensors, ask the
controller for two duties, hold them (zero-order hold) for one sample time on the twin.
The run starts at rest on the reference: the knee at the reference's initial angle with
the pressures that hold it statically with the requested mean cable tension.
"""

from __future__ import annotations

import time as wallclock
from dataclasses import fields
from typing import Callable, Protocol

import numpy as np

from hurex_mj.controllers.base import Controller, ReferenceSample
from hurex_mj.core.fields import FieldError
from hurex_mj.physics.statics import DEFAULT_MEAN_FORCE_N, holding_pressures_bar
from hurex_mj.plant.twin import KneeTwin
from hurex_mj.sim.runlog import RunLog


class Reference(Protocol):
    def sample(self, t: float) -> ReferenceSample:
        """The desired knee (and the prescribed hip) motion at time t s."""
        ...


def reset_on_reference(twin: KneeTwin, reference: Reference, mean_force: float = DEFAULT_MEAN_FORCE_N):
    """Reset `twin` at rest at the reference's initial angle, with the pressures that hold
    it statically at mean cable tension `mean_force` N (clipped to [0, supply]); returns
    the first measurement."""
    start = reference.sample(0.0)
    pressures = holding_pressures_bar(twin.params, start.angle, twin.hip_trajectory.state(0.0)[0], mean_force)
    return twin.reset(knee=start.angle, pressures_bar=tuple(np.clip(pressures, 0.0, twin.params.supply_pressure_bar)))


def run(twin: KneeTwin, controller: Controller, reference: Reference, duration: float, *,
        initial_mean_force: float | None = None,
        progress: Callable[[float], None] | None = None,
        on_tick: Callable[[KneeTwin, ReferenceSample], None] | None = None) -> RunLog:
    """Run `controller` on `twin` tracking `reference` for `duration` s from rest on the reference.

    `initial_mean_force` (N) is the mean cable tension of the initial static state (the
    plant's, chosen by the caller: a scenario sets it from its [run] table or its
    controllers' co-contraction; the runner never asks the controller; None:
    :data:`~hurex_mj.physics.statics.DEFAULT_MEAN_FORCE_N`).
    `progress`, if given, is called with the fraction done about every 1 % of the run.
    `on_tick`, the run's observer (the video recorder is one), is called at every tick
    (including the final state) with the twin and the reference sample, after the tick's
    log row.
    """
    ts = controller.sample_time
    twin.params.steps_in(ts, "the controller's period")  # the twin must hold each duty for a whole tick
    n_ticks = int(round(duration / ts))
    if n_ticks < 1:
        raise FieldError("duration", duration, f"[{ts:g}, inf) s",
                         f"duration = {duration!r} s is outside the allowed range [{ts:g}, inf) s")
    measurement = reset_on_reference(twin, reference,
                                     DEFAULT_MEAN_FORCE_N if initial_mean_force is None else initial_mean_force)
    controller.reset()
    rows: dict[str, list] = {f.name: [] for f in fields(RunLog)}
    report_every = max(1, n_ticks // 100)
    with twin.callbacks():
        for k in range(n_ticks + 1):
            t = twin.time
            ref = reference.sample(t)
            tic = wallclock.perf_counter()
            duties = controller.step(t, measurement, ref) if k < n_ticks else tuple(twin.duties)
            elapsed = wallclock.perf_counter() - tic
            _append(rows, twin, ref, measurement, duties, elapsed)
            if on_tick is not None:
                on_tick(twin, ref)
            if k == n_ticks:
                break
            twin.step(duties, ts)
            measurement = twin.measure()
            if progress is not None and k % report_every == 0:
                progress(k / n_ticks)
    if progress is not None:
        progress(1.0)
    return RunLog(**{name: np.asarray(values, float) for name, values in rows.items()})


def _append(rows: dict[str, list], twin: KneeTwin, ref: ReferenceSample, measurement, duties, elapsed: float) -> None:
    rows["time"].append(twin.time)
    rows["reference"].append(ref.angle)
    rows["knee"].append(twin.knee)
    rows["knee_measured"].append(measurement.knee)
    rows["knee_velocity"].append(twin.knee_velocity)
    rows["hip"].append(twin.hip)
    rows["pressures_bar"].append(twin.pressures_bar)
    rows["cable_forces"].append(twin.cable_forces)
    rows["duties"].append(np.clip(np.asarray(duties, float), -1.0, 1.0))
    rows["air_used"].append(twin.air_used)
    rows["compute_time"].append(elapsed)
