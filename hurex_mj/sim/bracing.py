"""The `brace` safe state's law: exhaust the PMA that fills by itself, balance it with its antagonist, and where that drives the knee.

A stuck-open inlet cannot be closed: its PMA is exhausted fully and its antagonist filled
fully, so co-contraction balances it near mid-range, at most at the supply (<= the rating).
An antagonist that itself rose by itself (a suspect: a valve that may not vent) is held
rather than filled toward a ceiling it could not leave; one whose runaway was confirmed too
is exhausted as well. Filling the antagonist drives the knee its way (a flexor braced:
toward extension) once the braced PMA stops filling: past that soft limit the supervisor
brakes (:mod:`hurex_mj.sim.escalation`).
"""

from __future__ import annotations


def brace_duties(braced: int, antagonist_suspected: bool, antagonist_confirmed: bool) -> tuple[float, float]:
    """The duties (flexor, extensor) of a brace against PMA `braced` (0 flexor, 1 extensor)."""
    fill = -1.0 if antagonist_confirmed else 0.0 if antagonist_suspected else 1.0
    return (-1.0, fill) if braced == 0 else (fill, -1.0)


def past_braced_limit(braced: int, knee: float, knee_min: float, knee_max: float) -> float | None:
    """The soft limit (rad) the knee is past on the side a brace against PMA `braced` drives
    it toward, or None (inside it, or past the other one, where the runaway drives it)."""
    if braced == 0:
        return knee_min if knee < knee_min else None
    return knee_max if knee > knee_max else None


__all__ = ["brace_duties", "past_braced_limit"]
