"""Static equilibrium of the knee: the pressures that hold an angle with a given co-contraction."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hurex_mj.core.fields import Field, InputError
from hurex_mj.core.units import contraction_m_to_percent
from hurex_mj.physics import pma
from hurex_mj.physics import pneumatic_kernel as kernel
from hurex_mj.physics.muscle_laws import resolve_muscle
from hurex_mj.physics.params import TwinParams

#: Mean cable tension of a rest state, N: the default co-contraction F_n of the controllers
#: and of the plant's initial state.
DEFAULT_MEAN_FORCE_N = 300.0
#: Its allowed range (a PMA at 6 bar and 0 % holds about 5,900 N, eq 10).
MEAN_FORCE = Field("N", 0.0, 5000.0, "below the force of a PMA at 6 bar (eq 10)", low_open=True)


def holding_forces(params: TwinParams, knee: float, hip: float, mean_force: float) -> np.ndarray:
    """Cable tensions (N) that hold `knee` rad at rest against gravity (eq 1 with zero rates).

    F0 - F1 = G sin(theta_k + theta_h) / r and (F0 + F1) / 2 = `mean_force` N.
    """
    half_difference = params.gravity_coefficient * math.sin(knee + hip) / (2.0 * params.pulley_radius)
    return np.array([mean_force + half_difference, mean_force - half_difference])


def holding_pressures_bar(params: TwinParams, knee: float, hip: float, mean_force: float,
                          muscle: Any = "eq10") -> np.ndarray:
    """Gauge pressures (bar) that hold `knee` rad at rest with mean cable tension `mean_force` N
    (eq 14 and the muscle law, a name or what :func:`~hurex_mj.physics.muscle_laws.resolve_muscle`
    takes, with its states at rest)."""
    forces = holding_forces(params, knee, hip, mean_force)
    if np.any(forces < 0.0):
        raise InputError(f"mean_force = {mean_force} N is too small to keep both cables in tension at "
                         f"knee = {knee} rad: it must exceed {abs(forces[0] - forces[1]) / 2:.1f} N")
    contraction = pma.contraction_from_knee(knee, initial_contraction=params.initial_contraction,
                                            pulley_radius=params.pulley_radius)
    law, law_params = resolve_muscle(muscle)
    return law.pressure_bar_for_force(law_params, contraction, forces)


def cable_torque_limits(params: TwinParams, knee: float) -> tuple[float, float]:
    """(most extending, most flexing) cable torque, N m, the device can hold at `knee` rad:
    one PMA at the supply pressure, the other exhausted (eq 10 at the contractions of eq 14;
    + = flexion, torque (F0 - F1) r)."""
    contraction = pma.contraction_from_knee(knee, initial_contraction=params.initial_contraction,
                                            pulley_radius=params.pulley_radius)
    forces = kernel.force_n(contraction_m_to_percent(contraction), params.supply_pressure_bar)
    return -float(forces[1]) * params.pulley_radius, float(forces[0]) * params.pulley_radius
