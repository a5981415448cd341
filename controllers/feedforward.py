"""Model-based feed-forward + the same feedback: the paper's controller (section 4.2, Fig 5).

The feedback path is exactly :class:`~hurex_mj.controllers.impedance_pid.ImpedancePID`
(same estimator, impedance and force PIDs, same gains), so a comparison with the
baseline isolates the feed-forward. The feed-forward adds, per PMA, a valve duty
computed from the reference alone with the NOMINAL model (eqs 1, 5, 9, 10, 12-14), and
makes the model's cable forces the force references (the impedance torque is added on
top, so the feedback only corrects):

1. Torque, eq 1 with the nominal J, B, G and the hip angle:
   tau = J a + B w + G sin(theta + theta_h), plus, when the hip moves, the hip coupling
   of the two-link leg that eq 1 (written for a fixed thigh) leaves out:
   J theta_h'' + m c l_t (theta_h'' cos theta + theta_h'^2 sin theta), with c = L/2 the
   shank's centre of mass and l_t the thigh length (the twin's MuJoCo dynamics contain
   it; it vanishes for the paper's fixed-hip sine). ``hip_coupling=False`` drops it.
   Its rate tau-dot uses the reference's knee jerk and hip jerk (analytic, from the
   references' derivatives).
2. Forces and force rates from the symmetric split (see impedance_pid):
   F_0,1 = F_n +- tau / (2 r), F-dot = +- tau-dot / (2 r), a cable at ``min_force`` when
   the torque would slacken it.
3. Contraction from eq 14 (x_i + r (theta + pi/4), x_i + r (pi/4 - theta)) and its rate.
4. Pressure from eq 10 (or a surface fitted in its layout, ``eq10_coefficients``), P(c, F),
   and its rate by differentiating it:
   P-dot = (d offset/dc + F d slope/dc) c-dot + slope(c) F-dot (bar/s -> Pa/s, absolute).
5. Volume and its rate from eq 9 and eq 14: V(x), V-dot = dV/dx x-dot.
6. Mass flow from eq 13: m-dot = P-dot V / (gamma R T) + P V-dot / (R T).
7. Valve area from eq 12, A_v = m-dot / Lambda, with the branch by the flow's sign: inlet
   from the supply (Lambda(P_supply, P)) when m-dot > 0, exhaust to atmosphere
   (Lambda(P, P_atm)) when m-dot < 0; duty = +-A_v / A_max, clipped to [-1, 1].

The valve duty is held for a whole sample (zero-order hold), so the model is evaluated at
the middle of the coming sample, t + T/2 (``lead``), by a Taylor shift of the reference
sample with its jerk: the held duty then delivers the mass the model needs over the
sample to second order. The force references of the feedback are the model's forces at
the tick itself (what the load cells should read now). Every pneumatic formula comes from
:mod:`hurex_mj.physics.pneumatic_kernel`; nothing is duplicated here.

Both refinements matter where the hip moves and the reference is fast: without the hip
coupling the model misses the two-link torque that MuJoCo's dynamics contain
(``tests/controllers/test_controllers.py`` compares the model's torque with MuJoCo's inverse
dynamics on the gait), and without the lead the held duty is half a sample late.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from hurex_mj.controllers.base import ReferenceSample
from hurex_mj.controllers.gains import FeedbackGains
from hurex_mj.controllers.impedance_pid import ImpedancePID, split_torque_rate
from hurex_mj.core.fields import Field, FieldError, Flag, Vector, check_declared, declare, declared
from hurex_mj.core.units import EQ14_OFFSET_RAD, PA_PER_BAR, PERCENT_PER_M
from hurex_mj.physics import pneumatic_kernel as kernel
from hurex_mj.physics.params import TwinParams


@dataclass(frozen=True)
class FeedforwardSettings:
    """The feed-forward path's own settings (the feedback path's are FeedbackGains)."""

    hip_coupling: bool = declare(True, Flag("the two-link leg's dynamics: eq 1 is written for a fixed thigh (module docstring)"),
                                 "include the hip coupling of the two-link leg that eq 1 leaves out")
    lead: float | None = declare(None, Field("s", 0.0, 0.1, "ten sample times at most"),
                                 "evaluate the model this far ahead (default: half a sample time)")
    eq10_coefficients: tuple[float, ...] | None = declare(
        None, Vector(kernel.EQ10_NAMES, Field("eq 10's units (bar, %, N)", -1.0e3, 1.0e3,
                                              "a surface fitted in eq 10's layout, e.g. by `hurex-mj identify pma`")),
        "the force-contraction-pressure surface the model inverts (default: the paper's eq 10)")

    def __post_init__(self) -> None:
        check_declared(self)


class FeedforwardPID(ImpedancePID):
    """Model-based feed-forward (eqs 12-14) in parallel with the ImpedancePID feedback."""

    name = "ff_pid"

    @classmethod
    def option_fields(cls) -> dict[str, dataclasses.Field]:
        """Every option: the feedback gains and the feed-forward settings."""
        return {**super().option_fields(), **{f.name: f for f in dataclasses.fields(FeedforwardSettings)}}

    def __init__(self, nominal: TwinParams | None = None, gains: FeedbackGains | None = None, *,
                 settings: FeedforwardSettings | None = None, **changes: object) -> None:
        """As :class:`ImpedancePID`, plus `settings` (default :class:`FeedforwardSettings`);
        `changes` may name any FeedbackGains or FeedforwardSettings field."""
        own = {k: changes.pop(k) for k in list(changes) if k in declared(FeedforwardSettings)}
        super().__init__(nominal, gains, **changes)
        self.settings = dataclasses.replace(settings or FeedforwardSettings(), **own)
        p = self.nominal
        self.hip_coupling = self.settings.hip_coupling
        self.lead = 0.5 * self.sample_time if self.settings.lead is None else self.settings.lead
        if not self.lead <= 10.0 * self.sample_time:
            allowed = f"[0, {10 * self.sample_time:g}] s"
            raise FieldError("lead", self.settings.lead, allowed,
                             f"lead = {self.settings.lead!r} s is outside the allowed range {allowed}")
        # Nominal constants as plain floats (the hot path uses no numpy).
        self._inertia = float(p.knee_inertia)
        self._friction = float(p.knee_friction)
        self._gravity = float(p.gravity_coefficient)
        self._coupling = float(p.shank_mass * 0.5 * p.shank_length * p.thigh_length) if self.hip_coupling else 0.0
        self._hip_inertia = self._inertia if self.hip_coupling else 0.0
        self._xi = float(p.initial_contraction)
        self._air = p.pneumatics()
        coefficients = self.settings.eq10_coefficients
        #: (offset terms p00 p10 p20 p30, slope terms p01 p11 p21) of the surface, None: eq 10 itself.
        self._surface = None if coefficients is None else (
            (coefficients[0], coefficients[1], coefficients[3], coefficients[5]),
            (coefficients[2], coefficients[4], coefficients[6]))

    def reset(self) -> None:
        super().reset()
        #: Last tick's model quantities per PMA (for tests and logging).
        self.model_pressures_pa = (0.0, 0.0)
        self.model_mass_flows = (0.0, 0.0)

    # ---- the model chain ----
    def torque(self, angle: float, velocity: float, acceleration: float, hip_angle: float,
               hip_velocity: float, hip_acceleration: float) -> float:
        """Eq 1 (+ the hip coupling if enabled): the knee torque the reference needs, N m."""
        return self.torque_and_rate(angle, velocity, acceleration, 0.0, hip_angle, hip_velocity,
                                    hip_acceleration, 0.0)[0]

    def torque_and_rate(self, angle: float, velocity: float, acceleration: float, jerk: float,
                        hip_angle: float, hip_velocity: float, hip_acceleration: float,
                        hip_jerk: float) -> tuple[float, float]:
        """(tau N m, tau-dot N m/s) along the reference."""
        s, c = math.sin(angle + hip_angle), math.cos(angle + hip_angle)
        tau = self._inertia * acceleration + self._friction * velocity + self._gravity * s
        rate = self._inertia * jerk + self._friction * acceleration + self._gravity * c * (velocity + hip_velocity)
        if self._coupling:
            sk, ck = math.sin(angle), math.cos(angle)
            w2 = hip_velocity * hip_velocity
            tau += self._hip_inertia * hip_acceleration + self._coupling * (hip_acceleration * ck + w2 * sk)
            rate += self._hip_inertia * hip_jerk + self._coupling * (
                hip_jerk * ck - hip_acceleration * sk * velocity + 2.0 * hip_velocity * hip_acceleration * sk
                + w2 * ck * velocity)
        return tau, rate

    def pma_flow(self, contraction_m: float, contraction_rate: float, force: float,
                 force_rate: float) -> tuple[float, float]:
        """(P Pa abs, m-dot kg/s) of one PMA holding `force` N (changing at `force_rate` N/s)
        at `contraction_m` m (changing at `contraction_rate` m/s): eqs 9, 10, 13."""
        air = self._air
        pct = contraction_m * PERCENT_PER_M
        pct_rate = contraction_rate * PERCENT_PER_M
        if self._surface is None:
            slope, offset = kernel.eq10_slope_bar_per_n(pct), kernel.eq10_offset_bar(pct)
            offset_rate, slope_rate = kernel.eq10_offset_rate(pct), kernel.eq10_slope_rate(pct)
        else:
            (p00, p10, p20, p30), (p01, p11, p21) = self._surface
            slope, offset = kernel.poly31_slope(pct, p01, p11, p21), kernel.poly31_offset(pct, p00, p10, p20, p30)
            offset_rate = kernel.poly31_offset_rate(pct, p10, p20, p30)
            slope_rate = kernel.poly31_slope_rate(pct, p11, p21)
        pressure = (offset + slope * force) * PA_PER_BAR + air.atmosphere_pa
        pressure_rate = ((offset_rate + slope_rate * force) * pct_rate + slope * force_rate) * PA_PER_BAR
        volume = kernel.volume_m3(contraction_m)
        volume_rate = kernel.volume_slope_m2(contraction_m) * contraction_rate
        flow = kernel.mass_flow_for_pressure_rate(pressure, pressure_rate, volume, volume_rate,
                                                  air.gamma, air.gas_constant, air.temperature)
        return pressure, flow

    def duty_for_flow(self, pressure: float, flow: float) -> float:
        """Eq 12 with the branch by the sign of `flow`: the signed duty (clipped to [-1, 1])."""
        air = self._air
        if flow > 0.0:
            if pressure >= air.supply_pa:
                return 1.0
            lam = kernel.flow_function(air.supply_pa, pressure, air.discharge, air.critical_ratio, air.gamma,
                                       air.choked, air.unchoked)
            duty = flow / (lam * air.valve_area_max)
            return duty if duty < 1.0 else 1.0
        if flow < 0.0:
            if pressure <= air.atmosphere_pa:
                return -1.0
            lam = kernel.flow_function(pressure, air.atmosphere_pa, air.discharge, air.critical_ratio, air.gamma,
                                       air.choked, air.unchoked)
            duty = flow / (lam * air.valve_area_max)
            return duty if duty > -1.0 else -1.0
        return 0.0

    def feedforward(self, t: float, reference: ReferenceSample) -> tuple[float, float, float]:
        r = reference
        hip_jerk = r.hip_jerk
        tau_now = self.torque(r.angle, r.velocity, r.acceleration, r.hip_angle, r.hip_velocity,
                              r.hip_acceleration)
        # The reference at the middle of the coming hold (Taylor shift with the jerk).
        h = self.lead
        h2, h3 = h * h / 2.0, h * h * h / 6.0
        angle = r.angle + h * r.velocity + h2 * r.acceleration + h3 * r.jerk
        velocity = r.velocity + h * r.acceleration + h2 * r.jerk
        acceleration = r.acceleration + h * r.jerk
        hip_angle = r.hip_angle + h * r.hip_velocity + h2 * r.hip_acceleration + h3 * hip_jerk
        hip_velocity = r.hip_velocity + h * r.hip_acceleration + h2 * hip_jerk
        hip_acceleration = r.hip_acceleration + h * hip_jerk
        tau, tau_rate = self.torque_and_rate(angle, velocity, acceleration, r.jerk, hip_angle, hip_velocity,
                                             hip_acceleration, hip_jerk)
        f0, f1, f0_rate, f1_rate = split_torque_rate(tau, tau_rate, self.radius, self.cocontraction_force,
                                                     self.min_force)
        radius = self.radius
        base = self._xi + radius * EQ14_OFFSET_RAD
        p0, m0 = self.pma_flow(base + radius * angle, radius * velocity, f0, f0_rate)
        p1, m1 = self.pma_flow(base - radius * angle, -radius * velocity, f1, f1_rate)
        self.model_pressures_pa = (p0, p1)
        self.model_mass_flows = (m0, m1)
        return tau_now, self.duty_for_flow(p0, m0), self.duty_for_flow(p1, m1)


__all__ = ["FeedforwardPID"]
