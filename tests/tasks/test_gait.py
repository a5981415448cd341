"""The shipped gait table (Olshen et al. 1989) and its Fourier fit."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from hurex_mj.tasks import gait

#: The measured data the shipped table was derived from: the workplace's shared/ folder
#: beside the checkout (or HUREX_GAIT_DATA). Optional: the project never reads it at run time.
RAW = Path(os.environ.get("HUREX_GAIT_DATA",
                          Path(__file__).resolve().parents[3] / "shared" / "data" / "gait_olshen1989.csv"))

#: Means over all 39 columns published with the raw data (data README), degrees, and the
#: values of the duplicate boy26 at those phase points, copied by hand from the raw file.
#: (phase, quantity, published 39-column mean, boy26 value)
PUBLISHED = [
    (0.025, "hip", 42.7, 36.0),
    (0.525, "hip", 1.1, -3.0),
    (0.875, "hip", 49.0, 41.0),
    (0.025, "knee", 13.0, 16.0),
    (0.125, "knee", 22.2, 22.0),
    (0.425, "knee", 10.4, 16.0),
    (0.725, "knee", 73.9, 74.0),
]


def test_shipped_table_layout_and_citation():
    table = gait.load_table()
    assert table.n_subjects == 38
    assert np.allclose(table.phase, np.arange(0.025, 1.0, 0.05))
    text = gait.TABLE_PATH.read_text()
    assert "Olshen" in text and "Annals of Statistics 17(4):1419-1440" in text
    assert "boy26 dropped" in text
    assert np.all((table.hip_sd > 3.0) & (table.hip_sd < 12.0))
    assert np.all((table.knee_sd > 3.0) & (table.knee_sd < 12.0))


@pytest.mark.parametrize("phase, quantity, published, boy26", PUBLISHED)
def test_table_reproduces_the_published_means(phase, quantity, published, boy26):
    """Our mean is over the 38 distinct subjects; adding boy26 back gives the published
    39-column mean (to its one decimal), and ours is within 0.3 deg of it."""
    table = gait.load_table()
    k = int(np.argmin(np.abs(table.phase - phase)))
    mean38 = (table.hip_mean if quantity == "hip" else table.knee_mean)[k]
    assert (38 * mean38 + boy26) / 39 == pytest.approx(published, abs=0.05)
    assert mean38 == pytest.approx(published, abs=0.3)


def test_knee_peak_is_in_swing_and_hip_minimum_at_push_off():
    table = gait.load_table()
    assert table.phase[np.argmax(table.knee_mean)] == pytest.approx(0.725)
    assert table.phase[np.argmin(table.hip_mean)] == pytest.approx(0.525)


@pytest.mark.parametrize("harmonics, tolerance", [(6, 0.5), (5, 0.6)])
def test_fourier_fit_residual_at_the_data_points(harmonics, tolerance):
    table = gait.load_table()
    hip_fit, knee_fit = gait.gait_fit(harmonics)
    assert np.max(np.abs(hip_fit(table.phase) - table.hip_mean)) < tolerance
    assert np.max(np.abs(knee_fit(table.phase) - table.knee_mean)) < tolerance
    # and it stays well inside the across-subject spread between the data points
    fine = np.linspace(0.0, 1.0, 401)
    assert np.all((knee_fit(fine) > 0.0) & (knee_fit(fine) < 80.0))


def test_fit_is_periodic_and_the_trajectory_converts_to_the_twin():
    hip_fit, knee_fit = gait.gait_fit()
    assert float(knee_fit(0.0)) == pytest.approx(float(knee_fit(1.0)))
    hip, knee = gait.twin_trajectories(stride_period=2.0)
    for s in (0.1, 0.5, 0.8):
        assert hip.state(2.0 * s)[0] == pytest.approx(-math.radians(float(hip_fit(s))))
        assert knee.state(2.0 * s)[0] == pytest.approx(math.radians(float(knee_fit(s))))


def test_fit_rejects_too_many_harmonics():
    table = gait.load_table()
    with pytest.raises(ValueError, match="harmonics"):
        gait.fit_fourier(table.phase, table.knee_mean, harmonics=10)


def test_table_roundtrip(tmp_path):
    table = gait.load_table()
    back = gait.read_table(gait.write_table(table, tmp_path / "t.csv"))
    assert back.n_subjects == table.n_subjects
    assert np.allclose(back.knee_mean, table.knee_mean, atol=1e-4)
    assert np.allclose(back.hip_sd, table.hip_sd, atol=1e-4)


@pytest.mark.skipif(not RAW.exists(), reason=f"raw gait data not found at {RAW} (set HUREX_GAIT_DATA to check the shipped table against it)")
def test_shipped_table_is_derived_from_the_raw_file():
    derived = gait.derive_table(RAW)
    table = gait.load_table()
    assert derived.n_subjects == 38
    for name in ("hip_mean", "hip_sd", "knee_mean", "knee_sd"):
        assert np.allclose(getattr(derived, name), getattr(table, name), atol=1e-4), name
    with_duplicate = gait.derive_table(RAW, drop=())
    assert with_duplicate.n_subjects == 39
    assert with_duplicate.hip_mean[0] == pytest.approx(42.7, abs=0.05)
