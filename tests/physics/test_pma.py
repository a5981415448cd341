"""PMA and valve equations (paper eqs 7-10, 13, 14) against values computed by hand here.

Coefficients are re-typed from the paper (shared/seed), not imported from the code.
"""

import math

import numpy as np
import pytest

from hurex_mj.physics import pma

# Eq 10 (paper, section 3.4): P [bar gauge] from contraction c [%] and force F [N].
P00, P10, P01, P20, P11, P30, P21 = 0.025, 0.2181, 0.001016, -0.01748, -4.796e-05, 0.000533, 7.474e-06
# Eq 9: V [m^3] from contraction x [m].
A0, A1, A2, A3 = 0.0635, 0.035, 0.0059, 0.000377
GAMMA, R, T, CF, CR = 1.4, 287.0, 293.15, 0.72, 0.528
XI, RP = 0.015, 0.02


def eq10_by_hand(c, f):
    return P00 + P10 * c + P01 * f + P20 * c**2 + P11 * c * f + P30 * c**3 + P21 * c**2 * f


# ---------------------------------------------------------------- eq 10
@pytest.mark.parametrize("c, f", [(0.0, 0.0), (0.0, 1000.0), (5.0, 500.0), (10.0, 2000.0),
                                  (15.0, 300.0), (20.0, 100.0), (25.0, 0.0), (12.3, 4321.0)])
def test_eq10_points(c, f):
    assert float(pma.pressure_from_force(c, f)) == pytest.approx(eq10_by_hand(c, f), rel=1e-12, abs=1e-12)


def test_eq10_worked_values():
    # Fully written out: c = 10 %, F = 1000 N
    # 0.025 + 2.181 + 1.016 - 1.748 - 0.4796 + 0.533 + 0.7474 = 2.2748 bar
    assert float(pma.pressure_from_force(10.0, 1000.0)) == pytest.approx(2.2748, abs=1e-9)
    # c = 0: P = 0.025 + 0.001016 F
    assert float(pma.pressure_from_force(0.0, 2000.0)) == pytest.approx(2.057, abs=1e-12)


def test_festo_blocking_force_at_6_bar():
    # At 0 % contraction eq 10 is P = p00 + p01 F: F = (6 - 0.025) / 0.001016 = 5880.9 N.
    f = float(pma.force_from_pressure(0.0, 6.0))
    assert f == pytest.approx((6.0 - 0.025) / 0.001016, rel=1e-12)
    assert f == pytest.approx(5881.0, abs=1.0)
    assert abs(f - 6000.0) / 6000.0 < 0.02   # Festo DMSP-40 datasheet: 6,000 N at 6 bar


def test_force_pressure_round_trip():
    c = np.linspace(0.0, 25.0, 11)[:, None]
    f = np.linspace(0.0, 5000.0, 9)[None, :]
    p = pma.pressure_from_force(c, f)
    assert p.shape == (11, 9)
    np.testing.assert_allclose(pma.force_from_pressure(c, p), np.broadcast_to(f, p.shape), rtol=1e-9, atol=1e-7)


def test_force_inverse_by_hand():
    # Eq 10 is linear in F: F = (P - offset(c)) / slope(c).
    c, p = 8.0, 3.0
    offset = P00 + P10 * c + P20 * c**2 + P30 * c**3
    slope = P01 + P11 * c + P21 * c**2
    assert float(pma.force_from_pressure(c, p)) == pytest.approx((p - offset) / slope, rel=1e-12)


def test_force_never_negative_slack_below_zero_force_pressure():
    c = np.linspace(0.0, 25.0, 26)
    p0 = np.array([eq10_by_hand(ci, 0.0) for ci in c])   # zero-force pressure
    np.testing.assert_allclose(pma.force_from_pressure(c, p0 - 0.2), 0.0, atol=0)
    np.testing.assert_allclose(pma.force_from_pressure(c, np.zeros_like(c) - 1.0), 0.0, atol=0)
    assert np.all(pma.force_from_pressure(c, p0 + 0.1) > 0.0)
    grid = pma.force_from_pressure(np.linspace(0, 25, 51)[:, None], np.linspace(-1, 6, 71)[None, :])
    assert np.all(grid >= 0.0)


def test_eq10_broadcasting_shapes():
    assert pma.pressure_from_force(np.zeros(4), 100.0).shape == (4,)
    assert pma.pressure_from_force(np.zeros((2, 1)), np.zeros(3)).shape == (2, 3)
    assert pma.force_from_pressure(5.0, np.ones((3, 2))).shape == (3, 2)
    assert np.ndim(pma.pressure_from_force(1.0, 2.0)) == 0


# ---------------------------------------------------------------- eq 9
def test_volume_at_rest_is_the_cylinder():
    cylinder = math.pi * 0.02**2 * 0.3
    assert float(pma.volume(0.0)) == pytest.approx(cylinder, rel=1e-3)


@pytest.mark.parametrize("x", [0.0, 0.01, 0.03, 0.05, 0.075])
def test_volume_polynomial(x):
    assert float(pma.volume(x)) == pytest.approx(A0 * x**3 + A1 * x**2 + A2 * x + A3, rel=1e-13)


def test_volume_rate_is_derivative():
    x, xd = 0.04, 0.3
    assert float(pma.volume_rate(x, xd)) == pytest.approx((3 * A0 * x**2 + 2 * A1 * x + A2) * xd, rel=1e-13)
    h = 1e-6
    fd = (float(pma.volume(x + h)) - float(pma.volume(x - h))) / (2 * h) * xd
    assert float(pma.volume_rate(x, xd)) == pytest.approx(fd, rel=1e-7)
    assert pma.volume(np.zeros((2, 3))).shape == (2, 3)
    assert pma.volume_rate(np.zeros(3), np.ones((2, 1))).shape == (2, 3)


# ---------------------------------------------------------------- eq 7
def choked_by_hand(a, pu):
    return a * CF * pu * math.sqrt(GAMMA / (R * T) * (2 / (GAMMA + 1)) ** ((GAMMA + 1) / (GAMMA - 1)))


def unchoked_by_hand(a, pu, pd):
    s = pd / pu
    return (a * CF * pu * math.sqrt(2 * GAMMA / (R * T * (GAMMA - 1)))
            * math.sqrt(1 - s ** ((GAMMA - 1) / GAMMA)) * s ** (1 / GAMMA))


def test_choked_flow_value():
    a, pu, pd = 2e-6, 701325.0, 201325.0        # ratio 0.287 <= 0.528
    expected = choked_by_hand(a, pu)
    # Numerically: sqrt(1.4/(287*293.15) * (1/1.2)^6) = 2.36067e-3 s/m
    assert expected == pytest.approx(2e-6 * 0.72 * 701325.0 * 2.36067e-3, rel=1e-5)
    assert float(pma.mass_flow(a, pu, pd)) == pytest.approx(expected, rel=1e-12)
    # Choked flow does not depend on the downstream pressure.
    assert float(pma.mass_flow(a, pu, 101325.0)) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("pd", [400000.0, 500000.0, 650000.0, 700000.0])
def test_unchoked_flow_value(pd):
    a, pu = 1.5e-6, 701325.0
    assert float(pma.mass_flow(a, pu, pd)) == pytest.approx(unchoked_by_hand(a, pu, pd), rel=1e-12)


def test_flow_continuous_at_critical_ratio():
    a, pu = 2e-6, 500000.0
    below = float(pma.mass_flow(a, pu, pu * CR * (1 - 1e-9)))
    above = float(pma.mass_flow(a, pu, pu * CR * (1 + 1e-9)))
    assert abs(above - below) / below < 0.01
    # and the unchoked branch by hand at C_r agrees with the choked value
    assert unchoked_by_hand(a, pu, pu * CR) == pytest.approx(choked_by_hand(a, pu), rel=1e-3)


def test_flow_zero_at_equal_pressures_and_sign_flip():
    assert float(pma.mass_flow(2e-6, 300000.0, 300000.0)) == 0.0
    fwd = float(pma.mass_flow(2e-6, 400000.0, 300000.0))
    back = float(pma.mass_flow(2e-6, 300000.0, 400000.0))
    assert fwd > 0 and back < 0
    assert back == pytest.approx(-unchoked_by_hand(2e-6, 400000.0, 300000.0), rel=1e-12)
    # back-flow from a choked ratio
    assert float(pma.mass_flow(1e-6, 101325.0, 701325.0)) == pytest.approx(-choked_by_hand(1e-6, 701325.0), rel=1e-12)


def test_flow_proportional_to_area_and_vectorised():
    areas = np.array([0.0, 0.5e-6, 1e-6, 2e-6])
    q = pma.mass_flow(areas, 701325.0, 301325.0)
    assert q.shape == (4,)
    np.testing.assert_allclose(q, areas * choked_by_hand(1.0, 701325.0), rtol=1e-12)
    assert pma.mass_flow(1e-6, np.full((2, 3), 5e5), np.full((3,), 2e5)).shape == (2, 3)


def test_flow_rejects_non_positive_absolute_pressure():
    with pytest.raises(ValueError, match="p_up_pa"):
        pma.mass_flow(1e-6, 0.0, 1e5)
    with pytest.raises(ValueError):
        pma.mass_flow(1e-6, 1e5, -5.0)


# ---------------------------------------------------------------- eq 8 and 13
def test_eq8_by_hand():
    p, v, vd, m = 4e5, 5e-4, 2e-4, 1e-3
    expected = GAMMA * R * T * m / v - GAMMA * p / v * vd
    assert float(pma.pressure_rate(p, v, vd, m)) == pytest.approx(expected, rel=1e-13)
    # closed PMA (m-dot = 0): dP/P = -gamma dV/V
    assert float(pma.pressure_rate(p, v, vd, 0.0)) == pytest.approx(-1.4 * 4e5 * 2e-4 / 5e-4, rel=1e-13)


def test_eq13_by_hand():
    p, pdot, v, vd = 3e5, 2e5, 5.5e-4, -1e-4
    expected = pdot * v / (GAMMA * R * T) + p * vd / (R * T)
    assert float(pma.mass_flow_for_pressure_rate(p, pdot, v, vd)) == pytest.approx(expected, rel=1e-13)


def test_eq8_and_eq13_are_inverses():
    rng = np.random.default_rng(3)
    p = rng.uniform(1.0e5, 7.0e5, 50)
    v = rng.uniform(3.7e-4, 8e-4, 50)
    vd = rng.uniform(-5e-4, 5e-4, 50)
    m = rng.uniform(-3e-3, 3e-3, 50)
    pdot = pma.pressure_rate(p, v, vd, m)
    np.testing.assert_allclose(pma.mass_flow_for_pressure_rate(p, pdot, v, vd), m, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(pma.pressure_rate(p, v, vd, pma.mass_flow_for_pressure_rate(p, pdot, v, vd)),
                               pdot, rtol=1e-9, atol=1e-6)


# ---------------------------------------------------------------- eq 14
@pytest.mark.parametrize("theta", [-1.4, -0.5, 0.0, 0.3, 1.0, 1.5])
def test_contraction_from_knee(theta):
    c = pma.contraction_from_knee(theta)
    assert c.shape == (2,)
    assert c[0] == pytest.approx(XI + RP * (theta + math.pi / 4), rel=1e-13)
    assert c[1] == pytest.approx(XI + RP * (math.pi / 4 - theta), rel=1e-13)
    assert c[0] + c[1] == pytest.approx(2 * XI + RP * math.pi / 2, rel=1e-13)


def test_contraction_from_knee_values_and_shapes():
    c = pma.contraction_from_knee(0.0)
    # x_i + r pi/4 = 0.015 + 0.0157080 = 0.0307080 m (10.236 %)
    np.testing.assert_allclose(c, [0.030707963, 0.030707963], rtol=1e-8)
    th = np.linspace(-1.5, 1.5, 12).reshape(3, 4)
    cc = pma.contraction_from_knee(th)
    assert cc.shape == (3, 4, 2)
    np.testing.assert_allclose(cc.sum(axis=-1), 2 * XI + RP * math.pi / 2, rtol=1e-13)
    # the flexor (index 0) contracts as theta_k grows
    assert np.all(np.diff(pma.contraction_from_knee(np.linspace(-1, 1, 5))[:, 0]) > 0)
    c2 = pma.contraction_from_knee(0.2, initial_contraction=0.01, pulley_radius=0.03)
    np.testing.assert_allclose(c2, [0.01 + 0.03 * (0.2 + math.pi / 4), 0.01 + 0.03 * (math.pi / 4 - 0.2)], rtol=1e-13)
