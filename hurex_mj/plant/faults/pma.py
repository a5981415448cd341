"""The PMA faults: a hole in one PMA (a leak of a given area) or a burst."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hurex_mj.core.fields import Field, declare
from hurex_mj.plant.faults.base import PMA, PlantFault

#: Hole area of a burst PMA, m^2: five nominal 2e-6 m^2 valves, the largest hole the fixed
#: 1 ms explicit step integrates stably at a nearly empty PMA's volume.
BURST_AREA_M2 = 1.0e-5


@dataclass(frozen=True)
class PmaLeak(PlantFault):
    """A hole opens in one PMA: an always-open exhaust of `leak_area` m^2."""

    pma: str = declare(None, PMA, "which PMA")
    leak_area: float = declare(None, Field("m^2", 0.0, 1.0e-5, "chosen: up to five nominal valves", low_open=True),
                               "area of the hole")
    kind = "pma_leak"

    def write_words(self, words: dict[str, float], t: float, supply_pa_gauge: float) -> None:
        words[f"extra_leak_{self.pma}"] += self.leak_area

    @classmethod
    def soak_keys(cls, rng: np.random.Generator, pma: str) -> dict[str, Any]:
        return {"pma": pma, "leak_area": float(rng.uniform(1.0e-6, 3.0e-6))}


@dataclass(frozen=True)
class PmaBurst(PlantFault):
    """One PMA bursts: a hole of :data:`BURST_AREA_M2` opens at once."""

    pma: str = declare(None, PMA, "which PMA")
    kind = "pma_burst"

    def write_words(self, words: dict[str, float], t: float, supply_pa_gauge: float) -> None:
        words[f"extra_leak_{self.pma}"] += BURST_AREA_M2

    @classmethod
    def soak_keys(cls, rng: np.random.Generator, pma: str) -> dict[str, Any]:
        return {"pma": pma}


__all__ = ["BURST_AREA_M2", "PmaLeak", "PmaBurst"]
