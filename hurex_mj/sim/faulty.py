"""A controller wrapped with the controller faults of a scenario (missed or late tick, raising, NaN duties).

The wrapper reports each tick's simulated latency as ``latency`` (s): 0 normally, the
fault's `latency` while a late-tick fault is active. The supervisor's watchdog reads that
rather than the wall clock, so a run's events do not depend on how busy the machine is.
"""

from __future__ import annotations

import math
from typing import Any, Sequence


class ControllerFault(RuntimeError):
    """Raised by a controller under a ``controller_raise`` fault."""


class FaultyController:
    """`controller` with `faults` (controller kinds of :mod:`hurex_mj.plant.faults`) applied."""

    def __init__(self, controller: Any, faults: Sequence[Any]) -> None:
        self.inner = controller
        self.faults = tuple(faults)
        self.sample_time = controller.sample_time
        self.latency = 0.0

    def __getattr__(self, name: str) -> Any:  # options, gains ... of the wrapped controller
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    def reset(self) -> None:
        self.latency = 0.0
        self.inner.reset()

    def step(self, t: float, measurement: Any, reference: Any) -> tuple[float, float] | None:
        active = [f.kind for f in self.faults if f.active(t)]
        self.latency = max((f.latency for f in self.faults if f.kind == "controller_late_tick" and f.active(t)),
                           default=0.0)
        if "controller_raise" in active:
            raise ControllerFault(f"injected controller fault at t = {t:.3f} s")
        if "controller_missed_tick" in active:
            return None
        duties = self.inner.step(t, measurement, reference)
        if "controller_nonfinite" in active:
            return math.nan, math.nan
        return duties


__all__ = ["FaultyController", "ControllerFault"]
