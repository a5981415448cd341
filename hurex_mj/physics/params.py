"""Parameters of the twin: one frozen dataclass, every field with unit, range and source.

``TwinParams()`` is the nominal device of the paper; ``TwinParams(shank_mass=6.0)`` or
``TwinParams().replace(shank_mass=6.0)`` a variant. Every value is checked on
construction and a bad one raises ``ValueError`` naming the field, its unit and its
allowed range. :func:`parameter_table` renders the table of docs/parameters.md.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from hurex_mj.core import units
from hurex_mj.core.fields import (
    Field,
    FieldError,
    InputError,
    check_declared,
    declare,
    declared,
    spec_range,
    unknown_names,
)
from hurex_mj.physics import pneumatic_kernel as kernel


def _param(default: float, unit: str, low: float, high: float, source: str,
           low_open: bool = False, high_open: bool = False) -> Any:
    """A TwinParams field declared with its unit, allowed range and source."""
    return declare(default, Field(unit, low, high, source, low_open=low_open, high_open=high_open))


@dataclass(frozen=True)
class TwinParams:
    """Physical and numerical parameters of the HuREx knee twin (SI units unless stated)."""

    shank_mass: float = _param(4.0, "kg", 0.0, 50.0, "assumed, the paper gives no mass: an adult's shank and foot "
                               "(about 6 % of body mass, Winter's anthropometric table) with the device's cuff",
                               low_open=True)
    shank_length: float = _param(0.45, "m", 0.0, 1.0, "assumed, the paper gives no length: an adult's knee to sole",
                                 low_open=True)
    knee_friction: float = _param(10.0, "N m s/rad", 0.0, 100.0, "paper eq 3, B = 10")
    gravity: float = _param(9.81, "m/s^2", 0.0, 20.0, "standard gravity")
    thigh_mass: float = _param(7.0, "kg", 0.0, 50.0, "assumed; only changes the hip torque, not the knee", low_open=True)
    thigh_length: float = _param(0.42, "m", 0.0, 1.0, "assumed: hip to knee axis", low_open=True)
    pulley_radius: float = _param(0.02, "m", 0.0, 0.2, "paper eq 6, r = 0.02", low_open=True)
    initial_contraction: float = _param(0.015, "m", 0.0, 0.075, "x_i of eq 14, chosen (the paper gives none): with "
                                        "r = 0.02 m a PMA reaches zero contraction at pi/4 + x_i/r = 1.535 rad, "
                                        "just beyond knee_limit")
    knee_limit: float = _param(1.5, "rad", 0.0, math.pi, "chosen: both PMAs stay within 0-25 % (see assets README)", low_open=True)
    supply_pressure_bar: float = _param(6.0, "bar gauge", 0.0, 6.0, "Festo DMSP-40 maximum operating pressure", low_open=True)
    atmosphere_pa: float = _param(units.ATMOSPHERE_PA, "Pa abs", 50_000.0, 120_000.0, "ISO 2533 standard atmosphere")
    valve_area_max: float = _param(2.0e-6, "m^2", 0.0, 1.0e-4, "A_v(max) of eq 7, assumed (the paper gives no "
                                   "orifice size): a small fast-switching solenoid valve's, 1.6 mm bore; the "
                                   "valve_sizing sweep shows what depends on it", low_open=True)
    discharge_coefficient: float = _param(0.72, "-", 0.0, 1.0, "C_f of eq 7, assumed (the paper gives none): a "
                                          "typical small valve orifice's, between a sharp-edged orifice's 0.61 and "
                                          "a rounded one's", low_open=True)
    critical_ratio: float = _param(0.528, "-", 0.0, 1.0, "C_r of eq 7; (2/(gamma+1))^(gamma/(gamma-1)) = 0.528 for air", low_open=True, high_open=True)
    gamma: float = _param(1.4, "-", 1.0, 2.0, "ratio of specific heats of air", low_open=True)
    gas_constant: float = _param(287.0, "J/(kg K)", 0.0, 10_000.0, "specific gas constant of air", low_open=True)
    temperature: float = _param(293.15, "K", 0.0, 400.0, "supply air at 20 degC", low_open=True)
    overpressure_margin_bar: float = _param(
        2.0, "bar", 0.0, 10.0,
        "guard, not physics: how far above the supply a PMA may be compressed (eq 8) before the "
        "state is treated as impossible; above what a fast co-contracted release compresses "
        "(test_compression_above_supply_follows_model)")
    timestep: float = _param(0.001, "s", 0.0, 0.0025, "chosen by the convergence study (docs/internals.md); at most 2.5 ms: "
                             "the hip drive's explicit PD (200 rad/s) needs kv dt well below 2; it must also divide "
                             "the controller's period", low_open=True)

    def __post_init__(self) -> None:
        check_declared(self)  # numpy scalars become plain floats
        limit_max = self.zero_contraction_angle
        if self.knee_limit >= limit_max:
            raise FieldError(
                "knee_limit", self.knee_limit, f"(0, {limit_max:.4f}) rad",
                f"knee_limit = {self.knee_limit:g} rad is outside the allowed range (0, {limit_max:.4f}) rad: "
                f"beyond {limit_max:.4f} rad one PMA would reach negative contraction "
                f"(pi/4 + initial_contraction/pulley_radius)")
        c_max = self.initial_contraction + self.pulley_radius * (units.EQ14_OFFSET_RAD + self.knee_limit)
        if c_max > units.MAX_CONTRACTION_M + 1e-12:
            raise FieldError(
                "knee_limit", self.knee_limit, "0-25 % contraction of both PMAs",
                f"knee_limit = {self.knee_limit:g} rad lets a PMA contract {units.contraction_m_to_percent(c_max):.1f} % "
                "of its rest length; the allowed range is 0-25 % (Festo DMSP maximum contraction): "
                "reduce knee_limit, pulley_radius or initial_contraction")

    def replace(self, **changes: float) -> "TwinParams":
        """A copy with some fields changed (validated); unknown names raise ValueError."""
        check_names(changes)
        return dataclasses.replace(self, **changes)

    # ---- derived quantities (eqs 2, 4 and 14) ----
    @property
    def knee_inertia(self) -> float:
        """J = m L^2 / 3, kg m^2 (eq 2): uniform rod about its end."""
        return self.shank_mass * self.shank_length ** 2 / 3.0

    @property
    def gravity_coefficient(self) -> float:
        """G = L m g / 2, N m (eq 4)."""
        return 0.5 * self.shank_length * self.shank_mass * self.gravity

    @property
    def supply_pa(self) -> float:
        """Supply pressure, Pa absolute."""
        return self.supply_pressure_bar * units.PA_PER_BAR + self.atmosphere_pa

    @property
    def zero_contraction_angle(self) -> float:
        """|theta_k| at which one PMA reaches 0 % contraction, rad (from eq 14)."""
        return units.EQ14_OFFSET_RAD + self.initial_contraction / self.pulley_radius

    @property
    def contraction_at_zero_angle(self) -> float:
        """Both PMAs' contraction at theta_k = 0, m: x_i + r pi/4 (eq 14)."""
        return self.initial_contraction + self.pulley_radius * units.EQ14_OFFSET_RAD

    def steps_in(self, period: float, what: str = "the controller period") -> int:
        """The whole number of timesteps in `period` s; FieldError naming the timestep when
        it does not divide the period (a 3 ms step would turn a 10 ms tick into 9 ms)."""
        ratio = period / self.timestep
        steps = round(ratio)
        if steps < 1 or abs(ratio - steps) > 1e-9 * max(1.0, ratio):
            allowed = f"a whole fraction of {what} of {period:g} s (e.g. {period / max(1, round(ratio + 0.5)):g} s)"
            raise FieldError("timestep", self.timestep, allowed,
                             f"timestep = {self.timestep:g} s does not divide {what} of {period:g} s; allowed: "
                             f"{allowed}")
        return steps

    def pneumatics(self) -> "PneumaticConstants":
        """The constants of eqs 7-8 as plain floats, for the hot paths (callbacks, feed-forward)."""
        choked, unchoked = kernel.flow_coefficients(self.gamma, self.gas_constant, self.temperature)
        return PneumaticConstants(
            supply_pa=self.supply_pa, atmosphere_pa=self.atmosphere_pa, gamma=self.gamma,
            gas_constant=self.gas_constant, temperature=self.temperature, discharge=self.discharge_coefficient,
            critical_ratio=self.critical_ratio, choked=choked, unchoked=unchoked,
            valve_area_max=self.valve_area_max, contraction_at_zero_angle=self.contraction_at_zero_angle)


@dataclass(frozen=True)
class PneumaticConstants:
    """Eq 7-8 constants of one TwinParams, derived once (Pa abs, m^2, m, s/m for the flow
    coefficients of :func:`hurex_mj.physics.pneumatic_kernel.flow_coefficients`)."""

    supply_pa: float
    atmosphere_pa: float
    gamma: float
    gas_constant: float
    temperature: float
    discharge: float
    critical_ratio: float
    choked: float
    unchoked: float
    valve_area_max: float
    contraction_at_zero_angle: float


def check_names(changes: dict) -> None:
    """Raise ValueError for keys that are not TwinParams fields, listing the valid ones."""
    known = set(declared(TwinParams))
    unknown = unknown_names(changes, known)
    if unknown:
        raise InputError(f"unknown parameter(s) {', '.join(unknown)}; valid names: {', '.join(sorted(known))}")


def parameter_table(params: TwinParams | None = None) -> str:
    """Markdown table of every parameter: name, value, unit, allowed range, source."""
    params = params or TwinParams()
    rows = ["| parameter | value | unit | allowed range | source |", "|---|---|---|---|---|"]
    for name, spec in declared(params).items():
        rows.append(f"| `{name}` | {getattr(params, name):g} | {spec.unit} | {spec_range(spec)} | {spec.source} |")
    return "\n".join(rows)
