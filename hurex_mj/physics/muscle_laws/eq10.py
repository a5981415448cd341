"""The eq 10 muscle law: the paper's fit of the DMSP-40 force (no states, no parameters)."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from hurex_mj.core.units import PERCENT_PER_M, contraction_m_to_percent
from hurex_mj.physics import pneumatic_kernel as _kernel
from hurex_mj.physics.muscle_laws.law import MuscleLaw, no_state_rates, no_words


def tendon_gain(p, k, c, act, states):
    """d(tendon force)/d(P abs), N/Pa: eq 10 inverted at contraction `c` m."""
    return _kernel.actuator_gain(c * PERCENT_PER_M)


def tendon_bias(p, k, c, act, states, atmosphere):
    """Tendon force at P = 0 abs, N."""
    return _kernel.actuator_bias(c * PERCENT_PER_M, atmosphere)


def force(params: Any, contraction_m: float, pressure_bar: float, states: Sequence[float] = ()) -> float:
    """Cable force, N, of eq 10 at a contraction (m) and gauge pressure (bar)."""
    return float(_kernel.force_n(contraction_m * PERCENT_PER_M, pressure_bar))


def force_at_ratio(params: Any, ratio: float, pressure_bar: float, states: Sequence[float] = ()) -> float:
    """Cable force, N, of eq 10 at a contraction ratio (eq 10 is written in percent)."""
    return float(_kernel.force_n(100.0 * ratio, pressure_bar))


def pressure_bar_for_force(params: Any, contraction_m: np.ndarray, force_n: np.ndarray) -> np.ndarray:
    """Gauge pressures, bar, at which eq 10 gives `force_n` N at `contraction_m` m."""
    return np.asarray(_kernel.pressure_bar(contraction_m_to_percent(contraction_m), force_n))


LAW = MuscleLaw(name="eq10", states=0, params_type=None, force=force, pressure_bar_for_force=pressure_bar_for_force,
                tendon_gain=tendon_gain, tendon_bias=tendon_bias, state_rates=no_state_rates, words=no_words,
                description="the paper's fit, the one the controllers invert", ratio_force=force_at_ratio)
