"""The supervisor's watchdog on the controller's answer: an exception, a missed or late tick, duties that are not two finite numbers."""

from __future__ import annotations

import math
from typing import Any, Callable

#: ``trip(t, cause, values, detail="")``: the supervisor's latch.
Trip = Callable[..., None]


def checked_answer(t: float, answer: Any, latency: float, latency_limit: float, trip: Trip) -> tuple[float, float] | None:
    """The controller's two duties, or None when it gave none usable; `answer` is two duties,
    None (a missed tick) or the exception it raised, `latency` s after the reading (late
    beyond `latency_limit` s). Every violation is handed to `trip`."""
    if isinstance(answer, BaseException):
        trip(t, "controller_exception", (("latency_s", latency),), detail=f"{type(answer).__name__}: {answer}")
        return None
    if answer is None:
        trip(t, "controller_missed_tick", (("latency_s", latency),))
        return None
    if latency > latency_limit:
        trip(t, "controller_late_tick", (("latency_s", latency),))
    try:
        u0, u1 = float(answer[0]), float(answer[1])
    except (TypeError, ValueError, IndexError):
        trip(t, "controller_nonfinite", (), detail=f"answer {answer!r} is not two duties")
        return None
    if not (math.isfinite(u0) and math.isfinite(u1)):  # each: a sum of two huge duties overflows
        trip(t, "controller_nonfinite", (("duty0", u0), ("duty1", u1)))
        return None
    return u0, u1


__all__ = ["checked_answer"]
