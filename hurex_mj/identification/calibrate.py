"""Calibrate the physical muscle's static law to eq 10 and the Festo DMSP-40 datasheet (scipy least squares).

The hysteresis-free backbone of :mod:`hurex_mj.physics.mckibben` (Tondu-Lopez a, b, k and
the bladder terms e1-e3) is fitted, in pressure (bar), to

(a) eq 10 on a grid of its measured range: 0-25 % contraction in 1 % steps, 0-6 bar in
    0.25 bar steps, keeping the points whose eq 10 force lies in (0, `max_force_n`] N
    (the loads of the bench, :data:`hurex_mj.identification.pma_bench.LOADS_N`);
(b) the datasheet point: 6,000 N at 6 bar and 0 % (its force error turned into bar by eq
    10's slope at 0 %, weighted like all the eq 10 points at 0 % together). The 25 %
    maximum contraction is the law's end stop (``max_ratio``), not a fitted point.

The friction (f0, f1) and slip constants are not fitted: eq 10 is a single-valued surface
with no hysteresis in it. :func:`calibrate` returns the fitted parameters and the residual
(:class:`Calibration`); ``hurex-mj identify pma`` prints it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from hurex_mj.core.extras import install_hint
from hurex_mj.core.units import PA_PER_BAR
from hurex_mj.physics import mckibben
from hurex_mj.physics import pneumatic_kernel as eq10
from hurex_mj.physics.mckibben import McKibbenParams

#: Festo DMSP-40 datasheet: theoretical pull at 6 bar and 0 % contraction, N.
DATASHEET_FORCE_N = 6000.0
DATASHEET_PRESSURE_BAR = 6.0



@dataclass(frozen=True)
class Calibration:
    """Fitted parameters and the residuals (bar and N) against eq 10 and the datasheet."""

    params: McKibbenParams
    points: int
    rms_bar: float
    max_bar: float
    rms_n: float
    max_n: float
    datasheet_force_n: float

    def summary(self) -> str:
        return (f"calibration against eq 10 ({self.points} points, 0-25 %, 0-6 bar): residual {self.rms_bar:.3f} bar "
                f"RMS, {self.max_bar:.3f} bar max; {self.rms_n:.1f} N RMS, {self.max_n:.1f} N max. Datasheet: "
                f"{self.datasheet_force_n:.0f} N at 6 bar and 0 % (Festo: {DATASHEET_FORCE_N:.0f} N; eq 10: "
                f"{float(eq10.force_n(0.0, DATASHEET_PRESSURE_BAR)):.0f} N)")


def eq10_grid(max_force_n: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(contraction %, pressure bar, eq 10 force N) of the calibration grid (see the module docstring)."""
    c, p = np.meshgrid(np.arange(0.0, 25.0 + 1e-9, 1.0), np.arange(0.0, 6.0 + 1e-9, 0.25))
    c, p = c.ravel(), p.ravel()
    f = (p - eq10.eq10_offset_bar(c)) / eq10.eq10_slope_bar_per_n(c)
    keep = (f > 0.0) & (f <= max_force_n)
    return c[keep], p[keep], f[keep]


def _backbone(params: McKibbenParams) -> McKibbenParams:
    return params.without_hysteresis()


def model_pressure_bar(params: McKibbenParams, contraction_pct: np.ndarray, force_n: np.ndarray) -> np.ndarray:
    """Backbone (no hysteresis) gauge pressure, bar, for force N at contraction %, vectorised."""
    args = _backbone(params).kernel_args()
    x = np.asarray(contraction_pct, float) / 100.0 * params.rest_length
    return np.array([mckibben.pressure_for_force(xi, fi, 0.0, 0.0, 0.0, *args)
                     for xi, fi in zip(x.ravel(), np.asarray(force_n, float).ravel())]) / PA_PER_BAR


def model_force_n(params: McKibbenParams, contraction_pct: np.ndarray, pressure_bar: np.ndarray) -> np.ndarray:
    """Backbone force, N (>= 0), at contraction % and gauge pressure bar, vectorised."""
    args = _backbone(params).kernel_args()
    x = np.asarray(contraction_pct, float) / 100.0 * params.rest_length
    return np.array([mckibben.force(xi, pi * PA_PER_BAR, 0.0, 0.0, 0.0, *args)
                     for xi, pi in zip(x.ravel(), np.asarray(pressure_bar, float).ravel())])


def residuals(params: McKibbenParams, max_force_n: float) -> Calibration:
    """The residuals of `params` against eq 10 and the datasheet (no fitting)."""
    c, p, f = eq10_grid(max_force_n)
    dp = model_pressure_bar(params, c, f) - p
    df = model_force_n(params, c, p) - f
    sheet = float(model_force_n(params, np.array([0.0]), np.array([DATASHEET_PRESSURE_BAR]))[0])
    return Calibration(params, int(c.size), float(np.sqrt(np.mean(dp ** 2))), float(np.max(np.abs(dp))),
                       float(np.sqrt(np.mean(df ** 2))), float(np.max(np.abs(df))), sheet)


def calibrate(max_force_n: float = 2000.0, start: McKibbenParams | None = None) -> Calibration:
    """Least-squares fit of a, b, k, e1-e3 (pressure residual in bar); needs scipy."""
    try:
        from scipy.optimize import least_squares
    except ImportError as exc:  # scipy comes with dm-control, and is in the sweep extra
        raise ImportError(f"calibrating the muscle needs scipy: {install_hint('sweep')}") from exc
    start = start or McKibbenParams()
    c, p, f = eq10_grid(max_force_n)
    sheet_weight = np.sqrt(np.count_nonzero(c == 0.0))
    slope0 = float(eq10.eq10_slope_bar_per_n(0.0))
    area_pa = np.pi * start.radius ** 2 * PA_PER_BAR  # N per bar per unit of [a (1 - k eps)^2 - b]
    eps = c / 100.0
    # Gain = area (g0 + g1 eps + g2 eps^2) with g0 = a - b, g1 = -2 a k, g2 = a k^2: the force
    # is linear in (g0, g1, g2, e1, e2, e3), so a linear solve (force errors turned into bar by
    # eq 10's slope) gives a start free of local minima; the pressure residual is then refined.
    rows = np.column_stack([area_pa * p, area_pa * p * eps, area_pa * p * eps ** 2, -eps, -eps ** 2, -eps ** 3])
    weight = eq10.eq10_slope_bar_per_n(c)[:, None]
    sheet_row = np.array([[area_pa * DATASHEET_PRESSURE_BAR, 0, 0, 0, 0, 0]]) * sheet_weight * slope0
    x0 = np.linalg.lstsq(np.vstack([rows * weight, sheet_row]),
                         np.concatenate([f * weight[:, 0], [sheet_weight * slope0 * DATASHEET_FORCE_N]]), rcond=None)[0]

    def fun(x: np.ndarray) -> np.ndarray:
        g0, g1, g2, e1, e2, e3 = x
        gain = area_pa * (g0 + eps * (g1 + eps * g2))
        pressure = (f + eps * (e1 + eps * (e2 + eps * e3))) / np.where(gain < 1e-9, 1e-9, gain)
        return np.concatenate([pressure - p, [sheet_weight * slope0 * (area_pa * g0 * DATASHEET_PRESSURE_BAR
                                                                         - DATASHEET_FORCE_N)]])

    g0, g1, g2, e1, e2, e3 = least_squares(fun, x0, x_scale=np.abs(x0) + 1e-9).x
    if g2 <= 0.0 or g1 >= 0.0:
        raise RuntimeError(f"the calibrated gain is not of the Tondu-Lopez form (g1 = {g1:g}, g2 = {g2:g})")
    a = g1 * g1 / (4.0 * g2)
    fitted = dict(a=a, b=a - g0, k=-g1 / (2.0 * a), e1=e1, e2=e2, e3=e3)
    return residuals(replace(start, **{name: float(v) for name, v in fitted.items()}), max_force_n)
