"""Time trajectories with analytic derivatives: hip inputs and knee references.

Every trajectory answers ``state(t) -> (angle, velocity, acceleration)`` in rad, rad/s,
rad/s^2 as plain floats (the hip's is evaluated inside MuJoCo's step; :class:`Sine`,
:class:`Fourier` and :class:`Sampled` evaluate their record with
:mod:`hurex_mj.plant.records`, the same code the compiled callbacks run); the analytic ones
also answer ``derivatives(t) -> (angle, velocity, acceleration, jerk)`` (jerk in rad/s^3,
needed by the model-based feed-forward for the force rate). ``sample(trajectory, times)``
evaluates one on an array of times. Angles are in the twin's convention (see
:mod:`hurex_mj.core.conventions`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from hurex_mj.core.fields import InputError, check_number
from hurex_mj.plant import layout
from hurex_mj.plant.hip import Constant, Trajectory
from hurex_mj.plant.records import RecordedTrajectory, hip_derivatives, own_record


def sample(trajectory: Trajectory, times: Sequence[float]) -> np.ndarray:
    """Evaluate a trajectory at `times` (s): array of shape (len(times), 3)."""
    return np.array([trajectory.state(float(t)) for t in times])


@dataclass(frozen=True)
class Sine(RecordedTrajectory):
    """offset + amplitude sin(2 pi t / period + phase); rad, s, rad."""

    amplitude: float
    period: float
    offset: float = 0.0
    phase: float = 0.0

    def __post_init__(self) -> None:
        check_number("period", self.period, 0.0, unit="s", low_open=True)

    def native_record(self) -> tuple[float, ...]:
        """This trajectory's record (:mod:`hurex_mj.plant.records`), which ``state`` evaluates."""
        return (layout.HIP_SINE, self.amplitude, self.period, self.offset, self.phase)

    def derivatives(self, t: float) -> tuple[float, float, float, float]:
        return hip_derivatives(own_record(self), 0, t)


@dataclass(frozen=True)
class Fourier(RecordedTrajectory):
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
            raise InputError("cos_coefficients and sin_coefficients must have the same length")

    def scaled(self, factor: float, *, about_mean: bool = False) -> "Fourier":
        """The series times `factor` (every coefficient), or with `about_mean` only its
        excursion about the mean a0 (the harmonics)."""
        return Fourier(period=self.period, a0=self.a0 if about_mean else factor * self.a0,
                       cos_coefficients=tuple(factor * a for a in self.cos_coefficients),
                       sin_coefficients=tuple(factor * b for b in self.sin_coefficients),
                       time_offset=self.time_offset)

    def native_record(self) -> tuple[float, ...]:
        """This trajectory's record (:mod:`hurex_mj.plant.records`), which ``state`` evaluates."""
        return (layout.HIP_FOURIER, self.period, self.a0, self.time_offset, len(self.cos_coefficients),
                *self.cos_coefficients, *self.sin_coefficients)

    def derivatives(self, t: float) -> tuple[float, float, float, float]:
        return hip_derivatives(own_record(self), 0, t)


@dataclass(frozen=True)
class Sampled(RecordedTrajectory):
    """Cubic Hermite interpolation of samples (times s, angles rad), held beyond the ends.

    Slopes at the knots are central differences (one-sided at the ends), so the angle
    and velocity are continuous and the acceleration is piecewise linear.
    """

    times: tuple[float, ...]
    angles: tuple[float, ...]

    def __post_init__(self) -> None:
        t = np.asarray(self.times, float)
        if len(t) < 2 or len(t) != len(self.angles) or np.any(np.diff(t) <= 0):
            raise InputError("times must be at least two strictly increasing values, one per angle")
        if not np.all(np.isfinite(self.angles)):
            raise InputError("angles must be finite (rad)")
        object.__setattr__(self, "_slopes", tuple(np.gradient(np.asarray(self.angles, float), t)))

    def native_record(self) -> tuple[float, ...]:
        """This trajectory's record (:mod:`hurex_mj.plant.records`), which ``state`` evaluates."""
        return (layout.HIP_SAMPLED, len(self.times), *self.times, *self.angles, *self._slopes)  # type: ignore[attr-defined]


@dataclass(frozen=True)
class SmoothStep:
    """A C3 step: start + height * s(tau), tau = (t - t0) / rise_time clipped to [0, 1],
    s = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7.

    Velocity, acceleration and jerk are zero at both ends and continuous, so the
    feed-forward (which needs the jerk for the force rate) sees no jump.
    """

    start: float
    height: float
    start_time: float
    rise_time: float

    def derivatives(self, t: float) -> tuple[float, float, float, float]:
        tau = (t - self.start_time) / self.rise_time
        if tau <= 0.0:
            return self.start, 0.0, 0.0, 0.0
        if tau >= 1.0:
            return self.start + self.height, 0.0, 0.0, 0.0
        t2 = tau * tau
        t3 = t2 * tau
        s = t2 * t2 * (35.0 - 84.0 * tau + 70.0 * t2 - 20.0 * t3)
        ds = t3 * (140.0 - 420.0 * tau + 420.0 * t2 - 140.0 * t3)
        dds = t2 * (420.0 - 1680.0 * tau + 2100.0 * t2 - 840.0 * t3)
        ddds = tau * (840.0 - 5040.0 * tau + 8400.0 * t2 - 4200.0 * t3)
        h, d = self.height, self.rise_time
        return self.start + h * s, h * ds / d, h * dds / d ** 2, h * ddds / d ** 3

    def state(self, t: float) -> tuple[float, float, float]:
        return self.derivatives(t)[:3]


@dataclass(frozen=True)
class Chirp:
    """offset + A sin(phi(t)), phi = 2 pi (f0 t + (f1 - f0) t^2 / (2 T)): frequency f0 at t = 0
    rising linearly to f1 at t = T (and on beyond T with the same law)."""

    amplitude: float
    offset: float
    start_frequency: float
    end_frequency: float
    sweep_time: float

    def derivatives(self, t: float) -> tuple[float, float, float, float]:
        rate = (self.end_frequency - self.start_frequency) / self.sweep_time
        phi = 2.0 * math.pi * (self.start_frequency * t + 0.5 * rate * t * t)
        dphi = 2.0 * math.pi * (self.start_frequency + rate * t)
        ddphi = 2.0 * math.pi * rate
        s, c, a = math.sin(phi), math.cos(phi), self.amplitude
        return (self.offset + a * s, a * c * dphi, a * (c * ddphi - s * dphi * dphi),
                -a * (c * dphi ** 3 + 3.0 * s * dphi * ddphi))

    def state(self, t: float) -> tuple[float, float, float]:
        return self.derivatives(t)[:3]


__all__ = ["Trajectory", "Constant", "Sine", "Fourier", "Sampled", "SmoothStep", "Chirp", "sample"]
