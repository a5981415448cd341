"""MuscleLaw: what a PMA force law gives the plant, the statics and the bench (one record per law).

A law is its name, its number of extra ``act`` states per PMA, its parameters (a frozen
dataclass, or None when it has none) and its functions:

- the static force and its inverse (N at a contraction in m and a gauge pressure in bar,
  the law's states at rest for the inverse), for the twin's truth, the statics and the bench;
- the callback functions the plant's bodies (:mod:`hurex_mj.plant.bodies`) call inside
  ``mj_step``, written as plain float functions numba compiles (``register_jitable``):
  ``tendon_gain(p, k, c, act, states)`` d(tendon force)/d(P abs) in N/Pa (negative: the
  cable pulls), ``tendon_bias(p, k, c, act, states, atmosphere)`` the tendon force at
  P = 0 abs in N, and ``state_rates(p, k, act, act_dot, states, contraction_rate)`` which
  writes the states' rates into ``act_dot``. `p` is the twin's parameter vector, `k` the
  index of the law's first word in it (:meth:`MuscleLaw.words` fills them), `c` the
  contraction in m, `states` the index of the law's first state in ``act``,
  `contraction_rate` in m/s.

A new law is a module that builds one :class:`MuscleLaw` plus a line in
:mod:`hurex_mj.physics.muscle_laws.registry`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np


@dataclass(frozen=True)
class MuscleLaw:
    """One PMA force law (see the module docstring for the functions' arguments and units)."""

    name: str
    #: Extra ``act`` elements per PMA (between the air counters and the pressure).
    states: int
    #: The parameters' frozen dataclass, or None for a law without parameters.
    params_type: type | None
    #: (params, contraction m, gauge pressure bar, states) -> cable force N (>= 0).
    force: Callable[[Any, float, float, Sequence[float]], float]
    #: (params, contractions m, forces N) arrays -> gauge pressures bar, the states at rest.
    pressure_bar_for_force: Callable[[Any, np.ndarray, np.ndarray], np.ndarray]
    #: The callback functions (plain float code numba compiles).
    tendon_gain: Callable[..., float]
    tendon_bias: Callable[..., float]
    state_rates: Callable[..., None]
    #: (params) -> the law's words of the parameter vector, read by the callback functions at p[k + j].
    words: Callable[[Any], tuple[float, ...]]
    #: The plain functions the callback functions call, callees first (numba registers them too).
    kernels: tuple[Callable[..., Any], ...] = ()
    #: One line for the scenario schema and the CLI.
    description: str = ""
    #: (params, contraction ratio, gauge pressure bar, states) -> N, when the law has its own
    #: form in the ratio (eq 10's percent); else :meth:`force_at_ratio` goes through metres.
    ratio_force: Callable[[Any, float, float, Sequence[float]], float] | None = None

    def default_params(self) -> Any:
        """The law's nominal parameters (None for a law without parameters)."""
        return None if self.params_type is None else self.params_type()

    def force_at_ratio(self, params: Any, ratio: float, rest_length_m: float, pressure_bar: float,
                       states: Sequence[float] = ()) -> float:
        """Cable force, N, at a contraction ratio of a `rest_length_m` m muscle (the PMA bench's unit)."""
        if self.ratio_force is not None:
            return self.ratio_force(params, ratio, pressure_bar, states)
        return self.force(params, ratio * rest_length_m, pressure_bar, states)

    def functions(self) -> tuple[Callable[..., Any], ...]:
        """Every plain function numba must register for this law, callees first."""
        return (*self.kernels, self.tendon_gain, self.tendon_bias, self.state_rates)


def no_words(params: Any) -> tuple[float, ...]:
    """The words of a law without parameters: none."""
    return ()


def no_state_rates(p, k, act, act_dot, states, contraction_rate):
    """A law without states writes no rate."""
    return None
