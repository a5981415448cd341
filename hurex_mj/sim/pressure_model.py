"""The supervisor's pneumatic model: a PMA's pressure one controller tick ahead (eqs 7-9, 14).

:class:`PressurePredictor` knows the nominal device only (the model the controllers are
given: supply, valve areas, eq 9 volume, eq 14 geometry) and predicts from one
measurement and the duty sent. Plain floats; one call costs two to four volume
evaluations and, with a valve open, two flow evaluations (more for a big valve, see
:data:`STIFF_STEP`).
"""

from __future__ import annotations

from hurex_mj.core.units import EQ14_OFFSET_RAD, MAX_CONTRACTION_M, PA_PER_BAR
from hurex_mj.physics import pneumatic_kernel as kernel
from hurex_mj.physics.params import TwinParams

#: The flow substeps: one Heun step while the secant rate towards the pressure the air
#: flows to, times the tick, stays below this (a quarter of the way there), more beyond it
#: (a big valve), so a 2 mm^2 valve costs two flow evaluations and a 30 mm^2 one stays
#: accurate (checked against a 2,000-step integration in tests/sim/test_supervisor.py).
STIFF_STEP = 0.25


class PressurePredictor:
    """One-tick pressure predictions of the nominal device (immutable after construction)."""

    def __init__(self, nominal: TwinParams, sample_time: float, valve_areas: tuple[float, float],
                 leak_areas: tuple[float, float] = (0.0, 0.0)) -> None:
        air = nominal.pneumatics()
        self.sample_time = float(sample_time)
        self._flow = (air.discharge, air.critical_ratio, air.gamma, air.choked, air.unchoked)
        self._supply, self._atm = air.supply_pa, air.atmosphere_pa
        self._gamma, self._rt = air.gamma, air.gas_constant * air.temperature
        self.valve_areas, self.leak_areas = tuple(valve_areas), tuple(leak_areas)
        self._eq14 = (nominal.initial_contraction, nominal.pulley_radius)

    def predict(self, k: int, p_bar: float, knee: float, velocity: float, duty: float) -> float:
        """PMA k's pressure one tick ahead, bar gauge, with the knee moving at the measured
        speed (eq 14's contraction, eq 9's volume) and the nominal supply and valve areas.

        The tick is split (Strang): the compression of eq 8 over half the knee's travel done
        exactly (P V^gamma is constant while no air flows), the valves' flow (eqs 7-8) over
        the whole tick at the mid-tick volume, the other half of the compression. The flow
        is one Heun step, more only when the valve would move the pressure a large part of
        the way to where it flows towards (the supply when filling, the atmosphere when
        exhausting) within the tick (:data:`STIFF_STEP`), never past that pressure."""
        u = -1.0 if duty < -1.0 else (1.0 if duty > 1.0 else duty)
        area = self.valve_areas[k]
        inlet = u * area if u > 0.0 else 0.0
        exhaust = self.leak_areas[k] + (-u * area if u < 0.0 else 0.0)
        initial, radius = self._eq14
        sign = 1.0 if k == 0 else -1.0
        start = initial + radius * (EQ14_OFFSET_RAD + sign * knee)
        travel = radius * velocity * self.sample_time * sign
        # Readings beyond the PMA's stroke (a corrupt encoder or velocity channel) would give
        # eq 9 volumes it has no meaning for; the limit checks report those readings.
        v_start, v_mid, v_end = (kernel.volume_m3(_in_stroke(c)) for c in (start, start + 0.5 * travel, start + travel))
        gamma, atm = self._gamma, self._atm
        pressure = (p_bar * PA_PER_BAR + atm) * (v_start / v_mid) ** gamma
        if inlet > 0.0 or exhaust > 0.0:
            pressure = self._flow_step(pressure, inlet, exhaust, gamma * self._rt / v_mid)
        return (pressure * (v_mid / v_end) ** gamma - atm) / PA_PER_BAR

    def _flow_step(self, pressure: float, inlet: float, exhaust: float, scale: float) -> float:
        """The pressure (Pa) after one tick of the valves' flow alone; `scale` = gamma R T / V."""
        target = self._supply if inlet > 0.0 else self._atm
        lo, hi = (pressure, target) if pressure < target else (target, pressure)
        slope = self._rate(pressure, inlet, exhaust, scale)
        gap = target - pressure
        stiffness = self.sample_time * abs(slope / gap) if gap != 0.0 else 0.0
        steps = 1 if stiffness < STIFF_STEP else min(16, int(stiffness / STIFF_STEP) + 1)
        h = self.sample_time / steps
        for j in range(steps):
            if j:
                slope = self._rate(pressure, inlet, exhaust, scale)
            guess = min(max(pressure + h * slope, lo), hi)
            pressure = min(max(pressure + 0.5 * h * (slope + self._rate(guess, inlet, exhaust, scale)), lo), hi)
        return pressure

    def _rate(self, p: float, inlet: float, exhaust: float, scale: float) -> float:
        """Eq 8 with no volume change, Pa/s: the valves' net inflow (eq 7) times gamma R T / V."""
        cf, cr, g, ch, un = self._flow
        flow = kernel.mass_flow(inlet, self._supply, p, cf, cr, g, ch, un) if inlet > 0.0 else 0.0
        if exhaust > 0.0:
            flow -= kernel.mass_flow(exhaust, p, self._atm, cf, cr, g, ch, un)
        return scale * flow




def _in_stroke(contraction_m: float) -> float:
    """The contraction, m, within the PMA's stroke [0, 25 %] (Festo datasheet)."""
    return 0.0 if contraction_m < 0.0 else (MAX_CONTRACTION_M if contraction_m > MAX_CONTRACTION_M else contraction_m)


__all__ = ["PressurePredictor", "STIFF_STEP"]
