"""The controller interface every controller of the project implements.

Controllers are discrete-time systems with explicit internal state, in the style of
python-control / Drake: a declared sample time ``sample_time`` (s), ``reset()`` to the
initial state, and ``step(t, measurement, reference)`` that maps one sensor reading and
one reference sample to the two valve duties, held by the runner (zero-order hold) for
one sample time. Controllers see only :class:`hurex_mj.plant.sensors.Measurement` (never the
twin's ground truth) and only the nominal model parameters they were built with.
"""

from __future__ import annotations

from typing import Protocol

from hurex_mj.plant.sensors import Measurement
from hurex_mj.tasks.references import ReferenceSample


class Controller(Protocol):
    #: Sample time, s (0.01 s = the paper's 100 Hz CompactRIO).
    sample_time: float

    def reset(self) -> None:
        """Return to the initial internal state."""
        ...

    def step(self, t: float, measurement: Measurement, reference: ReferenceSample) -> tuple[float, float]:
        """Valve duties (flexor, extensor) in [-1, 1] for the next sample period."""
        ...


__all__ = ["Controller", "ReferenceSample"]
