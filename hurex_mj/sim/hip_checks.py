"""The hip encoder's plausibility against the hip drive's command: a frozen reading, a jump, a reading off the command.

The twin's hip is driven to the reference's hip angle (computed torque, :mod:`hurex_mj.plant.hip`),
so the reference sample is the hip's command and the hip encoder must read it, delayed as
the hip channel is (``hip_delay``: the reading at t is the hip at t - delay; the command
then is interpolated between the ticks' samples). Three checks against it:

| cause | trips when |
|---|---|
| `hip_command_mismatch` | the reading differs from the command by more than ``hip_tolerance`` |
| `hip_jump` | the reading moved over the tick more than ``hip_jump_tolerance`` beyond the command's motion |
| `hip_frozen` | the reading repeats one value while the command moved more than ``hip_frozen_tolerance`` (leaky sum, the knee encoder's :data:`~hurex_mj.sim.encoder_checks.LEAK`) |

A non-finite reading is the supervisor's ``sensor_nan``; here it only clears the history.
Without a reference sample there is no command: nothing is checked.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any, Callable

from hurex_mj.sim.encoder_checks import jump_and_freeze

Trip = Callable[[float, str, tuple], None]


class HipChecks:
    """The hip encoder checks of one run (mutable: the command's recent samples, the last
    reading, a leaky sum; :meth:`reset` with the run)."""

    def __init__(self, settings: Any, sample_time: float, hip_noise: float = 0.0, hip_delay: float = 0.0) -> None:
        # the encoder's noise (1 sigma, rad) widens the checks like the knee's: 6 sigma of a
        # reading against the noise-free command, 6 sigma of a difference of two readings
        self.tolerance = settings.hip_tolerance + 6.0 * hip_noise
        self.jump_tolerance = settings.hip_jump_tolerance + 6.0 * math.sqrt(2.0) * hip_noise
        self.frozen_tolerance = settings.hip_frozen_tolerance + 6.0 * math.sqrt(2.0) * hip_noise
        self.delay = float(hip_delay)
        self._commands: deque[tuple[float, float]] = deque(maxlen=int(math.ceil(self.delay / sample_time)) + 2)
        self.reset()

    def reset(self) -> None:
        """Forget the history (a new run)."""
        self._commands.clear()
        self._last: tuple[float, float] | None = None  # reading, command it was compared with
        self.frozen_since = 0.0

    def _command(self, t: float) -> float:
        """The command at t s: linear between the recorded ticks around it (the oldest before them)."""
        newer = None
        for sample in reversed(self._commands):
            if sample[0] <= t:
                if newer is None:
                    return sample[1]
                (t0, h0), (t1, h1) = sample, newer
                return h0 + (h1 - h0) * (t - t0) / (t1 - t0)
            newer = sample
        return self._commands[0][1]

    def check(self, t: float, hip: float, reference: Any, trip: Trip) -> None:
        """This tick's hip reading `hip` (rad) against the command of the reference sample
        `reference` (its ``hip_angle``, rad); a violation is handed to `trip(t, cause, values)`."""
        if reference is None:
            self._last = None
            return
        self._commands.append((float(t), float(reference.hip_angle)))
        if not math.isfinite(hip):
            self._last = None
            return
        command = self._command(t - self.delay) if self.delay > 0.0 else self._commands[-1][1]
        if abs(hip - command) > self.tolerance:
            trip(t, "hip_command_mismatch", (("hip_rad", hip), ("command_rad", command)))
        last = self._last
        if last is not None:
            moved, commanded = hip - last[0], command - last[1]
            jumped, self.frozen_since, frozen = jump_and_freeze(moved, commanded, self.frozen_since,
                                                                self.jump_tolerance, self.frozen_tolerance)
            if jumped:
                trip(t, "hip_jump", (("hip_rad", hip), ("previous_rad", last[0]), ("command_motion_rad", commanded)))
            if frozen:
                trip(t, "hip_frozen", (("hip_rad", hip), ("command_motion_rad", self.frozen_since)))
        self._last = (hip, command)


__all__ = ["HipChecks"]
