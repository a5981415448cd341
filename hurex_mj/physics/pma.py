"""Festo DMSP-40-300N pneumatic muscle and valve orifice: the public, vectorised API.

Importable without MuJoCo. Every function accepts floats or numpy arrays (broadcast)
and returns numpy values. The physics lives in :mod:`hurex_mj.physics.pneumatic_kernel`; this
module only vectorises it and fills in the nominal constants.

| function | inputs | output | paper |
|---|---|---|---|
| `pressure_from_force(contraction_pct, force_n)` | %, N | bar gauge | eq 10 |
| `force_from_pressure(contraction_pct, pressure_bar)` | %, bar gauge | N, >= 0 | eq 10 inverted |
| `volume(contraction_m)` | m | m^3 | eq 9 |
| `volume_rate(contraction_m, contraction_rate)` | m, m/s | m^3/s | d/dt eq 9 |
| `mass_flow(area_m2, p_up_pa, p_down_pa)` | m^2, Pa abs, Pa abs | kg/s, signed | eq 7 |
| `pressure_rate(p_pa, volume_m3, volume_rate_m3_s, mass_flow_kg_s)` | Pa abs, m^3, m^3/s, kg/s | Pa/s | eq 8 |
| `mass_flow_for_pressure_rate(p_pa, p_rate, volume_m3, volume_rate_m3_s)` | Pa abs, Pa/s, m^3, m^3/s | kg/s | eq 13 |
| `contraction_from_knee(theta_k)` | rad | m, shape (..., 2) | eq 14 |

Contraction percent is of the 300 mm rest length: ``percent = 100 * contraction_m / 0.3``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from hurex_mj.core import units
from hurex_mj.core.fields import InputError
from hurex_mj.physics import pneumatic_kernel as kernel
from hurex_mj.physics.params import TwinParams

_NOMINAL = TwinParams()


def pressure_from_force(contraction_pct: ArrayLike, force_n: ArrayLike) -> np.ndarray:
    """Eq 10: gauge pressure in bar needed to hold `force_n` N at `contraction_pct` %.

    6 bar at 0 % holds about 5,881 N (Festo's datasheet: 6,000 N at 6 bar).
    """
    return np.asarray(kernel.pressure_bar(np.asarray(contraction_pct, float), np.asarray(force_n, float)))


def force_from_pressure(contraction_pct: ArrayLike, pressure_bar: ArrayLike) -> np.ndarray:
    """Cable force in N at `contraction_pct` % and gauge `pressure_bar` bar.

    The closed-form inverse of eq 10 (which is linear in F), clipped at 0 N: below the
    pressure that eq 10 gives for zero force the cable is slack and pulls nothing.
    """
    return np.asarray(kernel.force_n(np.asarray(contraction_pct, float), np.asarray(pressure_bar, float)))


def volume(contraction_m: ArrayLike) -> np.ndarray:
    """Eq 9: PMA air volume in m^3 at contraction `contraction_m` m (0.3 m rest length).

    V(0) = 3.77e-4 m^3, the 40 mm x 300 mm cylinder.
    """
    return np.asarray(kernel.volume_m3(np.asarray(contraction_m, float)))


def volume_rate(contraction_m: ArrayLike, contraction_rate_m_s: ArrayLike) -> np.ndarray:
    """dV/dt in m^3/s of eq 9 at contraction `contraction_m` m moving at `contraction_rate_m_s`."""
    x = np.asarray(contraction_m, float)
    return np.asarray(kernel.volume_slope_m2(x) * np.asarray(contraction_rate_m_s, float))


def _mass_flow_scalar(area: float, p_up: float, p_down: float, discharge: float,
                      critical_ratio: float, gamma: float, gas_constant: float,
                      temperature: float) -> float:
    choked, unchoked = kernel.flow_coefficients(gamma, gas_constant, temperature)
    return kernel.mass_flow(area, p_up, p_down, discharge, critical_ratio, gamma, choked, unchoked)


_mass_flow_vector = np.vectorize(_mass_flow_scalar, otypes=[float])


def mass_flow(area_m2: ArrayLike, p_up_pa: ArrayLike, p_down_pa: ArrayLike, *,
              discharge: float = _NOMINAL.discharge_coefficient,
              critical_ratio: float = _NOMINAL.critical_ratio,
              gamma: float = _NOMINAL.gamma,
              gas_constant: float = _NOMINAL.gas_constant,
              temperature: float = _NOMINAL.temperature) -> np.ndarray:
    """Eq 7: mass flow in kg/s through an orifice of area `area_m2` m^2.

    Pressures are absolute, in Pa. Choked when p_down/p_up <= C_r (0.528). The flow is
    positive from `p_up_pa` to `p_down_pa` and negative when p_down > p_up.
    """
    area, p_up, p_down = np.broadcast_arrays(np.asarray(area_m2, float), np.asarray(p_up_pa, float),
                                             np.asarray(p_down_pa, float))
    if np.any(p_up <= 0.0) or np.any(p_down <= 0.0):
        raise InputError("p_up_pa and p_down_pa must be absolute pressures in (0, inf) Pa")
    return np.asarray(_mass_flow_vector(area, p_up, p_down, discharge, critical_ratio, gamma,
                                        gas_constant, temperature))


def pressure_rate(pressure_pa: ArrayLike, volume_m3: ArrayLike, volume_rate_m3_s: ArrayLike,
                  mass_flow_kg_s: ArrayLike, *, gamma: float = _NOMINAL.gamma,
                  gas_constant: float = _NOMINAL.gas_constant,
                  temperature: float = _NOMINAL.temperature) -> np.ndarray:
    """Eq 8: dP/dt in Pa/s = gamma R T m-dot / V - gamma P V-dot / V (P absolute, Pa)."""
    return np.asarray(kernel.pressure_rate(np.asarray(pressure_pa, float), np.asarray(volume_m3, float),
                                           np.asarray(volume_rate_m3_s, float),
                                           np.asarray(mass_flow_kg_s, float), gamma, gas_constant,
                                           temperature))


def mass_flow_for_pressure_rate(pressure_pa: ArrayLike, pressure_rate_pa_s: ArrayLike,
                                volume_m3: ArrayLike, volume_rate_m3_s: ArrayLike, *,
                                gamma: float = _NOMINAL.gamma,
                                gas_constant: float = _NOMINAL.gas_constant,
                                temperature: float = _NOMINAL.temperature) -> np.ndarray:
    """Eq 13: the net inflow in kg/s that gives pressure rate `pressure_rate_pa_s` Pa/s."""
    return np.asarray(kernel.mass_flow_for_pressure_rate(
        np.asarray(pressure_pa, float), np.asarray(pressure_rate_pa_s, float),
        np.asarray(volume_m3, float), np.asarray(volume_rate_m3_s, float), gamma, gas_constant,
        temperature))


def contraction_from_knee(theta_k: ArrayLike, *, initial_contraction: float = _NOMINAL.initial_contraction,
                          pulley_radius: float = _NOMINAL.pulley_radius) -> np.ndarray:
    """Eq 14: contraction in m of both PMAs at knee angle `theta_k` rad, shape (..., 2).

    Index 0 (the flexor) contracts as theta_k grows: x_i + r (theta_k + pi/4);
    index 1 (its antagonist): x_i + r (pi/4 - theta_k).
    """
    theta = np.asarray(theta_k, float)
    c0 = initial_contraction + pulley_radius * (theta + units.EQ14_OFFSET_RAD)
    c1 = initial_contraction + pulley_radius * (units.EQ14_OFFSET_RAD - theta)
    return np.stack([c0, c1], axis=-1)
