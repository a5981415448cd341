"""Unit conversions used across the twin, in one place.

The paper mixes units (bar, percent, degrees, Pa); the twin stores SI internally
(Pa absolute, m, rad, kg) and converts only at its edges.

| quantity            | twin internal        | paper / user-facing             |
|---------------------|----------------------|---------------------------------|
| PMA pressure        | Pa, absolute (eq 7, 8) | bar, gauge (eq 10)            |
| contraction         | m (eq 9, 14)         | percent of the 300 mm rest length (eq 10) |
| angle               | rad                  | degree (figures, eq 14's "45")  |
| air                 | kg                   | g, normal litres (NL)           |
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

#: Standard atmosphere, Pa (ISO 2533). Exhaust back-pressure and gauge reference.
ATMOSPHERE_PA = 101_325.0
#: 1 bar in Pa (the paper's "bar (100kPa)").
PA_PER_BAR = 1.0e5
#: Rest (uncontracted) length of the Festo DMSP-40-300N, m (paper section 2.2).
PMA_REST_LENGTH_M = 0.300
#: Percent of the rest length per metre of contraction (eq 10's input from eq 9/14's).
PERCENT_PER_M = 100.0 / PMA_REST_LENGTH_M
#: Largest contraction of the DMSP-40, m (Festo datasheet: 25 % of the rest length).
MAX_CONTRACTION_M = 0.25 * PMA_REST_LENGTH_M
#: Density of air at normal conditions (DIN 1343: 0 degC, 101 325 Pa), kg/m^3.
#: Festo and the pneumatics industry quote air consumption in normal litres.
AIR_DENSITY_NORMAL_KG_M3 = 1.2922


def gauge_bar_to_absolute_pa(pressure_bar: ArrayLike) -> np.ndarray | float:
    """Gauge pressure in bar -> absolute pressure in Pa."""
    return np.asarray(pressure_bar, dtype=float) * PA_PER_BAR + ATMOSPHERE_PA


def absolute_pa_to_gauge_bar(pressure_pa: ArrayLike) -> np.ndarray | float:
    """Absolute pressure in Pa -> gauge pressure in bar."""
    return (np.asarray(pressure_pa, dtype=float) - ATMOSPHERE_PA) / PA_PER_BAR


def contraction_m_to_percent(contraction_m: ArrayLike) -> np.ndarray | float:
    """Contraction in m -> percent of the 300 mm rest length (eq 10's input)."""
    return np.asarray(contraction_m, dtype=float) * PERCENT_PER_M


def contraction_percent_to_m(contraction_pct: ArrayLike) -> np.ndarray | float:
    """Contraction in percent of the 300 mm rest length -> m (eq 9's input)."""
    return np.asarray(contraction_pct, dtype=float) * (PMA_REST_LENGTH_M / 100.0)


def kg_to_normal_litres(mass_kg: ArrayLike) -> np.ndarray | float:
    """Mass of air in kg -> normal litres (DIN 1343, 0 degC and 101 325 Pa)."""
    return np.asarray(mass_kg, dtype=float) / AIR_DENSITY_NORMAL_KG_M3 * 1000.0


def deg(angle_rad: ArrayLike) -> np.ndarray | float:
    """Radians -> degrees."""
    return np.degrees(angle_rad)


def rad(angle_deg: ArrayLike) -> np.ndarray | float:
    """Degrees -> radians."""
    return np.radians(angle_deg)


#: The longest run the twin is set up for, s (an hour: a long training session).
LONGEST_RUN_S = 3600.0

#: Eq 14's "+45" is 45 degrees of pulley rotation: pi/4 rad.
EQ14_OFFSET_RAD = math.pi / 4.0
