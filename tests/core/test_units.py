"""Unit conversions (hurex_mj.core.units) against hand-written definitions."""

import math

import numpy as np
import pytest

from hurex_mj.core import units


def test_constants():
    assert units.ATMOSPHERE_PA == 101325.0
    assert units.PA_PER_BAR == 100000.0
    assert units.PMA_REST_LENGTH_M == pytest.approx(0.3, abs=0, rel=1e-15)
    assert units.AIR_DENSITY_NORMAL_KG_M3 == pytest.approx(1.2922, abs=1e-12)
    # Eq 14's "+45" is degrees of pulley rotation.
    assert units.EQ14_OFFSET_RAD == pytest.approx(math.pi / 4, rel=1e-15)
    assert units.EQ14_OFFSET_RAD == pytest.approx(math.radians(45.0), rel=1e-15)


@pytest.mark.parametrize("bar, pa", [(0.0, 101325.0), (6.0, 701325.0), (2.5, 351325.0), (-1.01325, 0.0)])
def test_gauge_bar_absolute_pa(bar, pa):
    assert float(units.gauge_bar_to_absolute_pa(bar)) == pytest.approx(pa, abs=1e-9)
    assert float(units.absolute_pa_to_gauge_bar(pa)) == pytest.approx(bar, abs=1e-12)


def test_pressure_conversions_vectorise_and_round_trip():
    bar = np.linspace(-1.0, 6.0, 15).reshape(3, 5)
    pa = units.gauge_bar_to_absolute_pa(bar)
    assert pa.shape == (3, 5)
    np.testing.assert_allclose(pa, bar * 1e5 + 101325.0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(units.absolute_pa_to_gauge_bar(pa), bar, rtol=0, atol=1e-12)


@pytest.mark.parametrize("metres, percent", [(0.0, 0.0), (0.03, 10.0), (0.075, 25.0), (0.3, 100.0), (0.015, 5.0)])
def test_contraction_percent_metres(metres, percent):
    assert float(units.contraction_m_to_percent(metres)) == pytest.approx(percent, rel=1e-12, abs=1e-12)
    assert float(units.contraction_percent_to_m(percent)) == pytest.approx(metres, rel=1e-12, abs=1e-15)


def test_contraction_vectorised():
    x = np.array([[0.0, 0.01], [0.02, 0.06]])
    np.testing.assert_allclose(units.contraction_m_to_percent(x), x / 0.3 * 100.0, rtol=1e-14)
    np.testing.assert_allclose(units.contraction_percent_to_m(units.contraction_m_to_percent(x)), x, rtol=1e-14)


def test_normal_litres():
    # DIN 1343: 1 NL of air is 1.2922 g.
    assert float(units.kg_to_normal_litres(1.2922e-3)) == pytest.approx(1.0, rel=1e-12)
    assert float(units.kg_to_normal_litres(1.0)) == pytest.approx(1000.0 / 1.2922, rel=1e-12)
    np.testing.assert_allclose(units.kg_to_normal_litres(np.array([0.0, 2.5844e-3])), [0.0, 2.0], rtol=1e-12)


def test_degrees_radians():
    assert float(units.deg(math.pi)) == pytest.approx(180.0, rel=1e-14)
    assert float(units.rad(90.0)) == pytest.approx(math.pi / 2, rel=1e-14)
    np.testing.assert_allclose(units.rad(units.deg(np.array([0.1, -1.4]))), [0.1, -1.4], rtol=1e-14)
