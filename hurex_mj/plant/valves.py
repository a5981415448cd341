"""Valves between the supply, each PMA and the atmosphere.

Per PMA, a fast 2/2 inlet valve from the supply and a 2/2 exhaust valve to atmosphere,
driven by PWM; the paper treats the duty as a proportional orifice area (section 3.3).
The twin's action per PMA is one signed duty u in [-1, 1]:

| duty u | inlet area (m^2) | exhaust area (m^2) |
|---|---|---|
| u > 0 | u A_max | 0 |
| u = 0 | 0 | 0 |
| u < 0 | 0 | -u A_max |

Duties outside [-1, 1] are clipped to it; a non-finite duty is an error (checked by the
twin before stepping). A valve bank is any object with ``areas(pma_index, duty)``
returning plain floats ``(inlet_area_m2, exhaust_area_m2)``; it is called inside
MuJoCo's step, so it must be cheap and free of numpy. Scenarios replace or wrap the bank
for a weak or leaking valve; a stuck spool is a plant fault (``valve_stuck_*`` in
:mod:`hurex_mj.plant.faults`, a fault word both backends apply).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from hurex_mj.core.fields import Field, Pair, check_declared, declare, require
from hurex_mj.plant.bodies import clip_duty, valve_areas


class ValveBank(Protocol):
    """What the pneumatic callbacks need from the valves."""

    def areas(self, pma_index: int, duty: float) -> tuple[float, float]:
        """(inlet area, exhaust area) in m^2 of PMA `pma_index` (0 flexor, 1 extensor) at `duty`."""
        ...


@dataclass(frozen=True)
class ProportionalValves:
    """The paper's valves: area proportional to PWM duty, |u| A_max.

    ``area_scale`` (per PMA, 1 = nominal) models a weaker or partly blocked valve pair;
    ``leak_area`` (per PMA, m^2) an exhaust leak that is always open.
    """

    max_area: float = declare(None, Field("m^2", 0.0, math.inf, "A_v(max) of eq 7", low_open=True),
                              "orifice area of a fully open valve")
    area_scale: tuple[float, float] = declare(
        (1.0, 1.0), Pair(Field("-", 0.0, 4.0, "chosen: a blocked (0) to a four times larger valve")),
        "orifice area of the (flexor, extensor) valves relative to nominal (a weak or blocked valve)")
    leak_area: tuple[float, float] = declare(
        (0.0, 0.0), Pair(Field("m^2", 0.0, 1.0e-5, "chosen: up to five nominal valves")),
        "always-open exhaust leak of each PMA")

    def __post_init__(self) -> None:
        require(self, ("max_area",))
        check_declared(self)

    def native_record(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """(full-open areas m^2, leak areas m^2) per PMA: what :meth:`areas` applies
        :func:`hurex_mj.plant.bodies.valve_areas` to, as the compiled callbacks do."""
        return ((self.area_scale[0] * self.max_area, self.area_scale[1] * self.max_area),
                (self.leak_area[0], self.leak_area[1]))

    def areas(self, pma_index: int, duty: float) -> tuple[float, float]:
        return valve_areas(self.area_scale[pma_index] * self.max_area, self.leak_area[pma_index], duty)


__all__ = ["ValveBank", "ProportionalValves", "clip_duty"]
