"""External knee torques (disturbances, patient effects) for ``KneeTwin(knee_loads=[...])``.

Every load answers ``torque(t, knee, knee_velocity) -> float`` in N m, positive = flexion
(the twin's convention, see :mod:`hurex_mj.core.conventions`). The twin calls it inside
MuJoCo's step, once per 1 ms timestep, so the methods use plain float arithmetic only
(no numpy) and the objects are frozen: a load has no mutable state.

| class | torque |
|---|---|
| :class:`TorquePulse` | one pulse of `peak` N m from `start` s for `duration` s; shape `half_sine`, `rectangle`, `triangle` or `raised_cosine` |
| :class:`ConstantTorque` | `torque` N m from `start` s on (until `stop` s, default forever) |
| :class:`SineTorque` | `amplitude` sin(2 pi (t - start) / `period`) N m from `start` s on (tremor-like) |
| :class:`Spasticity` | a velocity-dependent resistance `-gain * knee_velocity` N m above a speed `threshold` rad/s (the "catch" of a spastic limb) |

A spasm is modelled as a :class:`TorquePulse` (e.g. 8 N m extensor pulse of 0.3 s: a
negative `peak`, since + is flexion).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hurex_mj.core.fields import check_number

#: Pulse shapes of :class:`TorquePulse`.
PULSE_SHAPES = ("half_sine", "rectangle", "triangle", "raised_cosine")


def _check_finite(name: str, value: float, unit: str) -> None:
    check_number(name, value, unit=unit)


def _check_non_negative(name: str, value: float, unit: str, strict: bool = False) -> None:
    check_number(name, value, 0.0, math.inf, unit, low_open=strict)


@dataclass(frozen=True)
class TorquePulse:
    """One torque pulse: `peak` N m (+ = flexion) from `start` s lasting `duration` s.

    Shapes (u = (t - start) / duration in [0, 1]): ``half_sine`` peak sin(pi u),
    ``rectangle`` peak, ``triangle`` peak (1 - |2u - 1|), ``raised_cosine``
    peak (1 - cos(2 pi u)) / 2 (smooth at both ends). Zero outside the pulse.
    """

    start: float
    duration: float
    peak: float
    shape: str = "half_sine"

    def __post_init__(self) -> None:
        _check_non_negative("start", self.start, "s")
        _check_non_negative("duration", self.duration, "s", strict=True)
        _check_finite("peak", self.peak, "N m")
        if self.shape not in PULSE_SHAPES:
            raise ValueError(f"shape = {self.shape!r} is not one of {', '.join(PULSE_SHAPES)}")

    def torque(self, t: float, knee: float, knee_velocity: float) -> float:
        u = (t - self.start) / self.duration
        if u < 0.0 or u > 1.0:
            return 0.0
        shape = self.shape
        if shape == "half_sine":
            return self.peak * math.sin(math.pi * u)
        if shape == "rectangle":
            return self.peak
        if shape == "triangle":
            return self.peak * (1.0 - abs(2.0 * u - 1.0))
        return self.peak * 0.5 * (1.0 - math.cos(2.0 * math.pi * u))

    @property
    def end(self) -> float:
        """End time of the pulse, s."""
        return self.start + self.duration


@dataclass(frozen=True)
class ConstantTorque:
    """`torque` N m (+ = flexion) from `start` s until `stop` s (inf = forever)."""

    torque_nm: float
    start: float = 0.0
    stop: float = math.inf

    def __post_init__(self) -> None:
        _check_finite("torque_nm", self.torque_nm, "N m")
        _check_non_negative("start", self.start, "s")
        if not self.stop > self.start:
            raise ValueError(f"stop = {self.stop!r} s is outside the allowed range ({self.start:g}, inf] s")

    def torque(self, t: float, knee: float, knee_velocity: float) -> float:
        return self.torque_nm if self.start <= t < self.stop else 0.0


@dataclass(frozen=True)
class SineTorque:
    """`amplitude` sin(2 pi (t - start) / period) N m from `start` s on (tremor-like)."""

    amplitude: float
    period: float
    start: float = 0.0

    def __post_init__(self) -> None:
        _check_finite("amplitude", self.amplitude, "N m")
        _check_non_negative("period", self.period, "s", strict=True)
        _check_non_negative("start", self.start, "s")

    def torque(self, t: float, knee: float, knee_velocity: float) -> float:
        if t < self.start:
            return 0.0
        return self.amplitude * math.sin(2.0 * math.pi * (t - self.start) / self.period)


@dataclass(frozen=True)
class Spasticity:
    """Velocity-dependent resistance: -gain (|v| - threshold) sign(v) N m above `threshold` rad/s.

    A simple stand-in for the stretch reflex of a spastic limb: no torque at low
    speed, a viscous catch beyond it. `gain` in N m s/rad.
    """

    gain: float
    threshold: float = 0.0

    def __post_init__(self) -> None:
        _check_non_negative("gain", self.gain, "N m s/rad")
        _check_non_negative("threshold", self.threshold, "rad/s")

    def torque(self, t: float, knee: float, knee_velocity: float) -> float:
        excess = abs(knee_velocity) - self.threshold
        if excess <= 0.0:
            return 0.0
        return -self.gain * excess if knee_velocity > 0.0 else self.gain * excess
