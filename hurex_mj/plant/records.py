"""Hip trajectories and knee loads as records, and the one evaluator both backends run on them.

A record is a flat tuple of floats: a kind code (:mod:`hurex_mj.plant.layout`), then the
kind's parameters. The trajectory and load classes write theirs in ``native_record()``
and answer ``state()`` / ``torque()`` by evaluating it here (:class:`RecordedTrajectory`,
:class:`RecordedLoad`), the native backend compiles the same functions with numba and
evaluates the records it finds in the model's parameter vector: each kind's formula is
written once. The functions take any indexable of floats (`r`) and the record's start in it,
and use plain float arithmetic only (what numba compiles). A trajectory or load without a
record (a user's own ``state`` / ``torque``) is evaluated by the Python control callback.
"""

from __future__ import annotations

import math
from typing import Any

from hurex_mj.core.interpolation import hermite_segment
from hurex_mj.plant import layout as L


# ---- hip trajectories ----
def hip_derivatives(r, start, t):
    """(angle rad, velocity rad/s, acceleration rad/s^2, jerk rad/s^3) of the hip record at `start`
    at time `t` s (a sampled trajectory has no jerk: NaN)."""
    kind = r[start]
    if kind == L.HIP_CONSTANT:
        return r[start + 1], 0.0, 0.0, 0.0
    if kind == L.HIP_SINE:  # offset + amplitude sin(2 pi t / period + phase)
        amplitude, period, offset, phase = r[start + 1], r[start + 2], r[start + 3], r[start + 4]
        w = 2.0 * math.pi / period
        s, c = math.sin(w * t + phase), math.cos(w * t + phase)
        a = amplitude
        return offset + a * s, a * w * c, -a * w * w * s, -a * w ** 3 * c
    if kind == L.HIP_FOURIER:  # a0 + sum_k a_k cos(k w (t + offset)) + b_k sin(k w (t + offset))
        period, a0, time_offset, n = r[start + 1], r[start + 2], r[start + 3], int(r[start + 4])
        w = 2.0 * math.pi / period
        angle, velocity, acceleration, jerk = a0, 0.0, 0.0, 0.0
        for k in range(1, n + 1):
            a, b = r[start + 4 + k], r[start + 4 + n + k]
            kw = k * w
            c, s = math.cos(kw * (t + time_offset)), math.sin(kw * (t + time_offset))
            angle += a * c + b * s
            velocity += kw * (b * c - a * s)
            acceleration -= kw * kw * (a * c + b * s)
            jerk -= kw ** 3 * (b * c - a * s)
        return angle, velocity, acceleration, jerk
    angle, velocity, acceleration = _sampled_state(r, start, t)
    return angle, velocity, acceleration, math.nan


def hip_state(r, start, t):
    """(angle rad, velocity rad/s, acceleration rad/s^2) of the hip record at `start` at time `t` s."""
    angle, velocity, acceleration, _ = hip_derivatives(r, start, t)
    return angle, velocity, acceleration


def _sampled_state(r, start, t):
    """Cubic Hermite through samples held beyond the ends: [kind, n, times, angles, slopes]."""
    n = int(r[start + 1])
    times, angles, slopes = start + 2, start + 2 + n, start + 2 + 2 * n
    if t <= r[times]:
        return r[angles], 0.0, 0.0
    if t >= r[times + n - 1]:
        return r[angles + n - 1], 0.0, 0.0
    lo, hi = 0, n  # numpy.searchsorted(times, t) (side "left"): the first index whose time is >= t
    while lo < hi:
        mid = (lo + hi) // 2
        if r[times + mid] < t:
            lo = mid + 1
        else:
            hi = mid
    i = lo - 1
    h = r[times + i + 1] - r[times + i]
    s = (t - r[times + i]) / h
    return hermite_segment(s, h, r[angles + i], r[angles + i + 1], r[slopes + i] * h, r[slopes + i + 1] * h)


# ---- knee loads ----
def pulse_torque(r, at, t):
    """A torque pulse from [start s, duration s, peak N m, shape code] at `at`, N m."""
    start, duration, peak, shape = r[at], r[at + 1], r[at + 2], r[at + 3]
    u = (t - start) / duration
    if u < 0.0 or u > 1.0:
        return 0.0
    if shape == 0.0:  # half sine
        return peak * math.sin(math.pi * u)
    if shape == 1.0:  # rectangle
        return peak
    if shape == 2.0:  # triangle
        return peak * (1.0 - abs(2.0 * u - 1.0))
    return peak * 0.5 * (1.0 - math.cos(2.0 * math.pi * u))  # raised cosine


def spasticity_torque(gain, threshold, knee_velocity):
    """-gain (|v| - threshold) sign(v) N m above `threshold` rad/s, else 0."""
    excess = abs(knee_velocity) - threshold
    if excess <= 0.0:
        return 0.0
    return -gain * excess if knee_velocity > 0.0 else gain * excess


def patient_passive_torque(r, at, knee, knee_velocity):
    """Passive tissue and end stops of a patient record's [k, rest, c, A_ext, s_ext, theta_flex,
    A_flex, s_flex] at `at`, N m."""
    k, rest, c = r[at], r[at + 1], r[at + 2]
    a_ext, s_ext, th_flex, a_flex, s_flex = r[at + 3], r[at + 4], r[at + 5], r[at + 6], r[at + 7]
    return (-k * (knee - rest) - c * knee_velocity + a_ext * math.exp(-knee / s_ext)
            - a_flex * math.exp((knee - th_flex) / s_flex))


def load_torque(r, at, t, knee, knee_velocity):
    """(torque N m, index of the next record) of the load record at `at`."""
    kind = r[at]
    if kind == L.LOAD_PULSE:
        return pulse_torque(r, at + 1, t), at + 5
    if kind == L.LOAD_CONSTANT:
        torque, start, stop = r[at + 1], r[at + 2], r[at + 3]
        return (torque if start <= t < stop else 0.0), at + 4
    if kind == L.LOAD_SINE:
        amplitude, period, start = r[at + 1], r[at + 2], r[at + 3]
        if t < start:
            return 0.0, at + 4
        return amplitude * math.sin(2.0 * math.pi * (t - start) / period), at + 4
    if kind == L.LOAD_SPASTICITY:
        return spasticity_torque(r[at + 1], r[at + 2], knee_velocity), at + 3
    # patient: [passive (8 words), has_spasticity, gain, threshold, n, n pulses]
    total = patient_passive_torque(r, at + 1, knee, knee_velocity)
    if r[at + 9] != 0.0:
        total += spasticity_torque(r[at + 10], r[at + 11], knee_velocity)
    n = int(r[at + 12])
    for j in range(n):
        total += pulse_torque(r, at + 13 + 4 * j, t)
    return total, at + 13 + 4 * n


def knee_loads_torque(r, at, count, t, knee, knee_velocity):
    """Sum of the `count` load records from `at`, N m (in their order)."""
    total = 0.0
    for _ in range(count):
        torque, at = load_torque(r, at, t, knee, knee_velocity)
        total += torque
    return total


#: Every function of this module, in the order numba must register them (callees first).
FUNCTIONS = (_sampled_state, hip_derivatives, hip_state, pulse_torque, spasticity_torque, patient_passive_torque,
             load_torque, knee_loads_torque)


# ---- the classes' side: state() / torque() from their own record ----
def own_record(obj: Any) -> tuple[float, ...]:
    """`obj`'s record as floats (made once per object: the objects are frozen)."""
    record = obj.__dict__.get("_record")
    if record is None:
        record = tuple(float(v) for v in obj.native_record())
        obj.__dict__["_record"] = record  # a cache, not a field: equality and the dataclass fields ignore it
    return record


class RecordedTrajectory:
    """Base of the hip trajectories described by a record: ``state`` / ``derivatives`` evaluate it."""

    def state(self, t: float) -> tuple[float, float, float]:
        """(angle rad, velocity rad/s, acceleration rad/s^2) at time t s."""
        return hip_state(own_record(self), 0, t)


class RecordedLoad:
    """Base of the knee loads described by a record: ``torque`` evaluates it."""

    def torque(self, t: float, knee: float, knee_velocity: float) -> float:
        """Knee torque, N m, + = flexion."""
        return load_torque(own_record(self), 0, t, knee, knee_velocity)[0]
