"""The valve faults: a valve stuck open or closed (plant words) and a sluggish valve (a lag on the duty)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from hurex_mj.core.fields import Choice, Field, declare
from hurex_mj.plant.faults.base import PMA, PlantFault, ValveFault

VALVES = ("inlet", "exhaust")
_VALVE = Choice(VALVES)


@dataclass(frozen=True)
class _StuckValve(PlantFault):
    pma: str = declare(None, PMA, "which PMA's valve")
    valve: str = declare(None, _VALVE, "which of its two valves")

    #: The word's value: 1 + the fraction of the full-open area the stuck valve keeps
    #: (:data:`hurex_mj.plant.layout.U_INLET_STUCK`).
    stuck_word = 1.0

    def write_words(self, words: dict[str, float], t: float, supply_pa_gauge: float) -> None:
        words[f"{self.valve}_stuck_{self.pma}"] = self.stuck_word

    @classmethod
    def soak_keys(cls, rng: np.random.Generator, pma: str) -> dict[str, Any]:
        return {"pma": pma, "valve": VALVES[int(rng.integers(2))]}


@dataclass(frozen=True)
class ValveStuckOpen(_StuckValve):
    """The `valve` (inlet or exhaust) of one PMA stays fully open whatever the duty."""

    kind = "valve_stuck_open"
    stuck_word = 2.0


@dataclass(frozen=True)
class ValveStuckClosed(_StuckValve):
    """The `valve` of one PMA stays closed whatever the duty."""

    kind = "valve_stuck_closed"
    stuck_word = 1.0

    def refused_duty(self, duties: tuple[float, float]) -> float:
        """The part of the commanded `duties` the stuck valve does not follow (0..1: its
        PMA's duty toward this valve; + opens the inlet, - the exhaust)."""
        u = duties[self.pma_index()]
        return max(0.0, u if self.valve == "inlet" else -u)


@dataclass(frozen=True)
class ValveLag(ValveFault):
    """One PMA's valves follow the duty through a first-order lag (a sluggish spool)."""

    pma: str = declare(None, PMA, "which PMA's valves")
    time_constant: float = declare(None, Field("s", 0.001, 10.0, "chosen: 1 ms to 10 s", low_open=False),
                                   "time constant of the lag")
    kind = "valve_lag"
    detection = "never"
    detection_reason = (
        "a slowed valve still opens as far as it is told, only later; while the duties change slowly against its "
        "time constant (the sine, the 16 s gait) the feedback absorbs the lag and the pressures stay within the "
        "pneumatic model's tolerance, so nothing a sensor measures departs from a healthy valve's, and nothing "
        "is lost (its row's limits say so)")

    def duty(self, previous: float, duty: float, dt: float) -> float:
        alpha = 1.0 - math.exp(-dt / self.time_constant)
        return previous + alpha * (duty - previous)

    @classmethod
    def soak_keys(cls, rng: np.random.Generator, pma: str) -> dict[str, Any]:
        return {"pma": pma, "time_constant": float(rng.uniform(0.05, 0.2))}


__all__ = ["VALVES", "ValveStuckOpen", "ValveStuckClosed", "ValveLag"]
