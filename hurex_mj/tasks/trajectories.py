"""Time trajectories with analytic derivatives: hip inputs and knee references.

Every trajectory answers ``state(t) -> (angle, velocity, acceleration)`` in rad, rad/s,
rad/s^2 as plain floats (the hip's is evaluated inside MuJoCo's step); the analytic ones
also answer ``derivatives(t) -> (angle, velocity, acceleration, jerk)`` (jerk in rad/s^3,
needed by the model-based feed-forward for the force rate). ``sample(trajectory, times)``
evaluates one on an array of times. Angles are in the twin's convention (see
:mod:`hurex_mj.core.conventions`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, Sequence

import numpy as np

from hurex_mj.core.fields import check_number


class Trajectory(Protocol):
    def state(self, t: float) -> tuple[float, float, float]:
        """(angle rad, velocity rad/s, acceleration rad/s^2) at time t s."""
        ...


class SmoothTrajectory(Trajectory, Protocol):
    def derivatives(self, t: float) -> tuple[float, float, float, float]:
        """(angle rad, velocity rad/s, acceleration rad/s^2, jerk rad/s^3) at time t s."""
        ...


def sample(trajectory: Trajectory, times: Sequence[float]) -> np.ndarray:
    """Evaluate a trajectory at `times` (s): array of shape (len(times), 3)."""
    return np.array([trajectory.state(float(t)) for t in times])


@dataclass(frozen=True)
class Constant:
    """A constant angle, rad."""

    angle: float = 0.0

    def state(self, t: float) -> tuple[float, float, float]:
        return self.angle, 0.0, 0.0

    def derivatives(self, t: float) -> tuple[float, float, float, float]:
        return self.angle, 0.0, 0.0, 0.0


@dataclass(frozen=True)
class Sine:
    """offset + amplitude sin(2 pi t / period + phase); rad, s, rad."""

    amplitude: float
    period: float
    offset: float = 0.0
    phase: float = 0.0

    def __post_init__(self) -> None:
        check_number("period", self.period, 0.0, unit="s", low_open=True)

    def state(self, t: float) -> tuple[float, float, float]:
        return self.derivatives(t)[:3]

    def derivatives(self, t: float) -> tuple[float, float, float, float]:
        w = 2.0 * math.pi / self.period
        s, c = math.sin(w * t + self.phase), math.cos(w * t + self.phase)
        a = self.amplitude
        return self.offset + a * s, a * w * c, -a * w * w * s, -a * w ** 3 * c


@dataclass(frozen=True)
class Fourier:
    """Periodic a0 + sum_k (a_k cos(k w t) + b_k sin(k w t)), w = 2 pi / period; rad.

    ``time_offset`` shifts the phase: the value at t is the series at t + time_offset.
    """

    period: float
    a0: float
    cos_coefficients: tuple[float, ...]
    sin_coefficients: tuple[float, ...]
    time_offset: float = 0.0

    def __post_init__(self) -> None:
        check_number("period", self.period, 0.0, unit="s", low_open=True)
        if len(self.cos_coefficients) != len(self.sin_coefficients):
            raise ValueError("cos_coefficients and sin_coefficients must have the same length")

    def state(self, t: float) -> tuple[float, float, float]:
        return self.derivatives(t)[:3]

    def derivatives(self, t: float) -> tuple[float, float, float, float]:
        w = 2.0 * math.pi / self.period
        angle, velocity, acceleration, jerk = self.a0, 0.0, 0.0, 0.0
        for k, (a, b) in enumerate(zip(self.cos_coefficients, self.sin_coefficients), start=1):
            kw = k * w
            c, s = math.cos(kw * (t + self.time_offset)), math.sin(kw * (t + self.time_offset))
            angle += a * c + b * s
            velocity += kw * (b * c - a * s)
            acceleration -= kw * kw * (a * c + b * s)
            jerk -= kw ** 3 * (b * c - a * s)
        return angle, velocity, acceleration, jerk


@dataclass(frozen=True)
class Sampled:
    """Cubic Hermite interpolation of samples (times s, angles rad), held beyond the ends.

    Slopes at the knots are central differences (one-sided at the ends), so the angle
    and velocity are continuous and the acceleration is piecewise linear.
    """

    times: tuple[float, ...]
    angles: tuple[float, ...]

    def __post_init__(self) -> None:
        t = np.asarray(self.times, float)
        if len(t) < 2 or len(t) != len(self.angles) or np.any(np.diff(t) <= 0):
            raise ValueError("times must be at least two strictly increasing values, one per angle")
        if not np.all(np.isfinite(self.angles)):
            raise ValueError("angles must be finite (rad)")
        object.__setattr__(self, "_slopes", tuple(np.gradient(np.asarray(self.angles, float), t)))

    def state(self, t: float) -> tuple[float, float, float]:
        times, angles, slopes = self.times, self.angles, self._slopes  # type: ignore[attr-defined]
        if t <= times[0]:
            return angles[0], 0.0, 0.0
        if t >= times[-1]:
            return angles[-1], 0.0, 0.0
        i = int(np.searchsorted(times, t)) - 1
        h = times[i + 1] - times[i]
        s = (t - times[i]) / h
        p0, p1, m0, m1 = angles[i], angles[i + 1], slopes[i] * h, slopes[i + 1] * h
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        d00, d10, d01, d11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
        a00, a10, a01, a11 = 12 * s - 6, 6 * s - 4, -12 * s + 6, 6 * s - 2
        angle = h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1
        velocity = (d00 * p0 + d10 * m0 + d01 * p1 + d11 * m1) / h
        acceleration = (a00 * p0 + a10 * m0 + a01 * p1 + a11 * m1) / h**2
        return angle, velocity, acceleration
