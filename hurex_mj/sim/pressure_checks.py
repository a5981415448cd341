"""The pressure model checks: each PMA's pressure against the model's one-tick prediction, and a held suspect's confirmation.

Every tick each PMA's measured pressure is compared with the prediction of the pneumatic
model (:class:`hurex_mj.sim.pressure_model.PressurePredictor`, from the last measurement
and the duties sent). The residuals are summed over ``pressure_window`` ticks (running
sums: the window telescopes to the difference of two readings, so the sensors' noise does
not add up) and compared with ``pressure_tolerance`` plus ``pressure_model_error`` of the
predicted changes. Filling with no inlet asked is ``pressure_rise``, rising otherwise (a
valve that does not vent) ``pressure_stuck``, falling ``pressure_fall``. A held suspected
runaway (:data:`hurex_mj.sim.escalation.SUSPECTED_RUNAWAY`), of either PMA, is watched from
its trip on: its residual summed since then, beyond the same tolerance while its pressure
keeps rising, confirms it (the supervisor's escalation). The same window says when a PMA
follows the model again (:meth:`PressureChecks.follows`: its full window within the
tolerance for ``brace_release`` s in a row), which releases a brace.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Collection

#: ``trip(t, cause, values, pma)``: a trip of `cause` on PMA `pma` (a pressure_rise: it filled by itself).
PressureTrip = Callable[[float, str, tuple, int], None]
#: ``escalate(t, pma, values)``: PMA `pma`, a watched suspect, keeps filling by itself.
Escalate = Callable[[float, int, tuple], None]


class PressureChecks:
    """The pressure checks of one run (mutable: the windows, the suspect, the tick; :meth:`reset` with the run)."""

    def __init__(self, settings: Any, pressure_noise: float = 0.0, sample_time: float = 0.01) -> None:
        self.window = settings.pressure_window
        #: Ticks in a row a full window must stay within the tolerance for :meth:`follows`.
        self.release_ticks = max(1, round(settings.brace_release / sample_time))
        self.model_error = settings.pressure_model_error
        # the pressure window's residual telescopes to the difference of two readings: the
        # pressure sensors' noise (1 sigma, bar) widens it by 6 sigma of that difference
        self.tolerance = settings.pressure_tolerance + 6.0 * math.sqrt(2.0) * pressure_noise
        self.reset()

    def reset(self) -> None:
        """Empty the windows, forget the suspect (a new run)."""
        window = self.window
        self._residuals = ([0.0] * window, [0.0] * window)
        self._changes = ([0.0] * window, [0.0] * window)
        self._sums = [0.0, 0.0, 0.0, 0.0]  # running sums of the two windows: residual 0, 1, change 0, 1
        #: The checks' tick count (the window's slot; the tick a suspect was named at).
        self.tick = 0
        #: Each PMA's watched suspected runaway (None: not watched): [pressure at the trip,
        #: residual since, predicted changes since, trip tick].
        self.suspects: list[list | None] = [None, None]
        self._filled = [0, 0]  # ticks since each PMA's window was last emptied
        #: Ticks in a row each PMA's full window has been within the tolerance.
        self.following = [0, 0]
        #: The largest window residual over its threshold so far (>= 1 is a trip): the margin
        #: a fault-free run leaves before a false alarm.
        self.peak_ratio = 0.0

    def watch(self, k: int) -> bool:
        """Watch PMA `k` as a suspected runaway from this tick on (False: it already is)."""
        if self.suspects[k] is not None:
            return False
        self.suspects[k] = [None, 0.0, 0.0, self.tick]
        return True

    def follows(self, k: int) -> bool:
        """Whether PMA `k` follows the model again: its full window within the tolerance for
        :attr:`release_ticks` ticks in a row (the window alone telescopes to two readings)."""
        return self.following[k] >= self.release_ticks

    def check(self, t: float, pressures: tuple[float, float], predicted: tuple[float, float],
              last: tuple[float, float], sent: tuple[float, float], causes: Collection[Any],
              trip: PressureTrip, escalate: Escalate) -> None:
        """Each PMA's pressure (bar gauge) against the model's prediction `predicted` made from
        the `last` pressures and the duties `sent`: the window (a trip of a cause whose
        ``(cause, pma)`` is not in `causes`) and, for each watched suspect, the sum since its
        trip (an escalation)."""
        slot, sums = self.tick % self.window, self._sums
        error, tolerance = self.model_error, self.tolerance
        for k, pressure in enumerate(pressures):
            prediction = predicted[k]
            residual, change = pressure - prediction, abs(prediction - last[k])
            residuals, changes = self._residuals[k], self._changes[k]
            sums[k] += residual - residuals[slot]  # running sums: the window's residual telescopes,
            sums[2 + k] += change - changes[slot]  # so the measurement noise does not add up
            residuals[slot], changes[slot] = residual, change
            total, allowed = sums[k], tolerance + error * sums[2 + k]
            ratio = abs(total) / allowed
            if ratio > self.peak_ratio:
                self.peak_ratio = ratio
            self._filled[k] += 1
            if ratio > 1.0:
                self.following[k] = 0
                # filling by itself (rising with no inlet asked) vs a valve that does not vent
                filling = total > 0.0 and pressure > last[k] and sent[k] <= 0.0
                cause = "pressure_fall" if total < 0.0 else ("pressure_rise" if filling else "pressure_stuck")
                if (cause, k) not in causes:
                    trip(t, cause, (("pma", float(k)), ("pressure_bar", pressure), ("predicted_bar", prediction),
                                    ("window_residual_bar", total)), k)
                    residuals[:], changes[:] = [0.0] * len(residuals), [0.0] * len(changes)  # new cause, new evidence
                    sums[k] = sums[2 + k] = 0.0
                    self._filled[k] = 0
            elif self._filled[k] >= self.window:
                self.following[k] += 1
            suspect = self.suspects[k]
            if suspect is not None and self.tick != suspect[3]:
                if suspect[0] is None:  # from the reading of the trip's tick on
                    suspect[0] = last[k]
                suspect[1] += residual
                suspect[2] += change
                if suspect[1] > tolerance + error * suspect[2] and pressure > suspect[0]:
                    self.suspects[k] = None
                    self.following[k] = 0  # a brace starts here: it is released by what follows, not by what was
                    escalate(t, k, (("pma", float(k)), ("pressure_bar", pressure),
                                    ("pressure_at_trip_bar", suspect[0]), ("residual_since_trip_bar", suspect[1])))
        self.tick += 1


__all__ = ["PressureChecks"]
