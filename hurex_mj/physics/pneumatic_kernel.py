"""The pneumatic physics, written once, as plain scalar float functions.

Every pneumatic quantity the twin uses comes from here: the MuJoCo callbacks call these
functions with Python floats (numpy in a callback costs ~10x, see
`shared/notes/mujoco-facts.md`), and the public, vectorised API in :mod:`hurex_mj.physics.pma`
wraps them. The functions use only arithmetic and ``math`` on floats and take every
constant as an argument, so a compiled backend (for example ``numba.njit`` / ``cfunc``)
can compile these same functions instead of keeping a second copy of the physics.

Polynomials are written with ``+`` and ``*`` only, so they also accept numpy arrays.

Sources: equations (7)-(10) of the paper in ``shared/seed/``; units as established in
docs/using.md, "Units" (eq 10: percent and N -> bar gauge; eq 9: m -> m^3; eq 7: Pa abs).
"""

from __future__ import annotations

import math

from hurex_mj.core.units import PA_PER_BAR

# Eq 10, the measured force-contraction-pressure fit of the DMSP-40-300N.
# P [bar gauge] = p00 + p10 c + p01 F + p20 c^2 + p11 c F + p30 c^3 + p21 c^2 F,
# with c the contraction in percent of 300 mm and F the cable force in N.
P00 = 0.025
P10 = 0.2181
P01 = 0.001016
P20 = -0.01748
P11 = -4.796e-05
P30 = 0.000533
P21 = 7.474e-06

# Eq 9, measured volume: V [m^3] = a0 x^3 + a1 x^2 + a2 x + a3 with x the contraction in m.
# a3 is the 40 mm x 300 mm cylinder, pi 0.02^2 0.3 = 3.77e-4 m^3.
A0 = 0.0635
A1 = 0.035
A2 = 0.0059
A3 = 0.000377


#: Eq 10's coefficients in the order p00, p10, p01, p20, p11, p30, p21 (of a surface fitted
#: in the same layout, e.g. by ``hurex-mj identify pma``).
EQ10_NAMES = ("p00", "p10", "p01", "p20", "p11", "p30", "p21")
EQ10 = (P00, P10, P01, P20, P11, P30, P21)


def eq10_offset_bar(contraction_pct):
    """Pressure at zero force, bar gauge: the force-free terms of eq 10."""
    return poly31_offset(contraction_pct, P00, P10, P20, P30)


def eq10_slope_bar_per_n(contraction_pct):
    """dP/dF of eq 10 at fixed contraction, bar/N (> 0 for every real contraction)."""
    return poly31_slope(contraction_pct, P01, P11, P21)


def eq10_offset_rate(contraction_pct):
    """d(offset)/dc of eq 10, bar per percent."""
    return poly31_offset_rate(contraction_pct, P10, P20, P30)


def eq10_slope_rate(contraction_pct):
    """d(slope)/dc of eq 10, bar/(N percent)."""
    return poly31_slope_rate(contraction_pct, P11, P21)


# The same four terms for any coefficients of eq 10's layout (poly31 in MATLAB's naming).
def poly31_offset(c, p00, p10, p20, p30):
    """p00 + p10 c + p20 c^2 + p30 c^3, bar."""
    return p00 + c * (p10 + c * (p20 + c * p30))


def poly31_slope(c, p01, p11, p21):
    """p01 + p11 c + p21 c^2, bar/N."""
    return p01 + c * (p11 + c * p21)


def poly31_offset_rate(c, p10, p20, p30):
    """d(offset)/dc, bar per percent."""
    return p10 + c * (2.0 * p20 + c * 3.0 * p30)


def poly31_slope_rate(c, p11, p21):
    """d(slope)/dc, bar/(N percent)."""
    return p11 + 2.0 * p21 * c


def pressure_bar(contraction_pct, force_n):
    """Eq 10: gauge pressure, bar, that holds `force_n` N at `contraction_pct` %."""
    return eq10_offset_bar(contraction_pct) + eq10_slope_bar_per_n(contraction_pct) * force_n


def force_n(contraction_pct, pressure_bar_gauge):
    """Closed-form inverse of eq 10 (linear in F), clipped at 0 N: a cable cannot push.

    The clip is written branch-free, ``(f + |f|) / 2``, so it works on floats and arrays.
    """
    f = (pressure_bar_gauge - eq10_offset_bar(contraction_pct)) / eq10_slope_bar_per_n(
        contraction_pct
    )
    return 0.5 * (f + abs(f))


def actuator_gain(contraction_pct):
    """d(tendon force)/d(P abs) of a PMA actuator, N/Pa: -1/(slope of eq 10); the cable pulls (< 0)."""
    return -1.0 / (PA_PER_BAR * eq10_slope_bar_per_n(contraction_pct))


def actuator_bias(contraction_pct, atmosphere_pa):
    """Tendon force at P = 0 abs, N; with the gain, force = -(P_gauge_bar - offset)/slope (eq 10 inverted)."""
    return (eq10_offset_bar(contraction_pct) + atmosphere_pa / PA_PER_BAR) / eq10_slope_bar_per_n(contraction_pct)


def actuator_force(contraction_pct, pressure_pa, atmosphere_pa, force_min):
    """The PMA actuator's tendon force with eq 10, N (see :func:`tendon_force`)."""
    return tendon_force(actuator_gain(contraction_pct), actuator_bias(contraction_pct, atmosphere_pa), pressure_pa,
                        force_min)


def tendon_force(gain, bias, pressure_pa, force_min):
    """A PMA actuator's tendon force, N, as MuJoCo applies it: gain P + bias clamped to the
    actuator's forcerange [force_min, 0] (a cable pulls, never pushes)."""
    force = gain * pressure_pa + bias
    if force > 0.0:
        return 0.0
    if force < force_min:
        return force_min
    return force


def volume_m3(contraction_m):
    """Eq 9: air volume of the PMA, m^3, at contraction `contraction_m` m."""
    x = contraction_m
    return A3 + x * (A2 + x * (A1 + x * A0))


def volume_slope_m2(contraction_m):
    """dV/dx of eq 9, m^3 per m of contraction."""
    x = contraction_m
    return A2 + x * (2.0 * A1 + x * 3.0 * A0)


def flow_coefficients(gamma: float, gas_constant: float, temperature: float) -> tuple[float, float]:
    """The two square-root constants of eq 7's Lambda, in s/m.

    Returns ``(choked, unchoked)``: sqrt(gamma/(R T) (2/(gamma+1))^((gamma+1)/(gamma-1)))
    and sqrt(2 gamma / (R T (gamma - 1))).
    """
    rt = gas_constant * temperature
    choked = math.sqrt(gamma / rt * (2.0 / (gamma + 1.0)) ** ((gamma + 1.0) / (gamma - 1.0)))
    unchoked = math.sqrt(2.0 * gamma / (rt * (gamma - 1.0)))
    return choked, unchoked


def flow_function(
    p_up: float,
    p_down: float,
    discharge: float,
    critical_ratio: float,
    gamma: float,
    choked: float,
    unchoked: float,
) -> float:
    """Eq 7's Lambda(P_u, P_d) for p_up >= p_down > 0 (Pa absolute), kg/(s m^2)."""
    ratio = p_down / p_up
    if ratio <= critical_ratio:
        return choked * discharge * p_up
    shape = math.sqrt(max(1.0 - ratio ** ((gamma - 1.0) / gamma), 0.0)) * ratio ** (1.0 / gamma)
    return unchoked * shape * discharge * p_up


def mass_flow(
    area_m2: float,
    p_up: float,
    p_down: float,
    discharge: float,
    critical_ratio: float,
    gamma: float,
    choked: float,
    unchoked: float,
) -> float:
    """Eq 7: mass flow from the `p_up` side to the `p_down` side, kg/s (signed).

    Negative when p_down > p_up: the flow then runs the other way with the roles swapped.
    Pressures in Pa absolute, area in m^2.
    """
    if p_up >= p_down:
        return area_m2 * flow_function(p_up, p_down, discharge, critical_ratio, gamma, choked, unchoked)
    return -area_m2 * flow_function(p_down, p_up, discharge, critical_ratio, gamma, choked, unchoked)


def pressure_rate(
    pressure_pa: float,
    volume: float,
    volume_rate: float,
    net_mass_flow: float,
    gamma: float,
    gas_constant: float,
    temperature: float,
) -> float:
    """Eq 8: dP/dt, Pa/s, of a PMA at absolute pressure P (Pa), volume V (m^3),
    dV/dt (m^3/s) with net inflow m-dot (kg/s)."""
    return (gamma * gas_constant * temperature * net_mass_flow - gamma * pressure_pa * volume_rate) / volume


def mass_flow_for_pressure_rate(
    pressure_pa: float,
    pressure_rate_pa_s: float,
    volume: float,
    volume_rate: float,
    gamma: float,
    gas_constant: float,
    temperature: float,
) -> float:
    """Eq 13 (eq 8 solved for m-dot), kg/s: m-dot = P-dot V/(gamma R T) + P V-dot/(R T)."""
    rt = gas_constant * temperature
    return pressure_rate_pa_s * volume / (gamma * rt) + pressure_pa * volume_rate / rt
