"""The fastest knee motion the device can give: velocity and acceleration limits from eqs 1, 7-10 and 14.

A reference faster than these cannot be followed by any controller: the valves cannot move
the air (velocity) or the PMAs cannot give the torque (acceleration). The controllers shape
their references to them (:mod:`hurex_mj.controllers.shaping`).

| limit | function | model |
|---|---|---|
| knee velocity, rad/s | :func:`knee_velocity_limit` | each PMA keeps its holding force while the knee moves: the mass flow that needs (eq 13 with eqs 9, 10, 14) against a fully open valve's (eq 7: inlet from the supply, exhaust to the atmosphere) |
| knee acceleration, rad/s^2 | :func:`knee_acceleration_limit` | the largest cable torque over the knee range (eq 10 at the supply, the antagonist exhausted) plus gravity's, over J (eq 1 from rest) |
| cable torque rate, N m/s | :func:`torque_rate_limit` | from the rest state at mid-range, one valve filling and the other exhausting fully open (eq 7), the volumes still (eq 8), forces by eq 10 |
| knee acceleration a motion can use, rad/s^2 | :func:`reachable_acceleration` | the torque rate over J is a jerk limit j; a motion from rest to the speed limit v reaches at most sqrt(j v) (a triangular acceleration) |
"""

from __future__ import annotations

import math

import numpy as np

from hurex_mj.core.units import PA_PER_BAR, PERCENT_PER_M, contraction_m_to_percent
from hurex_mj.physics import pma
from hurex_mj.physics import pneumatic_kernel as kernel
from hurex_mj.physics.params import TwinParams
from hurex_mj.physics.statics import cable_torque_limits, holding_forces

#: Knee angles sampled over the range of motion by both limits.
SAMPLES = 61


def _range(params: TwinParams, samples: int) -> np.ndarray:
    return np.linspace(-params.knee_limit, params.knee_limit, samples)


def knee_acceleration_limit(params: TwinParams, samples: int = SAMPLES) -> float:
    """The largest knee acceleration the device can give, rad/s^2: the largest cable torque
    over the knee range (:func:`~hurex_mj.physics.statics.cable_torque_limits`) plus
    gravity's, over J (eq 1 from rest)."""
    torque = max(max(-low, high) for low, high in (cable_torque_limits(params, float(k)) for k in _range(params, samples)))
    return (torque + params.gravity_coefficient) / params.knee_inertia


def _flow_per_contraction_rate(params: TwinParams, contraction_m: float, force_n: float) -> tuple[float, float]:
    """(kg/m, Pa abs): the mass flow per unit contraction rate that keeps a PMA's force at
    `force_n` N (eq 13 with P(c, F) of eq 10 and V(c) of eq 9), and its pressure."""
    c_pct = contraction_m_to_percent(contraction_m)
    gauge_bar = kernel.pressure_bar(c_pct, force_n)
    pressure = gauge_bar * PA_PER_BAR + params.atmosphere_pa
    dp_dx = (kernel.eq10_offset_rate(c_pct) + force_n * kernel.eq10_slope_rate(c_pct)) * PA_PER_BAR * PERCENT_PER_M
    flow = kernel.mass_flow_for_pressure_rate(pressure, dp_dx, kernel.volume_m3(contraction_m),
                                              kernel.volume_slope_m2(contraction_m), params.gamma,
                                              params.gas_constant, params.temperature)
    return flow, pressure


def _open_valve_flow(params: TwinParams, pressure_pa: float, filling: bool) -> float:
    """Mass flow through a fully open valve, kg/s (eq 7): inlet from the supply, or exhaust."""
    c = params.pneumatics()
    up, down = (params.supply_pa, pressure_pa) if filling else (pressure_pa, params.atmosphere_pa)
    if up <= down:
        return 0.0
    return params.valve_area_max * kernel.flow_function(up, down, c.discharge, c.critical_ratio, c.gamma,
                                                        c.choked, c.unchoked)


def knee_velocity_at(params: TwinParams, knee: float, mean_force: float) -> float:
    """The largest knee speed, rad/s, at `knee` rad at which both PMAs keep the cable forces
    that hold the knee with mean tension `mean_force` N: the shortening PMA fills and the
    lengthening one vents through fully open valves, each just fast enough (either sign of
    motion; the slower direction counts)."""
    contraction = pma.contraction_from_knee(knee, initial_contraction=params.initial_contraction,
                                            pulley_radius=params.pulley_radius)
    forces = holding_forces(params, knee, 0.0, mean_force)
    speeds = []
    for direction in (1.0, -1.0):  # + = flexion: the flexor (PMA 0) shortens, the extensor lengthens
        limit = math.inf
        for k, sign in ((0, direction), (1, -direction)):
            per_rate, pressure = _flow_per_contraction_rate(params, float(contraction[k]), float(forces[k]))
            need = abs(per_rate) * params.pulley_radius  # kg/s per rad/s
            filling = per_rate * sign > 0.0
            if need > 0.0:
                limit = min(limit, _open_valve_flow(params, pressure, filling) / need)
        speeds.append(limit)
    return min(speeds)


def torque_rate_limit(params: TwinParams, mean_force: float) -> float:
    """The fastest change of cable torque, N m/s, from the rest state at mid-range (knee at 0)
    with co-contraction `mean_force` N: one PMA fills and its antagonist exhausts through
    fully open valves, volumes still (eq 8), each force changing as eq 10's slope says; the
    slower direction counts."""
    contraction = pma.contraction_from_knee(0.0, initial_contraction=params.initial_contraction,
                                            pulley_radius=params.pulley_radius)
    forces = holding_forces(params, 0.0, 0.0, mean_force)
    rates = {}
    for k in (0, 1):
        c_m = float(contraction[k])
        c_pct = contraction_m_to_percent(c_m)
        pressure = kernel.pressure_bar(c_pct, float(forces[k])) * PA_PER_BAR + params.atmosphere_pa
        volume = kernel.volume_m3(c_m)
        slope_pa_per_n = kernel.eq10_slope_bar_per_n(c_pct) * PA_PER_BAR
        for filling in (True, False):
            flow = _open_valve_flow(params, pressure, filling)
            pressure_rate = kernel.pressure_rate(pressure, volume, 0.0, flow, params.gamma, params.gas_constant,
                                                 params.temperature)
            rates[k, filling] = pressure_rate / slope_pa_per_n  # N/s
    flexing = rates[0, True] + rates[1, False]
    extending = rates[1, True] + rates[0, False]
    return params.pulley_radius * min(flexing, extending)


def reachable_acceleration(params: TwinParams, mean_force: float) -> float:
    """The knee acceleration, rad/s^2, a motion from rest to the speed limit can reach:
    sqrt(j v), j = :func:`torque_rate_limit` / J, v = :func:`knee_velocity_at` mid-range
    (an acceleration that grows at j and falls back at j reaches v at the peak sqrt(j v));
    at most :func:`knee_acceleration_limit`."""
    jerk = torque_rate_limit(params, mean_force) / params.knee_inertia
    return min(knee_acceleration_limit(params), math.sqrt(jerk * knee_velocity_at(params, 0.0, mean_force)))


def knee_velocity_limit(params: TwinParams, mean_force: float, samples: int = SAMPLES) -> float:
    """The knee speed, rad/s, the device can give everywhere in its range of motion with
    co-contraction `mean_force` N: the least of :func:`knee_velocity_at` over the range."""
    return min(knee_velocity_at(params, float(k), mean_force) for k in _range(params, samples))


__all__ = ["knee_acceleration_limit", "knee_velocity_at", "knee_velocity_limit", "torque_rate_limit",
           "reachable_acceleration", "SAMPLES"]
