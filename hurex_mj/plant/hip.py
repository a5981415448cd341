"""What the plant needs from the prescribed hip angle: ``state(t)``, and the default hip held still.

A trajectory with a record (``native_record()``, :mod:`hurex_mj.plant.records`) runs in the
compiled control callback; any other object with ``state`` runs in the Python one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from hurex_mj.plant.layout import HIP_CONSTANT
from hurex_mj.plant.records import RecordedTrajectory, hip_derivatives, own_record


class Trajectory(Protocol):
    """A time trajectory evaluated inside MuJoCo's step (plain floats)."""

    def state(self, t: float) -> tuple[float, float, float]:
        """(angle rad, velocity rad/s, acceleration rad/s^2) at time t s."""
        ...


@dataclass(frozen=True)
class Constant(RecordedTrajectory):
    """A constant angle, rad (the twin's hip when none is prescribed: held at 0 rad)."""

    angle: float = 0.0

    def native_record(self) -> tuple[float, ...]:
        """This trajectory's record (:mod:`hurex_mj.plant.records`), which ``state`` evaluates."""
        return (HIP_CONSTANT, self.angle)

    def derivatives(self, t: float) -> tuple[float, float, float, float]:
        return hip_derivatives(own_record(self), 0, t)
