"""The physical muscle law: McKibben force with Maxwell-slip hysteresis (:mod:`hurex_mj.physics.mckibben`).

Its words in the parameter vector are :class:`~hurex_mj.physics.mckibben.McKibbenParams`'
fields in order (p[k] = rest_length ... p[k + 16] = slip2); its states are the
:data:`~hurex_mj.physics.mckibben.ELEMENTS` Maxwell-slip states.
"""

from __future__ import annotations

from dataclasses import astuple
from typing import Sequence

import numpy as np

from hurex_mj.core.units import PA_PER_BAR
from hurex_mj.physics import mckibben as _mckibben
from hurex_mj.physics.mckibben import ELEMENTS, McKibbenParams
from hurex_mj.physics.muscle_laws.law import MuscleLaw


def pull_gain(p, k, c, act, states):
    """dF/dP of the pull, N per Pa gauge, at contraction `c` m and the law's hysteresis states."""
    return _mckibben.gain(c, act[states], act[states + 1], act[states + 2], p[k], p[k + 1], p[k + 2], p[k + 3],
                          p[k + 4], p[k + 5], p[k + 10], p[k + 11], p[k + 12], p[k + 13])


def tendon_gain(p, k, c, act, states):
    """d(tendon force)/d(P abs), N/Pa: the cable pulls (negative)."""
    return -pull_gain(p, k, c, act, states)


def tendon_bias(p, k, c, act, states, atmosphere):
    """Tendon force at P = 0 abs, N: the pull is g (P - atmosphere) + b."""
    w0, w1, w2 = act[states], act[states + 1], act[states + 2]
    b = _mckibben.bias(c, w0, w1, w2, p[k], p[k + 1], p[k + 6], p[k + 7], p[k + 8], p[k + 9], p[k + 11],
                       p[k + 12], p[k + 13])
    return pull_gain(p, k, c, act, states) * atmosphere - b


def state_rates(p, k, act, act_dot, states, contraction_rate):
    """The Maxwell-slip states follow the contraction ratio's rate (`contraction_rate` m/s)."""
    ratio_rate = contraction_rate / p[k]
    for j in range(ELEMENTS):
        act_dot[states + j] = _mckibben.maxwell_slip_rate(act[states + j], ratio_rate, p[k + 14 + j])


def force(params: McKibbenParams, contraction_m: float, pressure_bar: float,
          states: Sequence[float] = (0.0, 0.0, 0.0)) -> float:
    """Cable force, N, at a contraction (m), gauge pressure (bar) and hysteresis state."""
    return params.force(contraction_m, pressure_bar * PA_PER_BAR, tuple(states))


def pressure_bar_for_force(params: McKibbenParams, contraction_m: np.ndarray, force_n: np.ndarray) -> np.ndarray:
    """Gauge pressures, bar, that give `force_n` N at `contraction_m` m with the hysteresis states at 0."""
    args = params.kernel_args()
    return np.array([_mckibben.pressure_for_force(float(c), float(f), 0.0, 0.0, 0.0, *args) / PA_PER_BAR
                     for c, f in zip(contraction_m, force_n)])


def words(params: McKibbenParams) -> tuple[float, ...]:
    """McKibbenParams' fields in order."""
    return tuple(float(v) for v in astuple(params))


LAW = MuscleLaw(name="physical", states=ELEMENTS, params_type=McKibbenParams, force=force,
                pressure_bar_for_force=pressure_bar_for_force, tendon_gain=tendon_gain, tendon_bias=tendon_bias,
                state_rates=state_rates, words=words,
                kernels=(_mckibben.contraction_ratio, _mckibben.tondu_gain, _mckibben.elastic_force,
                         _mckibben.slip_state, _mckibben.maxwell_slip_rate, _mckibben.hysteresis_weight,
                         _mckibben.gain, _mckibben.bias, pull_gain),
                description="a McKibben law with Maxwell-slip hysteresis calibrated to eq 10 and the Festo "
                            "datasheet, `hurex_mj.physics.mckibben`: the model mismatch a real muscle gives the "
                            "controllers")
