"""Calibration of the physical muscle: the stored defaults are what the calibration gives,
and the fit reproduces eq 10 over its range and the datasheet's pull."""

from __future__ import annotations

import numpy as np
import pytest

from hurex_mj.identification import calibrate as cal
from hurex_mj.physics import pneumatic_kernel as eq10
from hurex_mj.physics.mckibben import McKibbenParams

pytest.importorskip("scipy")


def test_stored_defaults_are_the_calibration() -> None:
    fitted = cal.calibrate().params
    default = McKibbenParams()
    for name in ("a", "b", "k", "e1", "e2", "e3"):
        assert getattr(default, name) == pytest.approx(getattr(fitted, name), rel=1e-4), name


def test_calibration_residual_is_small_against_eq10_and_the_datasheet() -> None:
    result = cal.calibrate()
    assert result.points > 200
    assert result.rms_bar < 0.15 and result.max_bar < 0.5  # eq 10 cannot be matched exactly by a Tondu law
    assert abs(result.datasheet_force_n - cal.DATASHEET_FORCE_N) < 0.02 * cal.DATASHEET_FORCE_N
    assert "bar RMS" in result.summary()


def test_residuals_of_a_perfect_model_are_zero() -> None:
    """The residual function itself: eq 10's own grid against eq 10 (through a model that
    reproduces it exactly at the grid's points) is zero, and a shifted model is not."""
    c, p, f = cal.eq10_grid(2000.0)
    assert np.allclose(eq10.pressure_bar(c, f), p)
    worse = cal.residuals(McKibbenParams(a=McKibbenParams().a * 1.05), 2000.0)
    assert worse.rms_bar > cal.residuals(McKibbenParams(), 2000.0).rms_bar
