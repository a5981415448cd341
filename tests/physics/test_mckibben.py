"""The physical muscle law: its force against an independent computation, the hysteresis
against the closed form of one Maxwell-slip element, and a numba compile of every kernel."""

from __future__ import annotations

import math
import types

import numpy as np
import pytest

from hurex_mj.core.fields import FieldError
from hurex_mj.physics import mckibben as m
from hurex_mj.physics.mckibben import McKibbenParams

P = McKibbenParams()
KERNEL = ["contraction_ratio", "tondu_gain", "elastic_force", "slip_state", "maxwell_slip_rate",
          "hysteresis_weight", "gain", "bias", "force", "pressure_for_force"]


def _independent_force(x_m: float, p_pa: float, w: tuple[float, float, float]) -> float:
    """The module docstring's law written again from scratch (numpy, no kernel function)."""
    eps = np.clip(x_m / P.rest_length, 0.0, P.max_ratio)
    static = np.pi * P.radius ** 2 * p_pa * (P.a * (1 - P.k * eps) ** 2 - P.b)
    elastic = P.e1 * eps + P.e2 * eps ** 2 + P.e3 * eps ** 3
    friction = (P.f0 + P.f1 * p_pa) * np.dot([P.share0, P.share1, P.share2], np.clip(w, -1, 1))
    return max(0.0, static - elastic - friction)


@pytest.mark.parametrize("x_m, p_bar, w", [(0.0, 6.0, (0, 0, 0)), (0.03, 3.0, (1, 1, 1)), (0.06, 5.0, (-1, 0.5, 2)),
                                           (0.075, 6.0, (0.2, -0.3, -1)), (0.09, 6.0, (0, 0, 0)), (0.07, 0.5, (0, 0, 0))])
def test_force_matches_an_independent_computation(x_m, p_bar, w) -> None:
    assert P.force(x_m, p_bar * 1e5, w) == pytest.approx(_independent_force(x_m, p_bar * 1e5, w), rel=1e-12, abs=1e-9)


def test_force_is_gain_times_pressure_plus_bias_and_never_pushes() -> None:
    rng = np.random.default_rng(1)
    for _ in range(200):
        x, p = rng.uniform(0, 0.075), rng.uniform(0, 6e5)
        w = tuple(rng.uniform(-1, 1, 3))
        affine = m.gain(x, *w, *P.gain_args()) * p + m.bias(x, *w, *P.bias_args())
        assert P.force(x, p, w) == pytest.approx(max(0.0, affine), abs=1e-9)
        if affine > 1.0:
            assert m.pressure_for_force(x, affine, *w, *P.kernel_args()) == pytest.approx(p, rel=1e-9)
    assert P.force(0.07, 0.0) == 0.0  # a cable cannot push


def test_force_falls_with_contraction_and_rises_with_pressure() -> None:
    x = np.linspace(0.0, 0.075, 31)
    for p in (2e5, 4e5, 6e5):
        f = [P.force(xi, p) for xi in x]
        assert np.all(np.diff(f) <= 1e-9)
    assert P.force(0.03, 5e5) > P.force(0.03, 4e5)


def test_hysteresis_lowers_the_pull_while_shortening() -> None:
    assert P.force(0.03, 4e5, (1, 1, 1)) < P.force(0.03, 4e5) < P.force(0.03, 4e5, (-1, -1, -1))
    width = P.force(0.03, 4e5, (-1, -1, -1)) - P.force(0.03, 4e5, (1, 1, 1))
    assert width == pytest.approx(2 * (P.f0 + P.f1 * 4e5) * (P.share0 + P.share1 + P.share2))


def _play(x: np.ndarray, slip: float) -> np.ndarray:
    """Closed form of one Maxwell-slip element: the play operator w = clamp(w_prev + dx / slip, -1, 1)."""
    w = np.zeros_like(x)
    for i in range(1, x.size):
        w[i] = min(1.0, max(-1.0, w[i - 1] + (x[i] - x[i - 1]) / slip))
    return w


def test_one_element_loop_matches_its_closed_form() -> None:
    """Euler integration of maxwell_slip_rate along a reversing contraction, the state clamped
    to [-1, 1] after each step (what MuJoCo's actrange does), equals the play operator."""
    slip = 0.01
    t = np.linspace(0.0, 4.0, 40001)
    eps = 0.1 + 0.03 * np.sin(2 * np.pi * t / 2.0) + 0.005 * np.sin(2 * np.pi * t / 0.3)
    dt = t[1] - t[0]
    w = 0.0
    out = [w]
    for i in range(1, t.size):
        w = min(1.0, max(-1.0, w + dt * m.maxwell_slip_rate(w, (eps[i] - eps[i - 1]) / dt, slip)))
        out.append(w)
    out = np.array(out)
    exact = _play(eps, slip)
    assert np.max(np.abs(out - exact)) < 1e-9
    assert out.max() == pytest.approx(1.0) and out.min() == pytest.approx(-1.0)  # both saturations reached


def test_the_loop_of_one_element_has_the_width_of_its_slip_force() -> None:
    slip = 0.005
    eps = np.concatenate([np.linspace(0.05, 0.15, 2001), np.linspace(0.15, 0.05, 2001)])
    w = _play(eps, slip)
    p = 4e5
    f = np.array([m.force(e * P.rest_length, p, wi, 0, 0, *P.kernel_args()[:11], 1.0, 0.0, 0.0)
                  for e, wi in zip(eps, w)])
    up, down = f[:2001], f[2001:][::-1]
    middle = slice(600, 1400)  # away from the reversals, both elements saturated
    assert np.allclose(down[middle] - up[middle], 2 * (P.f0 + P.f1 * p), rtol=1e-9)


def test_parameters_are_declared_and_checked() -> None:
    with pytest.raises(FieldError, match="mckibben radius"):
        McKibbenParams(radius=-1.0)
    assert len(P.kernel_args()) == 14 and P.kernel_args()[0] == P.rest_length
    assert P.without_hysteresis().force(0.03, 4e5, (1, 1, 1)) == pytest.approx(P.force(0.03, 4e5))


def test_kernel_compiles_with_numba_unchanged() -> None:
    """Every kernel function compiled by numba.njit from its own code, the helpers it calls
    compiled too (a compiled backend binds the module's functions the same way)."""
    numba = pytest.importorskip("numba")
    rng = np.random.default_rng(3)
    namespace = {"math": math}
    for name in KERNEL:
        fn = getattr(m, name)
        namespace[name] = numba.njit(types.FunctionType(fn.__code__, namespace, name))
    for name in KERNEL:
        py = getattr(m, name)
        compiled = namespace[name]
        n = py.__code__.co_argcount
        for _ in range(5):
            args = tuple(float(v) for v in rng.uniform(0.01, 1.0, n))
            if name == "force" or name == "pressure_for_force":
                args = (0.03, 4e5, 0.1, -0.2, 0.3) + P.kernel_args()
            assert compiled(*args) == pytest.approx(py(*args), rel=1e-12), name
    assert math.isfinite(namespace["gain"](0.03, 0.0, 0.0, 0.0, *P.gain_args()))
