"""External knee torques (disturbances, patient effects) for ``KneeTwin(knee_loads=[...])``.

Every load answers ``torque(t, knee, knee_velocity) -> float`` in N m, positive = flexion
(the twin's convention, see :mod:`hurex_mj.core.conventions`). The twin calls it inside
MuJoCo's step, once per 1 ms timestep. Each class here describes itself by a record
(``native_record()``) and its ``torque`` evaluates that record with
:mod:`hurex_mj.plant.records`, the code the compiled callbacks run, so each formula is
written once; the objects are frozen: a load has no mutable state.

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

from hurex_mj.core.fields import Choice, Field, FieldError, check_declared, declare, require
from hurex_mj.core.units import LONGEST_RUN_S
from hurex_mj.plant import layout
from hurex_mj.plant.records import RecordedLoad

#: Pulse shapes of :class:`TorquePulse`.
PULSE_SHAPES = ("half_sine", "rectangle", "triangle", "raised_cosine")

#: Torque of a disturbance, N m: well beyond what the device delivers (about 20 N m with
#: both cables at their limits), so a study of larger loads is a conscious change here.
_TORQUE = Field("N m", -50.0, 50.0, "chosen: twice the device's torque")
#: Start time within the longest run.
_START = Field("s", 0.0, LONGEST_RUN_S, "within the longest run")


@dataclass(frozen=True)
class TorquePulse(RecordedLoad):
    """One torque pulse: `peak` N m (+ = flexion) from `start` s lasting `duration` s.

    Shapes (u = (t - start) / duration in [0, 1]): ``half_sine`` peak sin(pi u),
    ``rectangle`` peak, ``triangle`` peak (1 - |2u - 1|), ``raised_cosine``
    peak (1 - cos(2 pi u)) / 2 (smooth at both ends). Zero outside the pulse.
    """

    start: float = declare(None, _START, "pulse start")
    duration: float = declare(None, Field("s", 0.0, 60.0, "chosen: spasms last tenths of a second", low_open=True),
                              "pulse length")
    peak: float = declare(None, _TORQUE, "peak torque, + = flexion")
    shape: str = declare("half_sine", Choice(PULSE_SHAPES), "pulse shape")

    def __post_init__(self) -> None:
        require(self, ("start", "duration", "peak"))
        check_declared(self)

    def native_record(self) -> tuple[float, ...]:
        """This load's record (:mod:`hurex_mj.plant.records`), which ``torque`` evaluates."""
        return (layout.LOAD_PULSE, *layout.pulse_record(self.start, self.duration, self.peak, self.shape))

    @property
    def end(self) -> float:
        """End time of the pulse, s."""
        return self.start + self.duration


@dataclass(frozen=True)
class ConstantTorque(RecordedLoad):
    """`torque_nm` N m (+ = flexion) from `start` s until `stop` s (inf = forever)."""

    torque_nm: float = declare(None, _TORQUE, "torque, + = flexion")
    start: float = declare(0.0, _START, "start time")
    stop: float = declare(math.inf, Field("s", 0.0, math.inf, "after start", low_open=True, infinite=True),
                          "end time (inf = never)")

    def __post_init__(self) -> None:
        require(self, ("torque_nm",))
        check_declared(self)
        if not self.stop > self.start:
            raise FieldError("stop", self.stop, f"({self.start:g}, inf] s",
                             f"stop = {self.stop!r} s is outside the allowed range ({self.start:g}, inf] s")

    def native_record(self) -> tuple[float, ...]:
        """This load's record (:mod:`hurex_mj.plant.records`), which ``torque`` evaluates."""
        return (layout.LOAD_CONSTANT, self.torque_nm, self.start, self.stop)


@dataclass(frozen=True)
class SineTorque(RecordedLoad):
    """`amplitude` sin(2 pi (t - start) / period) N m from `start` s on (tremor-like)."""

    amplitude: float = declare(None, _TORQUE, "amplitude")
    period: float = declare(None, Field("s", 0.0, 100.0, "chosen: tremor to slow sway", low_open=True), "period")
    start: float = declare(0.0, _START, "start time")

    def __post_init__(self) -> None:
        require(self, ("amplitude", "period"))
        check_declared(self)

    def native_record(self) -> tuple[float, ...]:
        """This load's record (:mod:`hurex_mj.plant.records`), which ``torque`` evaluates."""
        return (layout.LOAD_SINE, self.amplitude, self.period, self.start)


@dataclass(frozen=True)
class Spasticity(RecordedLoad):
    """Velocity-dependent resistance: -gain (|v| - threshold) sign(v) N m above `threshold` rad/s.

    A simple stand-in for the stretch reflex of a spastic limb: no torque at low
    speed, a viscous catch beyond it. `gain` in N m s/rad.
    """

    gain: float = declare(None, Field("N m s/rad", 0.0, 100.0, "chosen: ten times the knee friction B"),
                          "viscous gain above the threshold")
    threshold: float = declare(0.0, Field("rad/s", 0.0, math.radians(1000.0), "chosen: up to 1000 deg/s"),
                               "speed above which the catch acts")

    def __post_init__(self) -> None:
        require(self, ("gain",))
        check_declared(self)

    def native_record(self) -> tuple[float, ...]:
        """This load's record (:mod:`hurex_mj.plant.records`), which ``torque`` evaluates."""
        return (layout.LOAD_SPASTICITY, self.gain, self.threshold)
