"""Faults of the device, declared per kind, and the per-tick schedule that applies them.

Each fault acts from ``start`` s until ``end`` s (default: for ever). Three places:

| where | kinds | how |
|---|---|---|
| plant (inside the physics, both callback backends) | valve stuck open/closed, supply drop/loss, PMA leak/burst, cable slack/break | fault words in ``mjData.userdata`` (:data:`hurex_mj.plant.layout.FAULT_WORDS`), written at each controller tick |
| valves (the duty the valve follows) | valve lag | a first-order lag on the duty, advanced once per tick (the duty is held over a tick) |
| sensors (what the controller and the supervisor read) | encoder freeze/dropout/spike/drift, load cell saturate/offset/NaN, pressure sensor fail | the measurement is altered |
| controller (wrapped by :mod:`hurex_mj.sim.faulty`) | missed tick, late tick, raising, non-finite duties | the controller's answer is replaced |

A supply ramp is applied as a staircase of controller ticks (10 ms steps). Everything
here is plain float arithmetic; :class:`FaultSchedule` holds the run's mutable state
(lag filters, frozen readings) and is reset with the run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Sequence

import numpy as np

from hurex_mj.core.fields import Choice, Field, FieldError, check_declared, declare, require
from hurex_mj.core.units import LONGEST_RUN_S, PA_PER_BAR
from hurex_mj.plant.sensors import Measurement

PMAS = ("flexor", "extensor")
_PMA = Choice(PMAS)
_START = Field("s", 0.0, LONGEST_RUN_S, "within the longest run")
_END = Field("s", 0.0, math.inf, "after start_s; inf = never cleared", infinite=True)


@dataclass(frozen=True)
class _Fault:
    start: float = declare(None, _START, "time the fault appears")
    end: float = declare(math.inf, _END, "time it clears")

    kind = ""
    where = "plant"

    def __post_init__(self) -> None:
        require(self, tuple(n for n, v in self.__dataclass_fields__.items()
                            if "spec" in v.metadata and v.default is None and n != "end"))
        check_declared(self)
        if not self.end > self.start:
            raise FieldError("end", self.end, f"(start_s = {self.start:g}, inf] s",
                             f"end_s = {self.end!r} s must be after start_s = {self.start:g} s")

    def active(self, t: float) -> bool:
        return self.start <= t < self.end

    def pma_index(self) -> int:
        return PMAS.index(getattr(self, "pma"))


@dataclass(frozen=True)
class ValveStuckOpen(_Fault):
    """The `valve` (inlet or exhaust) of one PMA stays fully open whatever the duty."""

    pma: str = declare(None, _PMA, "which PMA's valve")
    valve: str = declare(None, Choice(("inlet", "exhaust")), "which of its two valves")
    kind = "valve_stuck_open"


@dataclass(frozen=True)
class ValveStuckClosed(_Fault):
    """The `valve` of one PMA stays closed whatever the duty."""

    pma: str = declare(None, _PMA, "which PMA's valve")
    valve: str = declare(None, Choice(("inlet", "exhaust")), "which of its two valves")
    kind = "valve_stuck_closed"


@dataclass(frozen=True)
class ValveLag(_Fault):
    """One PMA's valves follow the duty through a first-order lag (a sluggish spool)."""

    pma: str = declare(None, _PMA, "which PMA's valves")
    time_constant: float = declare(None, Field("s", 0.001, 10.0, "chosen: 1 ms to 10 s", low_open=False),
                                   "time constant of the lag")
    kind = "valve_lag"
    where = "valves"


@dataclass(frozen=True)
class SupplyDrop(_Fault):
    """The supply pressure falls to `to_bar` gauge, as a step (ramp 0) or a linear ramp."""

    to_bar: float = declare(None, Field("bar gauge", 0.0, 6.0, "0 to the PMA rating"), "supply pressure after the drop")
    ramp: float = declare(0.0, Field("s", 0.0, 600.0, "chosen: 0 = a step"), "duration of the fall")
    kind = "supply_drop"


@dataclass(frozen=True)
class SupplyLoss(_Fault):
    """The supply is lost (0 bar gauge) at once: a disconnected or failed compressor."""

    kind = "supply_loss"


@dataclass(frozen=True)
class PmaLeak(_Fault):
    """A hole opens in one PMA: an always-open exhaust of `leak_area` m^2."""

    pma: str = declare(None, _PMA, "which PMA")
    leak_area: float = declare(None, Field("m^2", 0.0, 1.0e-5, "chosen: up to five nominal valves", low_open=True),
                               "area of the hole")
    kind = "pma_leak"


#: Hole area of a burst PMA, m^2: five nominal 2e-6 m^2 valves, the largest hole the fixed
#: 1 ms explicit step integrates stably at a nearly empty PMA's volume.
BURST_AREA_M2 = 1.0e-5


@dataclass(frozen=True)
class PmaBurst(_Fault):
    """One PMA bursts: a hole of :data:`BURST_AREA_M2` opens at once."""

    pma: str = declare(None, _PMA, "which PMA")
    kind = "pma_burst"


@dataclass(frozen=True)
class CableSlack(_Fault):
    """One cable gets `slack` m longer (a slipped clamp): the PMA sits that much more contracted."""

    pma: str = declare(None, _PMA, "which PMA's cable")
    slack: float = declare(None, Field("m", 0.0, 0.01, "chosen: up to 10 mm", low_open=True), "extra cable length")
    kind = "cable_slack"


@dataclass(frozen=True)
class CableBreak(_Fault):
    """One cable breaks: it carries no force (the PMA's volume still follows the knee)."""

    pma: str = declare(None, _PMA, "which PMA's cable")
    kind = "cable_break"


@dataclass(frozen=True)
class EncoderFreeze(_Fault):
    """The knee encoder keeps reading its last value (the velocity channel, a separate
    estimate in this twin, goes on)."""

    kind = "encoder_freeze"
    where = "sensors"


@dataclass(frozen=True)
class EncoderDropout(_Fault):
    """The knee encoder reads NaN (lost signal)."""

    kind = "encoder_dropout"
    where = "sensors"


@dataclass(frozen=True)
class EncoderSpike(_Fault):
    """The knee encoder reads `spike` deg off while active (set end_s for its length)."""

    spike: float = declare(None, Field("rad", -math.pi, math.pi, "chosen: up to half a turn"), "offset of the spike")
    kind = "encoder_spike"
    where = "sensors"


@dataclass(frozen=True)
class EncoderDrift(_Fault):
    """The knee encoder drifts at `rate` deg/s from start_s."""

    rate: float = declare(None, Field("rad/s", -1.0, 1.0, "chosen: up to 57 deg/s"), "drift rate")
    kind = "encoder_drift"
    where = "sensors"


@dataclass(frozen=True)
class LoadCellSaturate(_Fault):
    """One load cell clips at `max_force` N."""

    pma: str = declare(None, _PMA, "which cable's load cell")
    max_force: float = declare(None, Field("N", 0.0, 5000.0, "chosen"), "reading at and above which it clips")
    kind = "load_cell_saturate"
    where = "sensors"


@dataclass(frozen=True)
class LoadCellOffset(_Fault):
    """One load cell fails to zero: it reads `offset` N more than the tension."""

    pma: str = declare(None, _PMA, "which cable's load cell")
    offset: float = declare(None, Field("N", -1000.0, 1000.0, "chosen"), "zero offset")
    kind = "load_cell_offset"
    where = "sensors"


@dataclass(frozen=True)
class LoadCellNan(_Fault):
    """One load cell reads NaN."""

    pma: str = declare(None, _PMA, "which cable's load cell")
    kind = "load_cell_nan"
    where = "sensors"


@dataclass(frozen=True)
class PressureSensorFail(_Fault):
    """One pressure sensor fails: it reads NaN, 0 bar gauge (a dead transmitter) or its last value."""

    pma: str = declare(None, _PMA, "which PMA's sensor")
    reading: str = declare("zero", Choice(("nan", "zero", "frozen")), "what the failed sensor reads")
    kind = "pressure_sensor_fail"
    where = "sensors"


@dataclass(frozen=True)
class ControllerMissedTick(_Fault):
    """The controller gives no answer at the ticks while active (the valves hold the last duties)."""

    kind = "controller_missed_tick"
    where = "controller"


@dataclass(frozen=True)
class ControllerLateTick(_Fault):
    """The controller answers `latency` s after the tick started (the watchdog sees it late)."""

    latency: float = declare(None, Field("s", 0.0, 1.0, "chosen", low_open=True), "time the answer takes")
    kind = "controller_late_tick"
    where = "controller"


@dataclass(frozen=True)
class ControllerRaise(_Fault):
    """The controller raises an exception at every tick while active."""

    kind = "controller_raise"
    where = "controller"


@dataclass(frozen=True)
class ControllerNonfinite(_Fault):
    """The controller returns NaN duties while active."""

    kind = "controller_nonfinite"
    where = "controller"


FAULT_CLASSES: dict[str, type] = {cls.kind: cls for cls in (
    ValveStuckOpen, ValveStuckClosed, ValveLag, SupplyDrop, SupplyLoss, PmaLeak, PmaBurst, CableSlack, CableBreak,
    EncoderFreeze, EncoderDropout, EncoderSpike, EncoderDrift, LoadCellSaturate, LoadCellOffset, LoadCellNan,
    PressureSensorFail, ControllerMissedTick, ControllerLateTick, ControllerRaise, ControllerNonfinite)}


class FaultSchedule:
    """The run's faults, applied tick by tick (mutable run state; :meth:`reset` with the run)."""

    def __init__(self, faults: Sequence[Any], supply_pa_gauge: float) -> None:
        self.faults = tuple(faults)
        self._supply_gauge = float(supply_pa_gauge)
        self.plant = tuple(f for f in self.faults if f.where == "plant")
        self.sensors = tuple(f for f in self.faults if f.where == "sensors")
        self.valves = tuple(f for f in self.faults if f.where == "valves")
        self.controller = tuple(f for f in self.faults if f.where == "controller")
        self.reset()

    def reset(self) -> None:
        self._words: tuple[float, ...] = (0.0,) * 11
        self._lagged: list[float | None] = [None, None]
        self._held: dict[int, float] = {}

    def any_active(self, t: float) -> bool:
        return any(f.active(t) for f in self.faults)

    # ---- plant ----
    def plant_words(self, t: float) -> tuple[float, ...]:
        """The fault words at time t (layout.FAULT_WORDS order)."""
        w = [0.0] * 11
        for f in self.plant:
            if not f.active(t):
                continue
            kind = f.kind
            if kind in ("valve_stuck_open", "valve_stuck_closed"):
                slot = (1 if f.valve == "inlet" else 3) + f.pma_index()
                w[slot] = 2.0 if kind == "valve_stuck_open" else 1.0
            elif kind in ("supply_drop", "supply_loss"):
                target = 0.0 if kind == "supply_loss" else f.to_bar * PA_PER_BAR
                fall = max(0.0, self._supply_gauge - target)
                ramp = getattr(f, "ramp", 0.0)
                w[0] = max(w[0], fall if ramp == 0.0 else fall * min(1.0, (t - f.start) / ramp))
            elif kind in ("pma_leak", "pma_burst"):
                w[5 + f.pma_index()] += f.leak_area if kind == "pma_leak" else BURST_AREA_M2
            elif kind == "cable_slack":
                w[7 + f.pma_index()] += f.slack
            elif kind == "cable_break":
                w[9 + f.pma_index()] = 1.0
        return tuple(w)

    def apply_plant(self, twin: Any, t: float) -> None:
        """Write the words into the twin when they change (cheap when nothing does)."""
        if not self.plant:
            return
        words = self.plant_words(t)
        if words != self._words:
            twin.set_fault_words(words)
            self._words = words

    # ---- valves ----
    def valve_duties(self, duties: tuple[float, float], t: float, dt: float) -> tuple[float, float]:
        """The duties the valves follow: a lagged PMA's filter advanced by one tick of dt s."""
        if not self.valves:
            return duties
        out = [float(duties[0]), float(duties[1])]
        for k in (0, 1):
            lag = next((f for f in self.valves if f.pma_index() == k and f.active(t)), None)
            previous = self._lagged[k]
            if lag is None or previous is None:
                self._lagged[k] = out[k]
                continue
            alpha = 1.0 - math.exp(-dt / lag.time_constant)
            self._lagged[k] = out[k] = previous + alpha * (out[k] - previous)
        return out[0], out[1]

    # ---- sensors ----
    def measure(self, m: Measurement) -> Measurement:
        """The measurement with every active sensor fault applied."""
        t = m.time
        active = [f for f in self.sensors if f.active(t)]
        if not active:
            self._held.clear()
            return m
        knee, forces, pressures = m.knee, m.cable_forces.tolist(), m.pressures_bar.tolist()
        for f in active:
            kind = f.kind
            if kind == "encoder_freeze":
                knee = self._held.setdefault(id(f), knee)
            elif kind == "encoder_dropout":
                knee = math.nan
            elif kind == "encoder_spike":
                knee = knee + f.spike
            elif kind == "encoder_drift":
                knee = knee + f.rate * (t - f.start)
            elif kind == "load_cell_saturate":
                k = f.pma_index()
                forces[k] = min(forces[k], f.max_force)
            elif kind == "load_cell_offset":
                forces[f.pma_index()] += f.offset
            elif kind == "load_cell_nan":
                forces[f.pma_index()] = math.nan
            elif kind == "pressure_sensor_fail":
                k = f.pma_index()
                pressures[k] = (math.nan if f.reading == "nan" else 0.0 if f.reading == "zero"
                                else self._held.setdefault(id(f), pressures[k]))
        return replace(m, knee=knee, cable_forces=np.array(forces), pressures_bar=np.array(pressures))


def describe(fault: Any) -> str:
    """One line: kind, keys and times (for reports and event logs)."""
    keys = {n: getattr(fault, n) for n in fault.__dataclass_fields__ if n not in ("start", "end")}
    extra = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in keys.items())
    until = "" if fault.end == math.inf else f" until {fault.end:g} s"
    return f"{fault.kind}({extra}) from {fault.start:g} s{until}"


__all__ = ["FAULT_CLASSES", "FaultSchedule", "PMAS", "BURST_AREA_M2", "describe"] + [c.__name__ for c in FAULT_CLASSES.values()]
