"""Closed-loop runner: twin + controller + reference -> time-series log.

At every controller tick (the controller's ``sample_time``): read the sensors, ask the
controller for two duties, hold them (zero-order hold) for one sample time on the twin.
The run starts at rest on the reference: the knee at the reference's initial angle with
the pressures that hold it statically with the requested mean cable tension.
"""

from __future__ import annotations

import time as wallclock
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Callable, Protocol

import numpy as np

from hurex_mj.physics.statics import holding_pressures_bar
from hurex_mj.plant.twin import KneeTwin

from hurex_mj.controllers.base import Controller, ReferenceSample


#: Mean cable tension of the initial state when the controller declares none, N.
DEFAULT_MEAN_FORCE_N = 300.0


class Reference(Protocol):
    def sample(self, t: float) -> ReferenceSample:
        """The desired knee (and the prescribed hip) motion at time t s."""
        ...


@dataclass(frozen=True)
class RunLog:
    """One run, sampled at every controller tick (row k is the state at the k-th tick,
    before the duties chosen at that tick act; the last row is the final state).

    | field | shape | unit |
    |---|---|---|
    | time | (n,) | s |
    | reference | (n,) | rad, desired knee angle |
    | knee | (n,) | rad, true knee angle |
    | knee_measured | (n,) | rad, what the controller saw |
    | knee_velocity | (n,) | rad/s, true |
    | hip | (n,) | rad, true |
    | pressures_bar | (n, 2) | bar gauge, true |
    | cable_forces | (n, 2) | N, true |
    | duties | (n, 2) | - , applied from this tick on (last row repeats) |
    | air_used | (n,) | kg drawn from the supply since the start |
    | compute_time | (n,) | s of wall time the controller took at this tick |
    """

    time: np.ndarray
    reference: np.ndarray
    knee: np.ndarray
    knee_measured: np.ndarray
    knee_velocity: np.ndarray
    hip: np.ndarray
    pressures_bar: np.ndarray
    cable_forces: np.ndarray
    duties: np.ndarray
    air_used: np.ndarray
    compute_time: np.ndarray

    def save_npz(self, path: Path | str) -> Path:
        path = Path(path)
        np.savez_compressed(path, **{f.name: getattr(self, f.name) for f in fields(self)})
        return path

    @classmethod
    def load_npz(cls, path: Path | str) -> "RunLog":
        with np.load(path) as data:
            return cls(**{f.name: data[f.name] for f in fields(cls)})

    def save_csv(self, path: Path | str) -> Path:
        """CSV with one column per scalar series (2-vectors as _0/_1 columns), SI/bar units in the header."""
        path = Path(path)
        columns, names = [], []
        units = {"time": "s", "reference": "rad", "knee": "rad", "knee_measured": "rad",
                 "knee_velocity": "rad_s", "hip": "rad", "pressures_bar": "bar", "cable_forces": "N",
                 "duties": "1", "air_used": "kg", "compute_time": "s"}
        for f in fields(self):
            values = getattr(self, f.name)
            if values.ndim == 1:
                columns.append(values)
                names.append(f"{f.name}_{units[f.name]}")
            else:
                for k in range(values.shape[1]):
                    columns.append(values[:, k])
                    names.append(f"{f.name}_{k}_{units[f.name]}")
        np.savetxt(path, np.column_stack(columns), delimiter=",", header=",".join(names), comments="", fmt="%.10g")
        return path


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

    `initial_mean_force` (N) is the mean cable tension of the initial static state
    (default: the controller's ``cocontraction_force``, else 300 N).
    `progress`, if given, is called with the fraction done about every 1 % of the run.
    `on_tick`, if given, is called at every tick (including the final state) with the twin
    and the reference sample, after the tick's log row (the video recorder uses it).
    """
    ts = controller.sample_time
    n_ticks = int(round(duration / ts))
    if n_ticks < 1:
        raise ValueError(f"duration = {duration!r} s is outside the allowed range [{ts:g}, inf) s")
    if initial_mean_force is None:
        initial_mean_force = float(getattr(controller, "cocontraction_force", DEFAULT_MEAN_FORCE_N))
    measurement = reset_on_reference(twin, reference, initial_mean_force)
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
