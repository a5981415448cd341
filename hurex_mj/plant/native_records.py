"""The hip trajectories and knee loads of the compiled control callback, evaluated from their records.

Each function computes what the Python object computes (``state`` of
:mod:`hurex_mj.tasks.trajectories` and :class:`hurex_mj.plant.hip.Constant`, ``torque`` of
:mod:`hurex_mj.plant.disturbances` and :class:`hurex_mj.plant.patient.PatientKnee`) with
the same float operations in the same order, from the record the object wrote into the
model's parameter vector (:mod:`hurex_mj.plant.layout`). Importing this module imports numba.
"""

from __future__ import annotations

import math

import numba
from numba.extending import register_jitable

from hurex_mj.core.interpolation import hermite_segment
from hurex_mj.plant import layout as L
from hurex_mj.plant.native_memory import _get

_jit = numba.njit(cache=True, nogil=True)
register_jitable(hermite_segment)  # compiled from its own source, as the Python trajectory calls it


# ---- hip trajectory and knee loads, from their records (layout.hip_record / load_records) ----
@_jit
def hip_state(p, start, t):
    """(angle rad, velocity rad/s, acceleration rad/s^2) of the hip record at `start`, as the
    Python trajectories compute them (hurex_mj.tasks.trajectories, hurex_mj.plant.hip)."""
    kind = _get(p, start)
    if kind == L.HIP_CONSTANT:
        return _get(p, start + 1), 0.0, 0.0
    if kind == L.HIP_SINE:
        amplitude, period, offset, phase = _get(p, start + 1), _get(p, start + 2), _get(p, start + 3), _get(p, start + 4)
        w = 2.0 * math.pi / period
        s, c = math.sin(w * t + phase), math.cos(w * t + phase)
        a = amplitude
        return offset + a * s, a * w * c, -a * w * w * s
    if kind == L.HIP_FOURIER:
        period, a0, time_offset, n = _get(p, start + 1), _get(p, start + 2), _get(p, start + 3), int(_get(p, start + 4))
        w = 2.0 * math.pi / period
        angle, velocity, acceleration = a0, 0.0, 0.0
        for k in range(1, n + 1):
            a, b = _get(p, start + 4 + k), _get(p, start + 4 + n + k)
            kw = k * w
            c, s = math.cos(kw * (t + time_offset)), math.sin(kw * (t + time_offset))
            angle += a * c + b * s
            velocity += kw * (b * c - a * s)
            acceleration -= kw * kw * (a * c + b * s)
        return angle, velocity, acceleration
    return _sampled_state(p, start, t)


@_jit
def _sampled_state(p, start, t):
    """Cubic Hermite of hurex_mj.tasks.trajectories.Sampled: [kind, n, times, angles, slopes]."""
    n = int(_get(p, start + 1))
    times, angles, slopes = start + 2, start + 2 + n, start + 2 + 2 * n
    if t <= _get(p, times):
        return _get(p, angles), 0.0, 0.0
    if t >= _get(p, times + n - 1):
        return _get(p, angles + n - 1), 0.0, 0.0
    j = 0  # numpy.searchsorted(times, t) (side "left"): the first index whose time is >= t
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) // 2
        if _get(p, times + mid) < t:
            lo = mid + 1
        else:
            hi = mid
    j = lo
    i = j - 1
    h = _get(p, times + i + 1) - _get(p, times + i)
    s = (t - _get(p, times + i)) / h
    return hermite_segment(s, h, _get(p, angles + i), _get(p, angles + i + 1), _get(p, slopes + i) * h,
                           _get(p, slopes + i + 1) * h)


@_jit
def _pulse(p, at, t):
    """TorquePulse.torque from [start, duration, peak, shape] at `at`, N m."""
    start, duration, peak, shape = _get(p, at), _get(p, at + 1), _get(p, at + 2), _get(p, at + 3)
    u = (t - start) / duration
    if u < 0.0 or u > 1.0:
        return 0.0
    if shape == 0.0:
        return peak * math.sin(math.pi * u)
    if shape == 1.0:
        return peak
    if shape == 2.0:
        return peak * (1.0 - abs(2.0 * u - 1.0))
    return peak * 0.5 * (1.0 - math.cos(2.0 * math.pi * u))


@_jit
def _spasticity(gain, threshold, knee_velocity):
    excess = abs(knee_velocity) - threshold
    if excess <= 0.0:
        return 0.0
    return -gain * excess if knee_velocity > 0.0 else gain * excess


@_jit
def load_torque(p, at, t, knee, knee_velocity):
    """(torque N m, index of the next record) of the load record at `at`."""
    kind = _get(p, at)
    if kind == L.LOAD_PULSE:
        return _pulse(p, at + 1, t), at + 5
    if kind == L.LOAD_CONSTANT:
        torque, start, stop = _get(p, at + 1), _get(p, at + 2), _get(p, at + 3)
        return (torque if start <= t < stop else 0.0), at + 4
    if kind == L.LOAD_SINE:
        amplitude, period, start = _get(p, at + 1), _get(p, at + 2), _get(p, at + 3)
        if t < start:
            return 0.0, at + 4
        return amplitude * math.sin(2.0 * math.pi * (t - start) / period), at + 4
    if kind == L.LOAD_SPASTICITY:
        return _spasticity(_get(p, at + 1), _get(p, at + 2), knee_velocity), at + 3
    # patient: [k, rest, c, A_ext, s_ext, theta_flex, A_flex, s_flex, has_spasticity, gain, threshold, n, pulses]
    k, rest, c = _get(p, at + 1), _get(p, at + 2), _get(p, at + 3)
    a_ext, s_ext, th_flex, a_flex, s_flex = (_get(p, at + 4), _get(p, at + 5), _get(p, at + 6), _get(p, at + 7),
                                             _get(p, at + 8))
    total = (-k * (knee - rest) - c * knee_velocity + a_ext * math.exp(-knee / s_ext)
             - a_flex * math.exp((knee - th_flex) / s_flex))
    if _get(p, at + 9) != 0.0:
        total += _spasticity(_get(p, at + 10), _get(p, at + 11), knee_velocity)
    n = int(_get(p, at + 12))
    for j in range(n):
        total += _pulse(p, at + 13 + 4 * j, t)
    return total, at + 13 + 4 * n


