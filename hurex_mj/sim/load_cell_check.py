"""The load cells against eq 10: each cable's reading vs the force its PMA gives at the measured pressure and knee.

A reading off by more than ``force_tolerance`` (at least 6 sigma of the load cells' stated
noise) for ``persistence`` ticks in a row trips ``force_mismatch`` (a load cell or a cable
fault: the pneumatics cannot give that force).
"""

from __future__ import annotations

from typing import Any, Callable

from hurex_mj.core.units import EQ14_OFFSET_RAD, PERCENT_PER_M
from hurex_mj.physics import pneumatic_kernel as kernel
from hurex_mj.physics.params import TwinParams

Trip = Callable[[float, str, tuple], None]


class LoadCellCheck:
    """The eq 10 check of one run (mutable: the strikes in a row per load cell; :meth:`reset` with the run)."""

    def __init__(self, settings: Any, nominal: TwinParams, force_noise: float = 0.0) -> None:
        # the chosen tolerance covers the realistic load cells' noise; a noisier load cell
        # (1 sigma `force_noise`, N) widens it to 6 sigma, as its pressure sensors widen the pressure check
        self.tolerance = max(settings.force_tolerance, 6.0 * force_noise)
        self.persistence = settings.persistence
        self._eq14 = (nominal.initial_contraction, nominal.pulley_radius)
        self.reset()

    def reset(self) -> None:
        """Forget the strikes (a new run)."""
        self.strikes = [0, 0]

    def check(self, t: float, knee: float, forces: tuple[float, float], pressures: tuple[float, float],
              trip: Trip) -> None:
        """Both load cells (N) against eq 10 at `pressures` (bar gauge) and `knee` (rad, eq 14's
        contractions); a persistent violation is handed to `trip(t, cause, values)`."""
        initial, radius = self._eq14
        contractions = (initial + radius * (knee + EQ14_OFFSET_RAD), initial + radius * (EQ14_OFFSET_RAD - knee))
        strikes = self.strikes
        for k, (force, pressure) in enumerate(zip(forces, pressures)):
            expected = kernel.force_n(contractions[k] * PERCENT_PER_M, pressure)
            if abs(force - expected) > self.tolerance:
                strikes[k] += 1
                if strikes[k] >= self.persistence:
                    trip(t, "force_mismatch", (("pma", float(k)), ("force_n", force), ("eq10_force_n", expected),
                                               ("pressure_bar", pressure)))
            else:
                strikes[k] = 0


__all__ = ["LoadCellCheck"]
