"""A controller wrapped with the controller faults of a scenario (missed or late tick, raising, NaN duties).

Each active fault's kind says what it does to the answer
(:class:`hurex_mj.plant.faults.ControllerFaultKind`); this wrapper only asks them, in
their order of precedence. It reports each tick's simulated latency as ``latency`` (s):
0 normally, the largest a fault active at the tick gives (a late tick's `latency`), or the
wrapped controller's own ``latency`` if it reports a larger one. The
supervisor's watchdog reads that rather than the wall clock, so a run's events do not
depend on how busy the machine is.
"""

from __future__ import annotations

from functools import partial
from typing import Any, Sequence

from hurex_mj.plant.faults import ControllerFault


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
        active = sorted((f for f in self.faults if f.active(t)), key=lambda f: f.precedence)
        self.latency = max((f.tick_latency() for f in active), default=0.0)
        asked = []

        def ask_inner() -> tuple[float, float] | None:
            asked.append(True)
            return self.inner.step(t, measurement, reference)

        answer = ask_inner
        for fault in reversed(active):  # the first in precedence is asked first
            answer = partial(fault.answer, t, answer)
        duties = answer()
        if asked:  # a controller that measures its own latency (the bridge's remote one) adds it
            self.latency = max(self.latency, getattr(self.inner, "latency", 0.0))
        return duties


__all__ = ["FaultyController", "ControllerFault"]
