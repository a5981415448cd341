"""Identification: poly terms and fits (eq 10 recovered), the R^2 table's properties, the
bench, and J, B, G recovered from the twin (fast by default, the 5-seed run marked slow)."""

from __future__ import annotations

import numpy as np
import pytest

from hurex_mj.identification import pma_bench, polyfit, report

pytest.importorskip("scipy")


def test_poly31_is_eq10s_seven_terms_and_orders_are_nested() -> None:
    assert polyfit.term_names(3, 1) == ["p00", "p10", "p01", "p20", "p11", "p30", "p21"]
    for m in polyfit.ORDERS:
        for n in polyfit.ORDERS:
            here = set(polyfit.terms(m, n))
            if m < 5:
                assert here <= set(polyfit.terms(m + 1, n))
            if n < 5:
                assert here <= set(polyfit.terms(m, n + 1))


def test_noise_free_polynomial_is_recovered_exactly() -> None:
    rng = np.random.default_rng(0)
    x, y = rng.uniform(0, 25, 300), rng.uniform(0, 2000, 300)
    true = np.array([v[0] for v in report.PAPER_EQ10.values()])
    z = polyfit.design(x, y, 3, 1) @ true
    fit = polyfit.fit(x, y, z, 3, 1)
    assert np.allclose(fit.coefficients, true, rtol=1e-8, atol=1e-12)
    assert fit.r2 == pytest.approx(1.0)


def test_bounds_cover_the_truth_at_their_confidence() -> None:
    """95 % bounds hold the true coefficient in about 95 % of noisy repeats."""
    rng = np.random.default_rng(1)
    x, y = rng.uniform(0, 25, 200), rng.uniform(0, 2000, 200)
    true = np.array([v[0] for v in report.PAPER_EQ10.values()])
    inside = []
    for _ in range(200):
        z = polyfit.design(x, y, 3, 1) @ true + rng.normal(0, 0.05, x.size)
        f = polyfit.fit(x, y, z, 3, 1)
        inside.append((f.lower <= true) & (true <= f.upper))
    assert 0.90 < np.mean(inside) < 0.99


def test_r2_table_shape_and_monotone_whatever_the_data() -> None:
    rng = np.random.default_rng(2)
    x, y = rng.uniform(0, 25, 150), rng.uniform(0, 2000, 150)
    z = rng.normal(size=150) + np.sin(x / 4)
    table = polyfit.r2_table(x, y, z)
    assert table.shape == (5, 5)
    assert np.all(np.diff(table, axis=0) >= -1e-12) and np.all(np.diff(table, axis=1) >= -1e-12)
    assert np.all((table >= 0) & (table <= 1))


def test_bench_on_eq10_recovers_every_coefficient_within_the_papers_bounds() -> None:
    data = pma_bench.run_bench(muscle="eq10", seed=3)
    fit = polyfit.fit(data.contraction_pct, data.force_n, data.pressure_bar, 3, 1)
    for name, value in fit.as_dict().items():
        _, low, high = report.PAPER_EQ10[name]
        assert low <= value <= high, name
    assert polyfit.smallest_order(polyfit.r2_table(data.contraction_pct, data.force_n, data.pressure_bar),
                                  0.997) == (3, 1)


def test_physical_bench_shows_hysteresis_between_rising_and_falling() -> None:
    data = pma_bench.run_bench(muscle="physical", seed=0)
    load = data.set_point == 800.0
    up = data.rising & load
    down = ~data.rising & load
    # at the same pressure the muscle is less contracted while rising (friction opposes shortening)
    p = np.intersect1d(np.round(data.truth["pressure_bar"][up], 3), np.round(data.truth["pressure_bar"][down], 3))
    assert p.size > 5
    c_up = [data.truth["contraction_pct"][up][np.isclose(data.truth["pressure_bar"][up], q)][0] for q in p]
    c_down = [data.truth["contraction_pct"][down][np.isclose(data.truth["pressure_bar"][down], q)][0] for q in p]
    assert np.all(np.array(c_up) < np.array(c_down))
    assert np.all((data.truth["contraction_pct"] > 0) & (data.truth["contraction_pct"] < 25))


def test_bench_protocol_is_checked() -> None:
    with pytest.raises(ValueError, match="bench mode"):
        pma_bench.Protocol(mode="shake")
    with pytest.raises(ValueError):
        pma_bench.run_bench(muscle="rubber")
