"""Knee references (and the prescribed hip that goes with them) for the controllers.

Every reference answers ``sample(t) -> ReferenceSample`` with analytic angle, velocity,
acceleration and jerk of the knee and the hip's angle, velocity and acceleration (twin
convention, rad; see :mod:`hurex_mj.core.conventions`), and exposes

- ``duration``: the natural length of a run, s;
- ``hip``: the hip trajectory (a :mod:`hurex_mj.tasks.trajectories` object) to give to the twin,
  ``KneeTwin(hip=reference.hip)``, so that plant and controller see the same hip;
- ``knee``: the knee trajectory object (``derivatives(t)`` -> angle ... jerk).

| kind | class | default |
|---|---|---|
| ``sine`` | :class:`SineReference` | the paper's: 10 deg amplitude, 20 s period, about the hanging position, 3 cycles (60 s) |
| ``step`` | :class:`StepReference` | 10 deg step at 1 s, 0.5 s C3-smooth rise, held 3.5 s |
| ``chirp`` | :class:`ChirpReference` | 10 deg linear chirp 0.05 -> 0.5 Hz over 60 s |
| ``gait`` | :class:`GaitReference` | Olshen et al. (1989) mean hip and knee, 6-harmonic Fourier fit, 1.1 s stride, 10 strides |

User-facing angles are in degrees with a ``_deg`` suffix (hip as anatomical flexion,
knee offsets relative to the hanging position), times in s.
:func:`make_reference` builds one by name; a bad option raises ``ValueError`` naming the
option, its unit and its allowed range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from hurex_mj.core import conventions
from hurex_mj.tasks import gait
from hurex_mj.controllers.base import ReferenceSample
from hurex_mj.physics.params import TwinParams
from hurex_mj.core.fields import check_number
from hurex_mj.tasks.trajectories import Constant, Fourier, Sine

_DEG = math.pi / 180.0
#: Knee range the references must stay within: the nominal twin's joint limit, rad.
KNEE_LIMIT = TwinParams().knee_limit


def _check(name: str, value, low: float, high: float, unit: str, low_open: bool = False,
           high_open: bool = False) -> float:
    return check_number(name, value, low, high, unit, low_open=low_open, high_open=high_open)


def _check_knee_range(kind: str, low: float, high: float) -> None:
    if low < -KNEE_LIMIT or high > KNEE_LIMIT:
        raise ValueError(
            f"the {kind} reference spans knee angles {low / _DEG:.1f} to {high / _DEG:.1f} deg, outside the "
            f"twin's knee range [-{KNEE_LIMIT / _DEG:.1f}, {KNEE_LIMIT / _DEG:.1f}] deg: reduce the amplitude "
            "or the offset")


def _hip_from_option(hip_flexion_deg: float) -> float:
    _check("hip_flexion_deg", hip_flexion_deg, -60.0, 120.0, "deg")
    return conventions.hip_from_flexion(hip_flexion_deg)


class _Reference:
    """Common sampling: knee from ``self.knee.derivatives``, hip from ``self.hip``."""

    knee: object
    hip: object

    def sample(self, t: float) -> ReferenceSample:
        angle, velocity, acceleration, jerk = self.knee.derivatives(t)
        hip_angle, hip_velocity, hip_acceleration, hip_jerk = self.hip.derivatives(t)
        return ReferenceSample(angle=angle, velocity=velocity, acceleration=acceleration, jerk=jerk,
                               hip_angle=hip_angle, hip_velocity=hip_velocity,
                               hip_acceleration=hip_acceleration, hip_jerk=hip_jerk)


@dataclass(frozen=True)
class SineReference(_Reference):
    """theta_k = hanging + offset + A sin(2 pi t / period + phase), hip held still.

    The paper's experiment (section 5): 10 deg amplitude, 20 s period, three cycles,
    about the hanging position (theta_k + theta_h = 0).
    """

    amplitude_deg: float = 10.0
    period: float = 20.0
    cycles: float = 3.0
    offset_deg: float = 0.0
    phase_deg: float = 0.0
    hip_flexion_deg: float = 0.0
    knee: Sine = field(init=False, repr=False)
    hip: Constant = field(init=False, repr=False)

    def __post_init__(self) -> None:
        _check("amplitude_deg", self.amplitude_deg, 0.0, 80.0, "deg")
        _check("period", self.period, 0.0, 3600.0, "s", low_open=True)
        _check("cycles", self.cycles, 0.0, 1000.0, "cycles", low_open=True)
        _check("offset_deg", self.offset_deg, -80.0, 80.0, "deg")
        _check("phase_deg", self.phase_deg, -360.0, 360.0, "deg")
        theta_h = _hip_from_option(self.hip_flexion_deg)
        centre = conventions.hanging_knee(theta_h) + self.offset_deg * _DEG
        amplitude = self.amplitude_deg * _DEG
        _check_knee_range("sine", centre - amplitude, centre + amplitude)
        object.__setattr__(self, "knee", Sine(amplitude=amplitude, period=self.period, offset=centre,
                                              phase=self.phase_deg * _DEG))
        object.__setattr__(self, "hip", Constant(theta_h))

    @property
    def duration(self) -> float:
        return self.cycles * self.period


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
class StepReference(_Reference):
    """A smoothed step of the knee: from `initial_deg` to `initial_deg + amplitude_deg`
    (both relative to hanging), starting at `start_time` s, rising in `rise_time` s
    (C3 polynomial, see :class:`SmoothStep`), then held for `hold` s."""

    amplitude_deg: float = 10.0
    rise_time: float = 0.5
    start_time: float = 1.0
    hold: float = 3.5
    initial_deg: float = 0.0
    hip_flexion_deg: float = 0.0
    knee: SmoothStep = field(init=False, repr=False)
    hip: Constant = field(init=False, repr=False)

    def __post_init__(self) -> None:
        _check("amplitude_deg", self.amplitude_deg, -80.0, 80.0, "deg")
        _check("rise_time", self.rise_time, 0.0, 60.0, "s", low_open=True)
        _check("start_time", self.start_time, 0.0, 3600.0, "s")
        _check("hold", self.hold, 0.0, 3600.0, "s")
        _check("initial_deg", self.initial_deg, -80.0, 80.0, "deg")
        theta_h = _hip_from_option(self.hip_flexion_deg)
        start = conventions.hanging_knee(theta_h) + self.initial_deg * _DEG
        end = start + self.amplitude_deg * _DEG
        _check_knee_range("step", min(start, end), max(start, end))
        object.__setattr__(self, "knee", SmoothStep(start, end - start, self.start_time, self.rise_time))
        object.__setattr__(self, "hip", Constant(theta_h))

    @property
    def duration(self) -> float:
        return self.start_time + self.rise_time + self.hold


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


@dataclass(frozen=True)
class ChirpReference(_Reference):
    """A linear chirp of the knee about hanging + `offset_deg`: `amplitude_deg`, frequency
    from `start_frequency` to `end_frequency` Hz over `duration` s; hip held still."""

    amplitude_deg: float = 10.0
    start_frequency: float = 0.05
    end_frequency: float = 0.5
    duration: float = 60.0
    offset_deg: float = 0.0
    hip_flexion_deg: float = 0.0
    knee: Chirp = field(init=False, repr=False)
    hip: Constant = field(init=False, repr=False)

    def __post_init__(self) -> None:
        _check("amplitude_deg", self.amplitude_deg, 0.0, 80.0, "deg")
        _check("start_frequency", self.start_frequency, 0.0, 10.0, "Hz")
        _check("end_frequency", self.end_frequency, 0.0, 10.0, "Hz")
        _check("duration", self.duration, 0.0, 3600.0, "s", low_open=True)
        _check("offset_deg", self.offset_deg, -80.0, 80.0, "deg")
        theta_h = _hip_from_option(self.hip_flexion_deg)
        centre = conventions.hanging_knee(theta_h) + self.offset_deg * _DEG
        amplitude = self.amplitude_deg * _DEG
        _check_knee_range("chirp", centre - amplitude, centre + amplitude)
        object.__setattr__(self, "knee", Chirp(amplitude, centre, self.start_frequency, self.end_frequency,
                                               self.duration))
        object.__setattr__(self, "hip", Constant(theta_h))


@dataclass(frozen=True)
class GaitReference(_Reference):
    """Hip and knee of the measured mean gait (Olshen et al. 1989, see :mod:`hurex_mj.tasks.gait`).

    Both are `harmonics`-harmonic Fourier fits of the across-subject means, played with a
    stride of `stride_period` s from the gait phase `phase` (0 = heel strike),
    converted to the twin's convention by :mod:`hurex_mj.core.conventions`. `knee_scale`
    scales the knee excursion about its mean (1 = the measured gait), for gentler
    exercises.
    """

    stride_period: float = 1.1
    cycles: float = 10.0
    harmonics: int = gait.DEFAULT_HARMONICS
    phase: float = 0.0
    knee_scale: float = 1.0
    knee: Fourier = field(init=False, repr=False)
    hip: Fourier = field(init=False, repr=False)

    def __post_init__(self) -> None:
        _check("stride_period", self.stride_period, 0.5, 60.0, "s")
        _check("cycles", self.cycles, 0.0, 1000.0, "strides", low_open=True)
        if isinstance(self.harmonics, bool) or not isinstance(self.harmonics, int) or not 1 <= self.harmonics <= 9:
            raise ValueError(f"harmonics = {self.harmonics!r} is outside the allowed range [1, 9] (an integer)")
        _check("phase", self.phase, 0.0, 1.0, "cycles")
        _check("knee_scale", self.knee_scale, 0.0, 1.0, "-", low_open=True)
        hip, knee = gait.twin_trajectories(self.stride_period, self.harmonics, self.phase)
        if self.knee_scale != 1.0:
            knee = Fourier(period=knee.period, a0=knee.a0,
                           cos_coefficients=tuple(self.knee_scale * a for a in knee.cos_coefficients),
                           sin_coefficients=tuple(self.knee_scale * b for b in knee.sin_coefficients),
                           time_offset=knee.time_offset)
        object.__setattr__(self, "knee", knee)
        object.__setattr__(self, "hip", hip)

    @property
    def duration(self) -> float:
        return self.cycles * self.stride_period


REFERENCES = {"sine": SineReference, "step": StepReference, "chirp": ChirpReference, "gait": GaitReference}


def make_reference(kind: str, **options):
    """Build the reference `kind` (one of :data:`REFERENCES`) with keyword `options`.

    Unknown kinds and unknown options raise ``ValueError`` listing the valid ones.
    """
    try:
        cls = REFERENCES[kind]
    except (KeyError, TypeError):
        raise ValueError(f"unknown reference kind {kind!r}; valid kinds: {', '.join(REFERENCES)}") from None
    valid = [f.name for f in fields(cls) if f.init]
    unknown = sorted(set(options) - set(valid))
    if unknown:
        raise ValueError(f"unknown option(s) {', '.join(unknown)} for the {kind} reference; "
                         f"valid options: {', '.join(valid)}")
    return cls(**options)


__all__ = ["SineReference", "StepReference", "ChirpReference", "GaitReference", "SmoothStep", "Chirp",
           "REFERENCES", "make_reference", "KNEE_LIMIT"]
