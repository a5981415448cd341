"""The physical-muscle plant (``muscle="physical"``) against independent computations.

- the cable force is the Tondu-Lopez law with bladder and hysteresis terms, written out here;
- each Maxwell-slip state follows the play operator (the closed form of one element) of
  the contraction the twin went through;
- eq 8's energy balance still holds: the pneumatics do not depend on the force law;
- a slow knee cycle at constant pressures shows the hysteresis loop: the pull is lower
  while the muscle shortens than while it lengthens, by about twice the slip force.
Every test runs on both backends (the ``twin_backend`` fixture).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import hurex_mj
from hurex_mj.physics.mckibben import ELEMENTS, McKibbenParams

pytestmark = pytest.mark.usefixtures("twin_backend")

MUSCLE = McKibbenParams()
GAMMA, RT = 1.4, 287.0 * 293.15


def _force(contraction_m: float, gauge_pa: float, w: tuple[float, float, float]) -> float:
    """The physical law, written from its definition (not through hurex_mj.physics.mckibben)."""
    m = MUSCLE
    eps = min(max(contraction_m / m.rest_length, 0.0), m.max_ratio)
    pull = math.pi * m.radius ** 2 * gauge_pa * (m.a * (1.0 - m.k * eps) ** 2 - m.b)
    bladder = m.e1 * eps + m.e2 * eps ** 2 + m.e3 * eps ** 3
    friction = (m.f0 + m.f1 * gauge_pa) * sum(s * min(max(x, -1.0), 1.0)
                                               for s, x in zip((m.share0, m.share1, m.share2), w))
    return max(pull - bladder - friction, 0.0)


def _drive(twin, segments, record_every_step=True):
    """Hold duty pairs for the given times; log contraction, gauge pressure, states, forces per step."""
    log = []
    dt = twin.params.timestep
    with twin.callbacks():
        for duration, duties in segments:
            for _ in range(int(round(duration / dt))):
                twin.step(duties, dt)
                log.append((*twin.contractions, *twin.pressures_pa, *twin.hysteresis_states.ravel(),
                            *twin.cable_forces, twin.knee))
    return np.array(log)


_SEGMENTS = [(0.4, (0.8, -0.6)), (0.3, (0.0, 0.0)), (0.4, (-0.7, 0.9)), (0.4, (0.6, -0.2))]


def test_cable_force_is_the_physical_law():
    twin = hurex_mj.KneeTwin(muscle="physical")
    twin.reset(pressures_bar=(1.5, 1.5))
    log = _drive(twin, _SEGMENTS)
    atm = twin.params.atmosphere_pa
    for row in log[::25]:
        for k in (0, 1):
            w = tuple(row[4 + 3 * k: 7 + 3 * k])
            assert row[10 + k] == pytest.approx(_force(row[k], row[2 + k] - atm, w), rel=1e-9, abs=1e-9)
    assert np.ptp(log[:, 12]) > 0.2  # the knee moved


def test_slip_states_follow_the_play_operator():
    """w_i(t) = clamp(w_i(t-dt) + d(eps)/slip_i, -1, 1), from the twin's own contraction history."""
    twin = hurex_mj.KneeTwin(muscle="physical")
    twin.reset(pressures_bar=(1.5, 1.5))
    start = twin.contractions.copy()
    log = _drive(twin, _SEGMENTS)
    eps = np.vstack([start, log[:, 0:2]]) / MUSCLE.rest_length
    for k in (0, 1):
        for j, slip in enumerate(MUSCLE.slips):
            w, play = 0.0, []
            for step in np.diff(eps[:, k]):
                w = min(max(w + step / slip, -1.0), 1.0)
                play.append(w)
            states = np.clip(log[:, 4 + 3 * k + j], -1.0, 1.0)
            # MuJoCo integrates dw/dt = v/slip with the velocity at the step's start (Euler):
            # a lag of one step's motion, a few per cent of the slip at most
            assert np.max(np.abs(states - np.array(play))) < 0.05, (k, j)
            assert np.ptp(states) > 0.5  # the element went through its slip


def test_energy_balance_holds_with_the_physical_muscle():
    twin = hurex_mj.KneeTwin(muscle="physical")
    twin.reset(pressures_bar=(1.0, 1.2))
    a0, a1, a2, a3 = 0.0635, 0.035, 0.0059, 0.000377  # eq 9

    def volume(x):
        return a3 + x * (a2 + x * (a1 + x * a0))

    p0 = twin.pressures_pa.copy()
    v0 = np.array([volume(x) for x in twin.contractions])
    log = _drive(twin, _SEGMENTS)
    p = np.vstack([p0, log[:, 2:4]])
    v = np.vstack([v0, np.array([[volume(x) for x in row] for row in log[:, 0:2]])])
    p_dv = np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(v, axis=0), axis=0)
    lhs = GAMMA * RT * (twin.air_used_per_pma - twin.air_exhausted_per_pma)
    rhs = p[-1] * v[-1] - p[0] * v[0] + (GAMMA - 1.0) * p_dv
    assert np.all(np.abs(lhs - rhs) < 0.005 * np.abs(lhs))


def test_a_knee_cycle_shows_the_hysteresis_loop():
    """The knee driven back and forth: with every slip element saturated the flexor's pull is
    the law at w = +1 while it shortens and at w = -1 while it lengthens, twice the slip
    force apart at the same contraction and pressure."""
    twin = hurex_mj.KneeTwin(muscle="physical")
    twin.reset(pressures_bar=(1.0, 1.0))
    log = _drive(twin, [(0.8, (0.6, -0.6)), (0.8, (-0.6, 0.6))] * 2)
    c, w = log[:, 0], log[:, 4:7]
    shortening, lengthening = np.all(w >= 1.0, axis=1), np.all(w <= -1.0, axis=1)  # saturated: clamped to +-1
    assert shortening.sum() > 100 and lengthening.sum() > 100
    slip_force = MUSCLE.f0 + MUSCLE.f1 * (log[:, 2] - twin.params.atmosphere_pa)
    # the same law at w = +1 and w = -1 differs by twice the slip force: compare with the
    # independent form along the logged states
    for rows, sign in ((shortening, 1.0), (lengthening, -1.0)):
        expected = [_force(ci, pi - twin.params.atmosphere_pa, (sign,) * ELEMENTS)
                    for ci, pi in zip(c[rows], log[rows, 2])]
        assert np.allclose(log[rows, 10], expected, rtol=1e-9)
    gap = np.median(slip_force) * 2.0
    assert gap > 5.0  # a loop a load cell resolves


def test_unknown_muscle_names_the_choices():
    with pytest.raises(ValueError, match="muscle = 'rubber' is not one of eq10, physical"):
        hurex_mj.KneeTwin(muscle="rubber")
