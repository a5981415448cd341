"""The supply faults: the supply pressure dropping (a step or a ramp) or lost."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hurex_mj.core.fields import Field, declare
from hurex_mj.core.units import PA_PER_BAR
from hurex_mj.plant.faults.base import PlantFault


def _fall(words: dict[str, float], fall: float) -> None:
    """The supply word keeps the largest fall of the active supply faults, Pa."""
    words["supply_drop"] = max(words["supply_drop"], fall)


@dataclass(frozen=True)
class SupplyDrop(PlantFault):
    """The supply pressure falls to `to_bar` gauge, as a step (ramp 0) or a linear ramp."""

    to_bar: float = declare(None, Field("bar gauge", 0.0, 6.0, "0 to the PMA rating"), "supply pressure after the drop")
    ramp: float = declare(0.0, Field("s", 0.0, 600.0, "chosen: 0 = a step"), "duration of the fall")
    kind = "supply_drop"

    def write_words(self, words: dict[str, float], t: float, supply_pa_gauge: float) -> None:
        fall = max(0.0, supply_pa_gauge - self.to_bar * PA_PER_BAR)
        _fall(words, fall if self.ramp == 0.0 else fall * min(1.0, (t - self.start) / self.ramp))

    @classmethod
    def soak_keys(cls, rng: np.random.Generator, pma: str) -> dict[str, Any]:
        return {"to_bar": float(rng.uniform(0.5, 1.5)), "ramp": float(rng.uniform(0.0, 0.5))}


@dataclass(frozen=True)
class SupplyLoss(PlantFault):
    """The supply is lost (0 bar gauge) at once: a disconnected or failed compressor."""

    kind = "supply_loss"

    def write_words(self, words: dict[str, float], t: float, supply_pa_gauge: float) -> None:
        _fall(words, max(0.0, supply_pa_gauge - 0.0))


__all__ = ["SupplyDrop", "SupplyLoss"]
