"""Discrete measurement filters for the controllers (plain Python floats, explicit state).

| class | input | output | use |
|---|---|---|---|
| :class:`LowPass` | x_k | first-order low-pass y_k | smoothing a reading |
| :class:`FilteredDifference` | x_k | (x_k - x_{k-1}) / T through a first-order low-pass | the naive velocity estimate, for comparison |
| :class:`TrackingFilter` | angle z_k (+ optional known acceleration) | angle and velocity estimates | the knee estimator of the controllers |

All are exact discretisations of their continuous prototypes at the sample time T, so
their step responses have closed forms (tested in ``tests/controllers/test_controllers.py``).

Why a tracking filter rather than a differentiated, low-passed angle: a first-order
low-pass of the angle lags a ramp by its time constant, and a filtered difference
amplifies encoder noise by 1/T before filtering it (0.5 deg noise at 100 Hz is 50 deg/s
of raw velocity noise); both make the impedance loop push the valves around (chatter,
wasted air). The tracking filter (a discrete alpha-beta observer of a double
integrator) follows a ramp with zero lag at any bandwidth, and, given the acceleration it
should expect (the reference's), follows any trajectory of that acceleration with zero
lag, so its bandwidth can be set low for noise without adding tracking error.
"""

from __future__ import annotations

import cmath
import math

from hurex_mj.core.fields import Field

#: A positive number (bandwidths, damping ratios, time constants).
_POSITIVE = Field("", 0.0, math.inf, low_open=True)


class LowPass:
    """y' = (x - y) / tau, discretised exactly for an input held over each sample:
    y_k = y_{k-1} + a (x_k - y_{k-1}), a = 1 - exp(-T / tau).

    The state starts at `initial`; ``initial=None`` starts it at the first input (no
    start-up transient).
    """

    def __init__(self, time_constant: float, sample_time: float, initial: float | None = 0.0) -> None:
        self.time_constant = _POSITIVE.check("time_constant", time_constant)
        self.sample_time = _POSITIVE.check("sample_time", sample_time)
        self.gain = 1.0 - math.exp(-self.sample_time / self.time_constant)
        self.initial = initial
        self.reset()

    def reset(self) -> None:
        self.value = self.initial

    def update(self, x: float) -> float:
        y = self.value
        y = x if y is None else y + self.gain * (x - y)
        self.value = y
        return y


class FilteredDifference:
    """Backward difference (x_k - x_{k-1}) / T through a :class:`LowPass` of `time_constant` s.

    The first sample gives 0 (no difference yet).
    """

    def __init__(self, time_constant: float, sample_time: float) -> None:
        self.sample_time = _POSITIVE.check("sample_time", sample_time)
        self._filter = LowPass(time_constant, sample_time, initial=0.0)
        self.reset()

    def reset(self) -> None:
        self._filter.reset()
        self._previous: float | None = None
        self.value = 0.0

    def update(self, x: float) -> float:
        previous, self._previous = self._previous, x
        raw = 0.0 if previous is None else (x - previous) / self.sample_time
        self.value = self._filter.update(raw)
        return self.value


def tracking_gains(bandwidth: float, damping: float, sample_time: float) -> tuple[float, float]:
    """(alpha, beta) of the alpha-beta filter whose estimation error has the discrete poles
    exp(s T) of s^2 + 2 damping bandwidth s + bandwidth^2.

    The error dynamics of the filter below are e_{k+1} = M e_k with
    M = [[1 - alpha, (1 - alpha) T], [-beta / T, 1 - beta]], whose characteristic
    polynomial is z^2 - (2 - alpha - beta) z + (1 - alpha).
    """
    _POSITIVE.check("bandwidth", bandwidth)
    _POSITIVE.check("damping", damping)
    root = cmath.sqrt(damping * damping - 1.0)
    s1, s2 = bandwidth * (-damping + root), bandwidth * (-damping - root)
    pole_sum = (cmath.exp(s1 * sample_time) + cmath.exp(s2 * sample_time)).real
    pole_product = math.exp(-2.0 * damping * bandwidth * sample_time)
    alpha = 1.0 - pole_product
    beta = 2.0 - alpha - pole_sum
    return alpha, beta


class TrackingFilter:
    """Angle and velocity from angle samples: a discrete alpha-beta observer.

    At each update with measurement z and expected acceleration a (default 0):

        predict  theta = theta + T omega + T^2/2 a_p,  omega = omega + T a_v
        correct  r = z - theta,  theta += alpha r,  omega += (beta / T) r

    with a_v = (a_prev + a)/2 and a_p = (2 a_prev + a)/3, exact for an acceleration that
    varies linearly over the sample. `bandwidth` (rad/s) and `damping` place the poles of
    the estimation error (see :func:`tracking_gains`). The first update sets theta = z and
    omega = `initial_velocity`.
    """

    def __init__(self, bandwidth: float, sample_time: float, damping: float = 1.0,
                 initial_velocity: float = 0.0) -> None:
        self.sample_time = _POSITIVE.check("sample_time", sample_time)
        self.bandwidth = _POSITIVE.check("bandwidth", bandwidth)
        self.damping = _POSITIVE.check("damping", damping)
        self.alpha, self.beta = tracking_gains(bandwidth, damping, self.sample_time)
        self.initial_velocity = float(initial_velocity)
        self.reset()

    def reset(self) -> None:
        self.angle = 0.0
        self.velocity = self.initial_velocity
        self._acceleration = 0.0
        self._started = False

    def update(self, z: float, acceleration: float = 0.0) -> tuple[float, float]:
        if not self._started:
            self._started = True
            self.angle, self._acceleration = z, acceleration
            return z, self.velocity
        t = self.sample_time
        a0, self._acceleration = self._acceleration, acceleration
        theta = self.angle + t * self.velocity + t * t * (2.0 * a0 + acceleration) / 6.0
        omega = self.velocity + 0.5 * t * (a0 + acceleration)
        residual = z - theta
        self.angle = theta + self.alpha * residual
        self.velocity = omega + self.beta / t * residual
        return self.angle, self.velocity


__all__ = ["LowPass", "FilteredDifference", "TrackingFilter", "tracking_gains"]
