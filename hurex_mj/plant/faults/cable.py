"""The cable faults: a slipped clamp (extra cable length) or a broken cable."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hurex_mj.core.fields import Field, declare
from hurex_mj.plant.faults.base import PMA, PlantFault


@dataclass(frozen=True)
class CableSlack(PlantFault):
    """One cable gets `slack` m longer (a slipped clamp): the PMA sits that much more contracted."""

    pma: str = declare(None, PMA, "which PMA's cable")
    slack: float = declare(None, Field("m", 0.0, 0.01, "chosen: up to 10 mm", low_open=True), "extra cable length")
    kind = "cable_slack"

    def write_words(self, words: dict[str, float], t: float, supply_pa_gauge: float) -> None:
        words[f"cable_slack_{self.pma}"] += self.slack

    @classmethod
    def soak_keys(cls, rng: np.random.Generator, pma: str) -> dict[str, Any]:
        return {"pma": pma, "slack": float(rng.uniform(0.004, 0.008))}


@dataclass(frozen=True)
class CableBreak(PlantFault):
    """One cable breaks: it carries no force (the PMA's volume still follows the knee)."""

    pma: str = declare(None, PMA, "which PMA's cable")
    kind = "cable_break"

    def write_words(self, words: dict[str, float], t: float, supply_pa_gauge: float) -> None:
        words[f"cable_broken_{self.pma}"] = 1.0

    @classmethod
    def soak_keys(cls, rng: np.random.Generator, pma: str) -> dict[str, Any]:
        return {"pma": pma}


__all__ = ["CableSlack", "CableBreak"]
