"""The knee encoder's plausibility against its velocity channel: a jump, a frozen reading, a drift.

The twin's velocity channel is a separate estimate (:mod:`hurex_mj.plant.sensors`), so the
encoder's motion over a tick can be checked against what the velocity explains (trapezoid
over the tick). The frozen and drift checks are leaky sums (time constant ``1 / (1 - LEAK)``
ticks): the sensors' noise stays bounded in them, a fault builds up.
"""

from __future__ import annotations

import math
from typing import Any, Callable

#: Per-tick factor of the leaky sums of the encoder checks: a 50-tick (0.5 s) time constant.
LEAK = 0.98

Trip = Callable[[float, str, tuple], None]


class EncoderChecks:
    """The knee encoder checks of one run (mutable: two leaky sums; :meth:`reset` with the run)."""

    def __init__(self, settings: Any, sample_time: float, knee_noise: float = 0.0) -> None:
        # the encoder's datasheet noise (1 sigma, rad) widens its checks: 6 sigma of a difference
        self.jump_tolerance = settings.jump_tolerance + 6.0 * math.sqrt(2.0) * knee_noise
        self.tolerance = settings.frozen_tolerance + 6.0 * math.sqrt(2.0) * knee_noise
        self.sample_time = float(sample_time)
        self.reset()

    def reset(self) -> None:
        """Forget the leaky sums (a new run)."""
        self.frozen_since = self.disagreement = 0.0

    def check(self, t: float, knee: float, velocity: float, last_knee: float, last_velocity: float,
              trip: Trip) -> None:
        """This tick's reading (`knee` rad, `velocity` rad/s) against the last one's; a
        violation is handed to `trip(t, cause, values)`."""
        moved = knee - last_knee
        expected = 0.5 * (velocity + last_velocity) * self.sample_time
        jumped, self.frozen_since, frozen = jump_and_freeze(moved, expected, self.frozen_since, self.jump_tolerance,
                                                            self.tolerance)
        if jumped:
            trip(t, "encoder_jump", (("knee_rad", knee), ("previous_rad", last_knee), ("expected_motion_rad", expected)))
        if frozen:
            trip(t, "encoder_frozen", (("knee_rad", knee), ("velocity_motion_rad", self.frozen_since)))
        self.disagreement = self.disagreement * LEAK + (moved - expected)
        if abs(self.disagreement) > self.tolerance:
            trip(t, "encoder_velocity_mismatch", (("knee_rad", knee), ("disagreement_rad", self.disagreement)))


def jump_and_freeze(moved: float, expected: float, frozen_since: float, jump_tolerance: float,
                    frozen_tolerance: float) -> tuple[bool, float, bool]:
    """One encoder's two checks over a tick, the knee's and the hip's alike: it moved `moved`
    where `expected` was explained (rad). Returns (a jump beyond `jump_tolerance`, the leaky
    sum of the motion explained while the reading repeats, that sum beyond `frozen_tolerance`)."""
    frozen_since = (frozen_since * LEAK + expected) if moved == 0.0 else 0.0
    return abs(moved - expected) > jump_tolerance, frozen_since, abs(frozen_since) > frozen_tolerance


__all__ = ["LEAK", "EncoderChecks", "jump_and_freeze"]
