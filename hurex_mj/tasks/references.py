"""Knee references (and the prescribed hip that goes with them) for the controllers.

Every reference answers ``sample(t) -> ReferenceSample`` with analytic angle, velocity,
acceleration and jerk of the knee and the hip's angle, velocity, acceleration and jerk
(twin convention, rad; see :mod:`hurex_mj.core.conventions`), and exposes

- ``duration``: the natural length of a run, s;
- ``hip``: the hip trajectory (a :mod:`hurex_mj.tasks.trajectories` object) to give to the
  twin, ``KneeTwin(hip=reference.hip)``, so that plant and controller see the same hip;
- ``knee``: the knee trajectory object (``derivatives(t)`` -> angle ... jerk).

| kind | class | default |
|---|---|---|
| ``sine`` | :class:`SineReference` | the paper's: 10 deg amplitude, 20 s period, about the hanging position, 3 cycles (60 s) |
| ``step`` | :class:`StepReference` | 10 deg step at 1 s, 0.5 s C3-smooth rise, held 3.5 s |
| ``chirp`` | :class:`ChirpReference` | 10 deg linear chirp 0.05 -> 0.5 Hz over 60 s |
| ``gait`` | :class:`GaitReference` | Olshen et al. (1989) mean hip and knee, 6-harmonic Fourier fit, 1.1 s stride, 10 strides |

Options are declared fields (unit, range, source; the scenario schema's tables come from
them) whose names end in their unit (``_deg``, ``_s``, ``_hz``); angles are in degrees
(hip as anatomical flexion, knee offsets relative to the hanging position).
:func:`make_reference` builds one by name; a bad option raises ``ValueError`` naming the
option, its unit and its allowed range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from hurex_mj.core import conventions
from hurex_mj.core.fields import Field, FieldError, InputError, check_declared, declare, declared
from hurex_mj.core.units import LONGEST_RUN_S
from hurex_mj.physics.params import TwinParams
from hurex_mj.tasks import gait
from hurex_mj.tasks.trajectories import Chirp, Constant, Fourier, Sine, SmoothStep

_DEG = math.pi / 180.0
#: Knee range the references must stay within: the nominal twin's joint limit, rad.
KNEE_LIMIT = TwinParams().knee_limit

_ANGLE = Field("deg", -80.0, 80.0, "within the knee's +-86 deg joint limit")
_AMPLITUDE = Field("deg", 0.0, 80.0, "within the knee's +-86 deg joint limit")
_HIP = Field("deg", -60.0, 120.0, "anatomical hip flexion range")
_LENGTH = Field("s", 0.0, LONGEST_RUN_S, "up to the longest run", low_open=True)
_TIME = Field("s", 0.0, LONGEST_RUN_S, "within the longest run")
_CYCLES = Field("cycles", 0.0, 1000.0, "", low_open=True)


@dataclass(frozen=True)
class ReferenceSample:
    """Desired knee motion at one instant (twin convention, + = flexion).

    | field | unit |
    |---|---|
    | angle | rad |
    | velocity | rad/s |
    | acceleration | rad/s^2 |
    | jerk | rad/s^3 |
    | hip_angle, hip_velocity, hip_acceleration, hip_jerk | rad, rad/s, rad/s^2, rad/s^3 (the prescribed hip input, known to the trainer) |
    """

    angle: float
    velocity: float = 0.0
    acceleration: float = 0.0
    jerk: float = 0.0
    hip_angle: float = 0.0
    hip_velocity: float = 0.0
    hip_acceleration: float = 0.0
    hip_jerk: float = 0.0


def _check_knee_range(kind: str, low: float, high: float) -> None:
    if low < -KNEE_LIMIT or high > KNEE_LIMIT:
        allowed = f"[-{KNEE_LIMIT / _DEG:.1f}, {KNEE_LIMIT / _DEG:.1f}] deg"
        raise FieldError("reference", (low, high), allowed,
                         f"the {kind} reference spans knee angles {low / _DEG:.1f} to {high / _DEG:.1f} deg, outside "
                         f"the twin's knee range {allowed}: reduce the amplitude or the offset")


def reference_options(kind: str) -> dict[str, object]:
    """Option name -> spec of reference `kind` (ValueError for an unknown kind)."""
    return declared(_lookup(kind))


def reference_defaults(kind: str) -> dict[str, object]:
    """Option name -> default of reference `kind`."""
    return {f.name: f.default for f in fields(_lookup(kind)) if f.init}


def _lookup(kind: str) -> type:
    try:
        return REFERENCES[kind]
    except (KeyError, TypeError):
        raise InputError(f"unknown reference kind {kind!r}; valid kinds: {', '.join(REFERENCES)}") from None


class _Reference:
    """Common sampling and checks: knee from ``self.knee.derivatives``, hip from ``self.hip``."""

    knee: object
    hip: object

    def sample(self, t: float) -> ReferenceSample:
        angle, velocity, acceleration, jerk = self.knee.derivatives(t)
        hip_angle, hip_velocity, hip_acceleration, hip_jerk = self.hip.derivatives(t)
        return ReferenceSample(angle=angle, velocity=velocity, acceleration=acceleration, jerk=jerk,
                               hip_angle=hip_angle, hip_velocity=hip_velocity,
                               hip_acceleration=hip_acceleration, hip_jerk=hip_jerk)

    def _hold_hip(self, hip_flexion_deg: float) -> float:
        """Check the declared options, hold the hip at `hip_flexion_deg`; returns theta_h, rad."""
        check_declared(self)
        theta_h = conventions.hip_from_flexion(hip_flexion_deg)
        object.__setattr__(self, "hip", Constant(theta_h))
        return theta_h

    def _oscillate(self, kind: str, offset_deg: float, amplitude_deg: float) -> tuple[float, float]:
        """(centre, amplitude), rad, of an oscillation about hanging + offset, checked
        against the knee range; the hip is held at the reference's hip flexion."""
        theta_h = self._hold_hip(self.hip_flexion_deg)
        centre = conventions.hanging_knee(theta_h) + offset_deg * _DEG
        amplitude = amplitude_deg * _DEG
        _check_knee_range(kind, centre - amplitude, centre + amplitude)
        return centre, amplitude


@dataclass(frozen=True)
class SineReference(_Reference):
    """theta_k = hanging + offset + A sin(2 pi t / period + phase), hip held still.

    The paper's experiment (section 5): 10 deg amplitude, 20 s period, three cycles,
    about the hanging position (theta_k + theta_h = 0).
    """

    amplitude_deg: float = declare(10.0, _AMPLITUDE, "amplitude (paper section 5: 10 deg)")
    period_s: float = declare(20.0, _LENGTH, "period (paper section 5: 20 s)")
    cycles: float = declare(3.0, _CYCLES, "number of periods (run length = cycles x period)")
    offset_deg: float = declare(0.0, _ANGLE, "centre, relative to the hanging position")
    phase_deg: float = declare(0.0, Field("deg", -360.0, 360.0), "phase at t = 0")
    hip_flexion_deg: float = declare(0.0, _HIP, "hip held at this anatomical flexion")
    knee: Sine = field(init=False, repr=False)
    hip: Constant = field(init=False, repr=False)

    def __post_init__(self) -> None:
        centre, amplitude = self._oscillate("sine", self.offset_deg, self.amplitude_deg)
        object.__setattr__(self, "knee", Sine(amplitude=amplitude, period=self.period_s, offset=centre,
                                              phase=self.phase_deg * _DEG))

    @property
    def duration(self) -> float:
        return self.cycles * self.period_s


@dataclass(frozen=True)
class StepReference(_Reference):
    """A smoothed step of the knee: from `initial_deg` to `initial_deg + amplitude_deg`
    (both relative to hanging), starting at `start_s`, rising in `rise_time_s` (C3
    polynomial, see :class:`~hurex_mj.tasks.trajectories.SmoothStep`), then held for `hold_s`."""

    amplitude_deg: float = declare(10.0, Field("deg", -80.0, 80.0, "within the knee's joint limit"), "step height")
    rise_time_s: float = declare(0.5, Field("s", 0.0, 60.0, low_open=True), "rise time of the C3 step")
    start_s: float = declare(1.0, _TIME, "when the step starts")
    hold_s: float = declare(3.5, _TIME, "how long the end angle is held")
    initial_deg: float = declare(0.0, _ANGLE, "angle before the step, relative to hanging")
    hip_flexion_deg: float = declare(0.0, _HIP, "hip held at this anatomical flexion")
    knee: SmoothStep = field(init=False, repr=False)
    hip: Constant = field(init=False, repr=False)

    def __post_init__(self) -> None:
        theta_h = self._hold_hip(self.hip_flexion_deg)
        start = conventions.hanging_knee(theta_h) + self.initial_deg * _DEG
        end = start + self.amplitude_deg * _DEG
        _check_knee_range("step", min(start, end), max(start, end))
        object.__setattr__(self, "knee", SmoothStep(start, end - start, self.start_s, self.rise_time_s))

    @property
    def duration(self) -> float:
        return self.start_s + self.rise_time_s + self.hold_s


@dataclass(frozen=True)
class ChirpReference(_Reference):
    """A linear chirp of the knee about hanging + `offset_deg`: `amplitude_deg`, frequency
    from `start_frequency_hz` to `end_frequency_hz` over `duration_s`; hip held still."""

    amplitude_deg: float = declare(10.0, _AMPLITUDE, "amplitude")
    start_frequency_hz: float = declare(0.05, Field("Hz", 0.0, 10.0), "frequency at t = 0")
    end_frequency_hz: float = declare(0.5, Field("Hz", 0.0, 10.0), "frequency at the end of the sweep")
    duration_s: float = declare(60.0, _LENGTH, "sweep time (and the run's default length)")
    offset_deg: float = declare(0.0, _ANGLE, "centre, relative to the hanging position")
    hip_flexion_deg: float = declare(0.0, _HIP, "hip held at this anatomical flexion")
    knee: Chirp = field(init=False, repr=False)
    hip: Constant = field(init=False, repr=False)

    def __post_init__(self) -> None:
        centre, amplitude = self._oscillate("chirp", self.offset_deg, self.amplitude_deg)
        object.__setattr__(self, "knee", Chirp(amplitude, centre, self.start_frequency_hz, self.end_frequency_hz,
                                               self.duration_s))

    @property
    def duration(self) -> float:
        return self.duration_s


@dataclass(frozen=True)
class GaitReference(_Reference):
    """Hip and knee of the measured mean gait (Olshen et al. 1989, see :mod:`hurex_mj.tasks.gait`).

    Both are `harmonics`-harmonic Fourier fits of the across-subject means, played with a
    stride of `stride_period_s` from the gait phase `phase` (0 = heel strike), converted
    to the twin's convention by :mod:`hurex_mj.core.conventions`. `knee_scale` scales the
    knee excursion about its mean (1 = the measured gait), for gentler exercises.
    """

    stride_period_s: float = declare(1.1, Field("s", 0.5, 60.0, "walking (about 1.1 s) to the slow trainer"),
                                     "stride period")
    cycles: float = declare(10.0, Field("strides", 0.0, 1000.0, low_open=True), "number of strides")
    harmonics: int = declare(gait.DEFAULT_HARMONICS, Field("", 1, 9, "the 20 data points fit up to 9",
                                                           integer=True), "harmonics of the Fourier fit")
    phase: float = declare(0.0, Field("cycles", 0.0, 1.0), "gait phase at t = 0 (0 = heel strike)")
    knee_scale: float = declare(1.0, Field("-", 0.0, 1.0, low_open=True), "knee excursion about its mean")
    knee: Fourier = field(init=False, repr=False)
    hip: Fourier = field(init=False, repr=False)

    def __post_init__(self) -> None:
        check_declared(self)
        hip, knee = gait.twin_trajectories(self.stride_period_s, self.harmonics, self.phase)
        if self.knee_scale != 1.0:
            knee = knee.scaled(self.knee_scale, about_mean=True)
        object.__setattr__(self, "knee", knee)
        object.__setattr__(self, "hip", hip)

    @property
    def duration(self) -> float:
        return self.cycles * self.stride_period_s


REFERENCES = {"sine": SineReference, "step": StepReference, "chirp": ChirpReference, "gait": GaitReference}


def make_reference(kind: str, **options) -> _Reference:
    """Build the reference `kind` (one of :data:`REFERENCES`) with keyword `options`.

    Unknown kinds and unknown options raise ``ValueError`` listing the valid ones.
    """
    cls = _lookup(kind)
    valid = list(reference_options(kind))
    unknown = sorted(set(options) - set(valid))
    if unknown:
        raise InputError(f"unknown option(s) {', '.join(unknown)} for the {kind} reference; "
                         f"valid options: {', '.join(valid)}")
    return cls(**options)


__all__ = ["ReferenceSample", "SineReference", "StepReference", "ChirpReference", "GaitReference", "SmoothStep",
           "Chirp", "REFERENCES", "make_reference", "reference_options", "reference_defaults", "KNEE_LIMIT"]
