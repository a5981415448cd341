"""The scenario sets of ``hurex-mj paper``: membership from each scenario file's tags.

A shipped scenario tagged ``paper`` belongs to the paper set (section 5 of the paper, Figs
6-11, plus the external torque), one tagged ``extended`` to the set beyond it (a step, a
chirp, the gait trainer at several speeds, a patient knee); adding a scenario to a set is
one line in its TOML, ``tags = ["paper", "robustness"]``, as dm_control tags its tasks.
The paper set is ordered by role (``nominal``, ``noise``, ``robustness``,
``disturbance``), then by name.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from hurex_mj.analysis.targets import PAPER_CONTROLLERS
from hurex_mj.core.fields import FieldError, InputError
from hurex_mj.sim.scenario import tagged

#: The values of ``sets`` / ``--set``.
SET_CHOICES = ("paper", "extended", "all", "faults")


@dataclass(frozen=True)
class PaperEntry:
    """One scenario of the paper set and its role in the targets (its role tag)."""

    scenario: str
    role: str


def paper_set() -> tuple[PaperEntry, ...]:
    """The shipped scenarios tagged ``paper``, with their roles."""
    return tuple(PaperEntry(s.name, s.role or "") for s in tagged("paper"))


def extended_set() -> tuple[str, ...]:
    """The names of the shipped scenarios tagged ``extended``."""
    return tuple(s.name for s in tagged("extended"))


def set_of(name: str) -> str:
    """The set of a scenario name: "paper" for one of :func:`paper_set`, else "extended"."""
    return "paper" if name in {e.scenario for e in paper_set()} else "extended"


def set_scenarios(sets: str = "all") -> list[str]:
    """The scenario names of a set choice ("paper", "extended" or "all": paper first; or
    "faults", the fault set, which "all" leaves out)."""
    if sets not in SET_CHOICES:
        raise InputError(f"set = {sets!r} is not one of the allowed values: {', '.join(SET_CHOICES)}")
    if sets == "faults":  # not part of "all": the fault set is its own study
        return [s.name for s in tagged("faults")]
    names = [e.scenario for e in paper_set()] if sets in ("paper", "all") else []
    return names + (list(extended_set()) if sets in ("extended", "all") else [])


def select_scenarios(sets: str | None = None, scenarios: Sequence[str] | None = None) -> list[str]:
    """The scenarios to run: `scenarios` when given (names or paths, restricted to the set
    `sets` when that is given too), else every scenario of `sets` (default "all").

    ValueError when `sets` is not an allowed value, or a listed shipped scenario belongs to
    the other set.
    """
    if scenarios is None:
        return set_scenarios(sets or "all")
    if sets is None or sets == "all":
        return list(scenarios)
    allowed, shipped = set_scenarios(sets), set_scenarios("all")
    for spec in scenarios:
        name = Path(spec).stem
        if name not in allowed and name in shipped:
            raise FieldError("scenario", name, ", ".join(allowed),
                             f"scenario {name!r} is not in set {sets!r}; that set has: {', '.join(allowed)}")
    return list(scenarios)


__all__ = ["SET_CHOICES", "PAPER_CONTROLLERS", "PaperEntry", "paper_set", "extended_set", "set_of", "set_scenarios",
           "select_scenarios"]
