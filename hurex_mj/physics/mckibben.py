"""A physical McKibben law for the DMSP-40-300N: Tondu-Lopez force, bladder elasticity, Maxwell-slip hysteresis.

Static force (Tondu and Lopez 2000, with a pressure-free bladder term):

    F = pi r0^2 P [a (1 - k eps)^2 - b] - (e1 eps + e2 eps^2 + e3 eps^3) - H

eps the contraction ratio (contraction / rest length, clamped to [0, max_contraction]:
the DMSP's 25 % end stop), P the gauge pressure in Pa, F in N and never below 0 (a cable
cannot push). The hysteresis force H comes from :data:`ELEMENTS` Maxwell-slip elements,
each a state w_i in [-1, 1] (the fraction of its slip force it carries):

    H = sum_i share_i (f0 + f1 P) w_i,    dw_i/dt = (d eps / dt) / slip_i unless saturated

i.e. element i sticks like a spring until the contraction has moved `slip_i` (ratio)
since the last reversal, then slides at its slip force share_i (f0 + f1 P): braid and
bladder friction (proportional to the pressure that presses them together) plus a
pressure-free part. w_i -> +1 while the muscle shortens: friction then lowers the pull.

At fixed contraction and hysteresis state the force is affine in pressure,
``F = gain * P + bias`` (:func:`gain`, :func:`bias`), as a MuJoCo actuator needs.

Like :mod:`hurex_mj.physics.pneumatic_kernel`, the kernel functions use only arithmetic
and ``math`` on floats and take every constant as an argument, so ``numba.njit`` compiles
them unchanged (tests/physics/test_mckibben.py does). :class:`McKibbenParams` holds the
constants with unit, range and source; ``params.kernel_args()`` gives them in order.
"""

from __future__ import annotations

import math
from dataclasses import astuple, dataclass, replace
from typing import Any

from hurex_mj.core.fields import Field, check_declared, declare

#: Number of Maxwell-slip elements, i.e. of hysteresis states (extra MuJoCo `act` elements) per PMA.
ELEMENTS = 3


# ---- kernel: plain scalar functions (numba-compilable) ----

def contraction_ratio(contraction_m: float, rest_length: float, max_ratio: float) -> float:
    """eps = contraction / rest length, clamped to [0, max_ratio] (the muscle's end stops)."""
    eps = contraction_m / rest_length
    return 0.0 if eps < 0.0 else (max_ratio if eps > max_ratio else eps)


def tondu_gain(eps: float, radius: float, a: float, b: float, k: float) -> float:
    """pi r0^2 [a (1 - k eps)^2 - b], N per Pa gauge: the Tondu-Lopez force per pressure."""
    u = 1.0 - k * eps
    return math.pi * radius * radius * (a * u * u - b)


def elastic_force(eps: float, e1: float, e2: float, e3: float) -> float:
    """Pressure-free bladder force that opposes contraction, N: e1 eps + e2 eps^2 + e3 eps^3."""
    return eps * (e1 + eps * (e2 + eps * e3))


def slip_state(w: float) -> float:
    """A Maxwell-slip state clamped to [-1, 1] (an explicit integrator may overshoot by one step)."""
    return 1.0 if w > 1.0 else (-1.0 if w < -1.0 else w)


def maxwell_slip_rate(w: float, contraction_rate: float, slip_ratio: float) -> float:
    """dw/dt of one element, 1/s, for contraction rate `contraction_rate` (ratio per s,
    i.e. (m/s) / rest length): it follows the motion over `slip_ratio` and stops at +-1."""
    v = contraction_rate / slip_ratio
    if (w >= 1.0 and v > 0.0) or (w <= -1.0 and v < 0.0):
        return 0.0
    return v


def hysteresis_weight(w0: float, w1: float, w2: float, share0: float, share1: float, share2: float) -> float:
    """sum_i share_i w_i (each w_i clamped): the hysteresis force per unit slip force, -1..1."""
    return share0 * slip_state(w0) + share1 * slip_state(w1) + share2 * slip_state(w2)


def gain(contraction_m: float, w0: float, w1: float, w2: float, rest_length: float, max_ratio: float,
         radius: float, a: float, b: float, k: float, f1: float,
         share0: float, share1: float, share2: float) -> float:
    """dF/dP at fixed contraction (m) and hysteresis state, N per Pa gauge."""
    eps = contraction_ratio(contraction_m, rest_length, max_ratio)
    return tondu_gain(eps, radius, a, b, k) - f1 * hysteresis_weight(w0, w1, w2, share0, share1, share2)


def bias(contraction_m: float, w0: float, w1: float, w2: float, rest_length: float, max_ratio: float,
         e1: float, e2: float, e3: float, f0: float, share0: float, share1: float, share2: float) -> float:
    """Force at zero gauge pressure (before the F >= 0 clip), N."""
    eps = contraction_ratio(contraction_m, rest_length, max_ratio)
    return -elastic_force(eps, e1, e2, e3) - f0 * hysteresis_weight(w0, w1, w2, share0, share1, share2)


def force(contraction_m: float, pressure_pa: float, w0: float, w1: float, w2: float, rest_length: float,
          max_ratio: float, radius: float, a: float, b: float, k: float, e1: float, e2: float, e3: float,
          f0: float, f1: float, share0: float, share1: float, share2: float) -> float:
    """Cable force, N (>= 0), at contraction (m), gauge pressure (Pa) and hysteresis state."""
    g = gain(contraction_m, w0, w1, w2, rest_length, max_ratio, radius, a, b, k, f1, share0, share1, share2)
    f = g * pressure_pa + bias(contraction_m, w0, w1, w2, rest_length, max_ratio, e1, e2, e3, f0,
                               share0, share1, share2)
    return f if f > 0.0 else 0.0


def pressure_for_force(contraction_m: float, force_n: float, w0: float, w1: float, w2: float, rest_length: float,
                       max_ratio: float, radius: float, a: float, b: float, k: float, e1: float, e2: float,
                       e3: float, f0: float, f1: float, share0: float, share1: float, share2: float) -> float:
    """Gauge pressure, Pa, that gives `force_n` N (> 0) at this contraction and state: (F - bias) / gain."""
    g = gain(contraction_m, w0, w1, w2, rest_length, max_ratio, radius, a, b, k, f1, share0, share1, share2)
    return (force_n - bias(contraction_m, w0, w1, w2, rest_length, max_ratio, e1, e2, e3, f0,
                           share0, share1, share2)) / g


# ---- parameters ----

def _param(default: float, unit: str, low: float, high: float, source: str, low_open: bool = False) -> Any:
    return declare(default, Field(unit, low, high, source, low_open=low_open))


_CALIBRATED = "calibrated by hurex_mj.identification.calibrate (residual: `hurex-mj identify pma` report)"
_ASSUMED_H = ("assumed: Festo states the DMSP is free of stick-slip (fibres embedded in the bladder), so "
              "friction is small; about 1 % of the 6 bar pull")


@dataclass(frozen=True)
class McKibbenParams:
    """Constants of the physical DMSP-40-300N law (field order = :func:`force`'s constants)."""

    rest_length: float = _param(0.300, "m", 0.0, 1.0, "DMSP-40-300N nominal length (paper 2.2)", low_open=True)
    max_ratio: float = _param(0.25, "-", 0.0, 1.0, "Festo DMSP datasheet: 25 % maximum contraction", low_open=True)
    radius: float = _param(0.020, "m", 0.0, 0.1, "DMSP-40: 40 mm inner diameter", low_open=True)
    a: float = _param(18.2574, "-", 0.0, 1e4, _CALIBRATED)
    b: float = _param(10.239, "-", -1e4, 1e4, _CALIBRATED)
    k: float = _param(0.780369, "-", -10.0, 10.0, _CALIBRATED)
    e1: float = _param(8084.85, "N", -1e6, 1e6, _CALIBRATED)
    e2: float = _param(-32210.3, "N", -1e6, 1e6, _CALIBRATED)
    e3: float = _param(34765.4, "N", -1e6, 1e6, _CALIBRATED)
    f0: float = _param(5.0, "N", 0.0, 1000.0, _ASSUMED_H + ": 5 N without pressure (bladder)")
    f1: float = _param(1.0e-4, "N/Pa", 0.0, 1e-2, _ASSUMED_H + ": 10 N per bar")
    share0: float = _param(0.2, "-", 0.0, 1.0, "assumed: three elements spread the slip (Lampaert 2002 style)")
    share1: float = _param(0.3, "-", 0.0, 1.0, "assumed, as share0")
    share2: float = _param(0.5, "-", 0.0, 1.0, "assumed, as share0")
    slip0: float = _param(0.002, "-", 0.0, 0.25, "assumed: slip after 0.2 % contraction (0.6 mm)", low_open=True)
    slip1: float = _param(0.006, "-", 0.0, 0.25, "assumed: slip after 0.6 % (1.8 mm)", low_open=True)
    slip2: float = _param(0.015, "-", 0.0, 0.25, "assumed: slip after 1.5 % (4.5 mm)", low_open=True)

    def __post_init__(self) -> None:
        check_declared(self, prefix="mckibben ")

    def kernel_args(self) -> tuple[float, ...]:
        """The constants of :func:`force` / :func:`pressure_for_force`, in order (rest_length ... share2)."""
        return astuple(self)[:14]

    def gain_args(self) -> tuple[float, ...]:
        """The constants of :func:`gain`: rest_length, max_ratio, radius, a, b, k, f1, share0-2."""
        return (self.rest_length, self.max_ratio, self.radius, self.a, self.b, self.k, self.f1,
                self.share0, self.share1, self.share2)

    def bias_args(self) -> tuple[float, ...]:
        """The constants of :func:`bias`: rest_length, max_ratio, e1, e2, e3, f0, share0-2."""
        return (self.rest_length, self.max_ratio, self.e1, self.e2, self.e3, self.f0,
                self.share0, self.share1, self.share2)

    @property
    def slips(self) -> tuple[float, float, float]:
        """Slip contraction ratio of each element (the `slip_ratio` of :func:`maxwell_slip_rate`)."""
        return self.slip0, self.slip1, self.slip2

    def force(self, contraction_m: float, pressure_pa: float, w: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> float:
        """Cable force, N, at contraction (m), gauge pressure (Pa), hysteresis state `w`."""
        return force(contraction_m, pressure_pa, *w, *self.kernel_args())

    def without_hysteresis(self) -> "McKibbenParams":
        """The same muscle without friction (f0 = f1 = 0): its static backbone."""
        return replace(self, f0=0.0, f1=0.0)
