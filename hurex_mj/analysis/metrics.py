"""Run metrics: pure functions of a :class:`hurex_mj.sim.runlog.RunLog`.

Conventions (stated once, used everywhere):

- Tracking error is ``knee - reference`` on the twin's **true** knee angle (ground truth),
  never on the (possibly noisy) measurement the controller saw.
- Every metric covers the **whole run**, from t = 0. The runner starts at rest at the
  reference's initial angle (pressures holding it statically); a reference that starts
  moving (the sine starts at 0.055 rad/s) therefore begins with a start-up transient,
  which is included. `rmse_second_half_deg` reports the same error without it.
  ``start`` (s) restricts the window of the other functions when wanted.
- The last row of a log is the final state (no controller call): it counts for the
  tracking error, not for the compute time.

| metric (key of :func:`compute_metrics`) | unit | definition |
|---|---|---|
| `rmse_deg` | degree | root mean square of the tracking error |
| `rmse_second_half_deg` | degree | the same over the second half of the run (after the start-up transient) |
| `max_abs_error_deg` | degree | largest absolute tracking error |
| `mean_error_deg` | degree | mean tracking error (bias) |
| `phase_lag_s` | s | the smallest time shift that best aligns the knee with the reference (least squares); + = the knee lags; on a periodic reference (:func:`reference_period_s`) searched within half its period, so a lag never aliases by a period; NaN for a constant reference, and where the best shift is half a period (the sign cannot be told) |
| `air_used_g`, `air_used_nl` | g, normal litres (DIN 1343) | air drawn from the supply, both PMAs, net of back-flow |
| `valve_reversals` | count | sign changes of each valve duty, ignoring duties within the dead band, summed over both valves |
| `peak_pressure_bar`, `min_pressure_bar` | bar gauge | highest / lowest PMA pressure of either muscle |
| `peak_cable_force_n`, `min_cable_force_n` | N | extreme cable tensions (min 0 = a cable went slack) |
| `duty_saturation_fraction` | 0-1 | fraction of ticks where either valve's duty is at its limit, abs(u) >= 0.999 (the valve is fully open: asking for more flow cannot get it) |
| `duty_saturation_fraction_flexor`, `_extensor` | 0-1 | the same for each valve alone |
| `pressure_at_supply_fraction` | 0-1 | fraction of ticks where either PMA is within 0.05 bar of the supply pressure (filling can go no further); NaN when the supply pressure is not given |
| `pressure_at_atmosphere_fraction` | 0-1 | fraction of ticks where either PMA is within 0.05 bar of 0 bar gauge (exhausting can go no further) |

Fractions "of ticks" count the controller ticks (every row but the final state); the
ticks are equally spaced, so they are also fractions of the run's time.
| `tick_mean_us`, `tick_median_us`, `tick_p99_us`, `tick_max_us` | microsecond | wall time of `controller.step` per tick (the mean and max include the process being preempted on a busy machine; the median does not) |

The safety supervisor's events (:func:`event_metrics`, kept apart from :func:`compute_metrics`
because they are a list, not a number a sweep's table can hold):

| key | unit | definition |
|---|---|---|
| `supervised` | bool | a supervisor stood between the controller and the valves (false: ``[safety] enabled = false``) |
| `events` | list | every event, in order: `time_s` (s), `cause`, `values` (the measured values that tripped it, SI/bar units in their names), `reaction` (the safe state entered, or that it was already latched); an empty list is a run without events |
| `event_count` | count | the number of events |
| `first_event_s`, `first_event_cause` | s, - | time and cause of the first event; null / "" without events |
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hurex_mj.core.units import kg_to_normal_litres
from hurex_mj.sim.runlog import RunLog

#: Duties with |u| at or below this are "closed" and neither start nor end a reversal
#: (0.5 % PWM: well below the ~2 % median duty of a nominal sine, above numerical chatter).
REVERSAL_DEADBAND = 0.005
#: A duty with |u| at or above this is saturated (the valve fully open one way).
SATURATION_DUTY = 0.999
#: A PMA within this of a pressure limit (the supply, or 0 bar gauge) is at that limit, bar.
PRESSURE_LIMIT_MARGIN_BAR = 0.05
#: Largest lag searched by :func:`phase_lag_s`, s (also capped at a quarter of the run, and
#: below half the reference's period when it has one).
MAX_LAG_S = 2.0
#: A reference is periodic when its correlation with itself shifted by one period (over the
#: overlap, mean removed) reaches this: a shift by that period fits almost as well as none,
#: so a lag search wider than half of it can alias (chosen: a gait or sine repeats far
#: closer than this; a step or a chirp does not repeat at all).
PERIODIC_CORRELATION = 0.8


#: The keys of :func:`compute_metrics` after its labels, in order (the module's table): the
#: names a sweep's ``[answer] metric`` and its table's columns are checked against.
METRICS = ("duration_s", "rmse_deg", "rmse_second_half_deg", "max_abs_error_deg", "mean_error_deg", "phase_lag_s",
           "air_used_g", "air_used_nl", "valve_reversals", "peak_pressure_bar", "min_pressure_bar",
           "supply_pressure_bar", "duty_saturation_fraction", "duty_saturation_fraction_flexor",
           "duty_saturation_fraction_extensor", "pressure_at_supply_fraction", "pressure_at_atmosphere_fraction",
           "peak_cable_force_n", "min_cable_force_n", "tick_mean_us", "tick_median_us", "tick_p99_us", "tick_max_us",
           "ticks")
#: The keys of :func:`event_metrics` that are numbers (the others are a flag, a list and a cause).
EVENT_NUMBERS = ("event_count", "first_event_s")


def _window(log: RunLog, start: float) -> np.ndarray:
    mask = log.time >= log.time[0] + start - 1e-12
    if not np.any(mask):
        raise ValueError(f"start = {start!r} s is outside the allowed range [0, {log.time[-1] - log.time[0]:g}] s")
    return mask


def tracking_error_deg(log: RunLog) -> np.ndarray:
    """knee - reference, degree, per row (true knee angle)."""
    return np.degrees(log.knee - log.reference)


def rmse_deg(log: RunLog, start: float = 0.0) -> float:
    """Root mean square tracking error, degree, from `start` s on."""
    error = tracking_error_deg(log)[_window(log, start)]
    return float(np.sqrt(np.mean(error ** 2)))


def max_abs_error_deg(log: RunLog, start: float = 0.0) -> float:
    """Largest absolute tracking error, degree, from `start` s on."""
    return float(np.max(np.abs(tracking_error_deg(log)[_window(log, start)])))


def mean_error_deg(log: RunLog, start: float = 0.0) -> float:
    """Mean tracking error (bias), degree, from `start` s on."""
    return float(np.mean(tracking_error_deg(log)[_window(log, start)]))


def reference_period_s(log: RunLog, correlation: float = PERIODIC_CORRELATION) -> float:
    """The reference's period, s: the first shift, after the reference first correlates
    negatively with itself, at which its correlation with itself (mean removed, over the
    overlap) peaks at `correlation` or more; only shifts up to half the run are looked at.
    NaN for a reference that does not repeat within the run (a step, a chirp, a constant)."""
    t = log.time
    x = np.asarray(log.reference, float) - float(np.mean(log.reference))
    n = len(x)
    if n < 4 or np.ptp(x) <= 1e-12:
        return math.nan
    spectrum = np.fft.rfft(x, 2 * n)
    products = np.fft.irfft(spectrum * np.conj(spectrum), 2 * n)[:n]  # sum x[i + k] x[i], k = 0 .. n-1
    squares = np.concatenate(([0.0], np.cumsum(x ** 2)))
    shifts = np.arange(1, n // 2)
    energy = np.sqrt((squares[n] - squares[shifts]) * squares[n - shifts])  # |x[k:]| |x[:n-k]|
    r = products[shifts] / np.where(energy > 0.0, energy, np.inf)
    negative = np.flatnonzero(r < 0.0)
    if not len(negative):
        return math.nan
    for i in range(int(negative[0]) + 1, len(r) - 1):
        if r[i] >= correlation and r[i] >= r[i - 1] and r[i] >= r[i + 1]:
            return float(shifts[i] * np.median(np.diff(t)))
    return math.nan


def phase_lag_s(log: RunLog, max_lag: float = MAX_LAG_S) -> float:
    """Time lag of the knee behind the reference, s (+ = knee late), by least squares: the
    smallest shift that fits.

    Finds tau minimising sum (knee(t) - reference(t - tau))^2 over the samples where
    t - tau lies in the run: a coarse search on the sample grid within +-`max_lag` s (at
    most a quarter of the run, and less than half the reference's period when it has one,
    :func:`reference_period_s`: a periodic reference shifted by a period fits again, and the
    overlap of a longer shift leaves out the start-up transient, so a wider search can land a
    period away), refined by Gauss-Newton with linear interpolation. NaN when the reference
    does not move (no lag is defined), and when the best shift on the grid is half a period
    (a lag of half a period either way fits alike: its sign cannot be told).
    """
    t, ref, knee = log.time, log.reference, log.knee
    if len(t) < 4 or np.ptp(ref) <= 1e-12:
        return math.nan
    dt = float(np.median(np.diff(t)))
    max_shift = int(min(max_lag, 0.25 * (t[-1] - t[0])) / dt)
    period = reference_period_s(log)
    half_period = int(round(period / dt) - 1) // 2 if math.isfinite(period) else max_shift + 1
    max_shift = min(max_shift, half_period)
    shift = _coarse_lag(ref, knee, max_shift)
    if abs(shift) == half_period:
        return math.nan
    tau = shift * dt
    slope = np.gradient(ref, t)
    for _ in range(20):
        shifted = t - tau
        valid = (shifted >= t[0]) & (shifted <= t[-1])
        residual = knee[valid] - np.interp(shifted[valid], t, ref)
        jacobian = np.interp(shifted[valid], t, slope)
        curvature = float(jacobian @ jacobian)
        if curvature <= 1e-18:
            return math.nan
        step = -float(jacobian @ residual) / curvature
        tau += step
        if abs(step) < 1e-9:
            break
    return float(tau)


def _coarse_lag(ref: np.ndarray, knee: np.ndarray, max_shift: int) -> int:
    """The shift k (samples) in [-max_shift, max_shift] minimising mean (knee[i] - ref[i-k])^2."""
    best_k, best_cost = 0, math.inf
    n = len(ref)
    for k in range(-max_shift, max_shift + 1):
        if k >= 0:
            diff = knee[k:] - ref[: n - k]
        else:
            diff = knee[: n + k] - ref[-k:]
        cost = float(np.mean(diff ** 2))
        if cost < best_cost:
            best_k, best_cost = k, cost
    return best_k


def air_used_kg(log: RunLog) -> float:
    """Air drawn from the supply during the run, kg (both PMAs, net of back-flow)."""
    return float(log.air_used[-1] - log.air_used[0])


def air_used_g(log: RunLog) -> float:
    """Air drawn from the supply during the run, g."""
    return 1000.0 * air_used_kg(log)


def air_used_nl(log: RunLog) -> float:
    """Air drawn from the supply during the run, normal litres (0 degC, 101 325 Pa)."""
    return float(kg_to_normal_litres(air_used_kg(log)))


def count_reversals(duty: np.ndarray, deadband: float = REVERSAL_DEADBAND) -> int:
    """Sign changes of one duty series, ignoring samples with |u| <= `deadband`.

    A valve going fill -> closed -> exhaust is one reversal; fill -> closed -> fill is none.
    """
    duty = np.asarray(duty, float)
    signs = np.sign(duty[np.abs(duty) > deadband])
    return int(np.count_nonzero(signs[1:] != signs[:-1]))


def valve_reversals(log: RunLog, deadband: float = REVERSAL_DEADBAND) -> int:
    """Fill/exhaust reversals summed over both valves (see :func:`count_reversals`)."""
    return sum(count_reversals(log.duties[:, k], deadband) for k in range(log.duties.shape[1]))


def peak_pressure_bar(log: RunLog) -> float:
    """Highest PMA pressure of either muscle, bar gauge."""
    return float(np.max(log.pressures_bar))


def min_pressure_bar(log: RunLog) -> float:
    """Lowest PMA pressure of either muscle, bar gauge."""
    return float(np.min(log.pressures_bar))


def peak_cable_force_n(log: RunLog) -> float:
    """Highest cable tension of either cable, N."""
    return float(np.max(log.cable_forces))


def _tick_rows(values: np.ndarray) -> np.ndarray:
    """The rows of the controller ticks: every row but the final state (all when only one)."""
    return values[:-1] if len(values) > 1 else values


def duty_saturation_fractions(log: RunLog, threshold: float = SATURATION_DUTY) -> np.ndarray:
    """Fraction of ticks where each valve's duty has |u| >= `threshold`, one per valve (flexor, extensor)."""
    duties = np.abs(_tick_rows(np.asarray(log.duties, float)))
    return np.mean(duties >= threshold, axis=0)


def duty_saturation_fraction(log: RunLog, threshold: float = SATURATION_DUTY) -> float:
    """Fraction of ticks where either valve's duty has |u| >= `threshold` (a valve fully open)."""
    duties = np.abs(_tick_rows(np.asarray(log.duties, float)))
    return float(np.mean(np.any(duties >= threshold, axis=1)))


def pressure_at_supply_fraction(log: RunLog, supply_pressure_bar: float,
                                margin: float = PRESSURE_LIMIT_MARGIN_BAR) -> float:
    """Fraction of ticks where either PMA is within `margin` bar of `supply_pressure_bar` (or above it)."""
    if not (isinstance(supply_pressure_bar, (int, float)) and math.isfinite(supply_pressure_bar)
            and supply_pressure_bar > 0.0):
        raise ValueError(f"supply_pressure_bar = {supply_pressure_bar!r} is outside the allowed range (0, inf) bar")
    pressures = _tick_rows(np.asarray(log.pressures_bar, float))
    return float(np.mean(np.any(pressures >= supply_pressure_bar - margin, axis=1)))


def pressure_at_atmosphere_fraction(log: RunLog, margin: float = PRESSURE_LIMIT_MARGIN_BAR) -> float:
    """Fraction of ticks where either PMA is within `margin` bar of 0 bar gauge (or below it)."""
    pressures = _tick_rows(np.asarray(log.pressures_bar, float))
    return float(np.mean(np.any(pressures <= margin, axis=1)))


def tick_times_us(log: RunLog) -> np.ndarray:
    """Controller compute time per tick, microsecond (the final row, no call, excluded)."""
    return 1e6 * np.asarray(log.compute_time[:-1] if len(log.compute_time) > 1 else log.compute_time)


def compute_metrics(log: RunLog, supply_pressure_bar: float | None = None, **labels: Any) -> dict[str, Any]:
    """Every metric of the module's table as plain JSON-ready values, after `labels`
    (e.g. ``scenario=..., controller=...``).

    `supply_pressure_bar` (bar gauge, the plant's ``TwinParams.supply_pressure_bar``) is
    needed for `pressure_at_supply_fraction` (NaN without it) and is recorded.
    """
    ticks = tick_times_us(log)
    saturation = duty_saturation_fractions(log)
    at_supply = math.nan if supply_pressure_bar is None else pressure_at_supply_fraction(log, supply_pressure_bar)
    record: dict[str, Any] = dict(labels)
    record.update({
        "duration_s": float(log.time[-1] - log.time[0]),
        "rmse_deg": rmse_deg(log),
        "rmse_second_half_deg": rmse_deg(log, start=float(log.time[0] + 0.5 * (log.time[-1] - log.time[0]))),
        "max_abs_error_deg": max_abs_error_deg(log),
        "mean_error_deg": mean_error_deg(log),
        "phase_lag_s": phase_lag_s(log),
        "air_used_g": air_used_g(log),
        "air_used_nl": air_used_nl(log),
        "valve_reversals": valve_reversals(log),
        "peak_pressure_bar": peak_pressure_bar(log),
        "min_pressure_bar": min_pressure_bar(log),
        "supply_pressure_bar": math.nan if supply_pressure_bar is None else float(supply_pressure_bar),
        "duty_saturation_fraction": duty_saturation_fraction(log),
        "duty_saturation_fraction_flexor": float(saturation[0]),
        "duty_saturation_fraction_extensor": float(saturation[1]),
        "pressure_at_supply_fraction": at_supply,
        "pressure_at_atmosphere_fraction": pressure_at_atmosphere_fraction(log),
        "peak_cable_force_n": peak_cable_force_n(log),
        "min_cable_force_n": float(np.min(log.cable_forces)),
        "tick_mean_us": float(np.mean(ticks)),
        "tick_median_us": float(np.median(ticks)),
        "tick_p99_us": float(np.percentile(ticks, 99)),
        "tick_max_us": float(np.max(ticks)),
        "ticks": int(len(ticks)),
    })
    return record


def event_metrics(log: RunLog) -> dict[str, Any]:
    """The supervisor's events of a run as record fields (the table of the module's docstring)."""
    events = [{"time_s": float(e["time_s"]), "cause": str(e["cause"]), "values": dict(e.get("values", {})),
               "reaction": str(e["reaction"])} for e in log.events]
    return {"supervised": bool(log.supervised), "events": events, "event_count": len(events),
            "first_event_s": events[0]["time_s"] if events else math.nan,
            "first_event_cause": events[0]["cause"] if events else ""}
