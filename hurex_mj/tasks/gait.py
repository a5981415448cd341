"""Measured sagittal gait (hip and knee) as a derived table and a Fourier fit.

Source of the measurements: Olshen R.A., Biden E.N., Wyatt M.P., Sutherland D.H. (1989),
"Gait analysis and the bootstrap", Annals of Statistics 17(4):1419-1440; data from the
Motion Analysis Laboratory, Children's Hospital, San Diego. Distributed as the ``gait``
data set of R's ``datasets`` package (also in Ramsay & Silverman, Functional Data
Analysis, 2005), in the CSV layout of the Rdatasets collection: hip and knee flexion in
degrees at 20 phase points (0.025, 0.075, ..., 0.975 of the gait cycle) for 39 boys.

The project ships only a derived table, ``hurex_mj/data/gait_olshen1989_mean.csv``: the
mean and sample standard deviation (ddof = 1) across subjects at each phase point. boy26
is dropped because it is an exact duplicate of boy19 (every one of its 40 values is
equal), so the table is over **38** distinct subjects; the means published with the raw
file (hip 42.7 deg at 2.5 %, knee peak 73.9 deg at 72.5 %) are over all 39 columns and
differ from ours by at most 0.3 deg (tested). ``python -m hurex_mj.tasks.gait derive RAW.csv``
regenerates the table from the raw file; nothing in the project reads the raw file at
run time.

Angles here are anatomical (hip flexion and knee flexion, degrees, 0 = straight knee /
vertical thigh); :mod:`hurex_mj.core.conventions` converts them to the twin. The phase
convention is the data set's (0 = heel strike of the measured leg).

The Fourier fit, ``a0 + sum_k a_k cos(2 pi k s) + b_k sin(2 pi k s)`` over the phase s in
[0, 1), is a least-squares fit to the 20 means (6 harmonics by default: 13 coefficients;
largest residual 0.40 deg for the hip and 0.31 deg for the knee).
"""

from __future__ import annotations

import csv
import math
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Sequence

import numpy as np

from hurex_mj.core import conventions
from hurex_mj.tasks.trajectories import Fourier

#: The shipped derived table.
TABLE_PATH = Path(__file__).resolve().parent / "data" / "gait_olshen1989_mean.csv"

CITATION = ('Olshen R.A., Biden E.N., Wyatt M.P., Sutherland D.H. (1989), "Gait analysis and the '
            'bootstrap", Annals of Statistics 17(4):1419-1440; Motion Analysis Laboratory, '
            "Children's Hospital, San Diego; R datasets::gait (Rdatasets CSV layout)")

#: Subjects dropped from the raw data, with the reason.
DROPPED = {"boy26": "exact duplicate of boy19"}

#: Default number of harmonics of the Fourier fit.
DEFAULT_HARMONICS = 6

_COLUMNS = ("phase", "hip_flexion_mean_deg", "hip_flexion_sd_deg", "knee_flexion_mean_deg",
            "knee_flexion_sd_deg", "n_subjects")


@dataclass(frozen=True)
class GaitTable:
    """Across-subject mean and SD of hip and knee flexion (deg) at each phase point (0-1)."""

    phase: np.ndarray
    hip_mean: np.ndarray
    hip_sd: np.ndarray
    knee_mean: np.ndarray
    knee_sd: np.ndarray
    n_subjects: int


def derive_table(raw_path: Path | str, drop: Sequence[str] = tuple(DROPPED)) -> GaitTable:
    """Compute the derived table from the raw Rdatasets CSV (columns ``boyN.Hip Angle`` ...)."""
    with open(raw_path, newline="") as handle:
        rows = list(csv.reader(handle))
    header, body = rows[0], [[float(x) for x in row] for row in rows[1:] if row]
    data = np.array(body)
    phase = data[:, 0]
    hips, knees = [], []
    for j, name in enumerate(header[1:], start=1):
        subject, _, quantity = name.partition(".")
        if subject in drop:
            continue
        if quantity == "Hip Angle":
            hips.append((subject, data[:, j]))
        elif quantity == "Knee Angle":
            knees.append((subject, data[:, j]))
        else:
            raise ValueError(f"unexpected column {name!r} in {raw_path}")
    if [s for s, _ in hips] != [s for s, _ in knees]:
        raise ValueError(f"hip and knee columns of {raw_path} do not list the same subjects")
    hip = np.column_stack([v for _, v in hips])
    knee = np.column_stack([v for _, v in knees])
    return GaitTable(phase=phase, hip_mean=hip.mean(axis=1), hip_sd=hip.std(axis=1, ddof=1),
                     knee_mean=knee.mean(axis=1), knee_sd=knee.std(axis=1, ddof=1),
                     n_subjects=hip.shape[1])


def write_table(table: GaitTable, path: Path | str = TABLE_PATH) -> Path:
    """Write `table` as CSV with the citation in ``#`` comment lines."""
    path = Path(path)
    dropped = "; ".join(f"{k} dropped ({v})" for k, v in DROPPED.items())
    lines = [
        "# Sagittal hip and knee flexion over one normalised gait cycle, degrees (anatomical:",
        "# hip flexion +, knee flexion +, 0 = vertical thigh / straight knee); phase 0 = heel strike.",
        "# Mean and sample standard deviation (ddof=1) across subjects at each phase point.",
        f"# Source: {CITATION}.",
        f"# Derived by hurex_mj.tasks.gait.derive_table from the raw 39-subject file; {dropped}: n = {table.n_subjects}.",
        ",".join(_COLUMNS),
    ]
    for k in range(len(table.phase)):
        lines.append(f"{table.phase[k]:.3f},{table.hip_mean[k]:.4f},{table.hip_sd[k]:.4f},"
                     f"{table.knee_mean[k]:.4f},{table.knee_sd[k]:.4f},{table.n_subjects}")
    path.write_text("\n".join(lines) + "\n")
    return path


def read_table(path: Path | str = TABLE_PATH) -> GaitTable:
    """Read a derived table written by :func:`write_table`."""
    with open(path, newline="") as handle:
        rows = [row for row in csv.reader(line for line in handle if not line.startswith("#")) if row]
    if tuple(rows[0]) != _COLUMNS:
        raise ValueError(f"{path}: expected columns {_COLUMNS}, got {tuple(rows[0])}")
    data = np.array([[float(x) for x in row] for row in rows[1:]])
    return GaitTable(phase=data[:, 0], hip_mean=data[:, 1], hip_sd=data[:, 2], knee_mean=data[:, 3],
                     knee_sd=data[:, 4], n_subjects=int(data[0, 5]))


@lru_cache(maxsize=1)
def load_table() -> GaitTable:
    """The shipped derived table (cached)."""
    return read_table(TABLE_PATH)


@dataclass(frozen=True)
class FourierFit:
    """a0 + sum_k (a_k cos(2 pi k s) + b_k sin(2 pi k s)) over the gait phase s (cycles)."""

    a0: float
    cos_coefficients: tuple[float, ...]
    sin_coefficients: tuple[float, ...]

    @property
    def harmonics(self) -> int:
        return len(self.cos_coefficients)

    def __call__(self, phase) -> np.ndarray:
        s = 2.0 * math.pi * np.asarray(phase, float)
        value = np.full_like(s, self.a0)
        for k, (a, b) in enumerate(zip(self.cos_coefficients, self.sin_coefficients), start=1):
            value = value + a * np.cos(k * s) + b * np.sin(k * s)
        return value

    def trajectory(self, period: float, scale: float = 1.0, phase: float = 0.0) -> Fourier:
        """The fit as a time trajectory of `period` s, multiplied by `scale`, starting at `phase` (cycles).

        `scale` converts units/convention (it is applied to every coefficient, so it must be
        a linear map with no offset, as those of :mod:`hurex_mj.core.conventions` are).
        """
        return Fourier(period=period, a0=self.a0, cos_coefficients=self.cos_coefficients,
                       sin_coefficients=self.sin_coefficients, time_offset=phase * period).scaled(scale)


def fit_fourier(phase: np.ndarray, values: np.ndarray, harmonics: int = DEFAULT_HARMONICS) -> FourierFit:
    """Least-squares Fourier series of `harmonics` harmonics through (phase, values)."""
    phase = np.asarray(phase, float)
    if not 1 <= harmonics <= (len(phase) - 1) // 2:
        raise ValueError(f"harmonics = {harmonics!r} is outside the allowed range [1, {(len(phase) - 1) // 2}] "
                         f"for {len(phase)} data points")
    s = 2.0 * math.pi * phase
    columns = [np.ones_like(s)]
    for k in range(1, harmonics + 1):
        columns += [np.cos(k * s), np.sin(k * s)]
    coef, *_ = np.linalg.lstsq(np.column_stack(columns), np.asarray(values, float), rcond=None)
    return FourierFit(a0=float(coef[0]), cos_coefficients=tuple(float(c) for c in coef[1::2]),
                      sin_coefficients=tuple(float(c) for c in coef[2::2]))


@lru_cache(maxsize=16)
def gait_fit(harmonics: int = DEFAULT_HARMONICS) -> tuple[FourierFit, FourierFit]:
    """(hip flexion fit, knee flexion fit), degrees, to the shipped table's means."""
    table = load_table()
    return fit_fourier(table.phase, table.hip_mean, harmonics), fit_fourier(table.phase, table.knee_mean, harmonics)


def twin_trajectories(stride_period: float = 1.1, harmonics: int = DEFAULT_HARMONICS,
                      phase: float = 0.0) -> tuple[Fourier, Fourier]:
    """(hip theta_h(t), knee theta_k(t)) in the twin's convention, rad, for one stride of `stride_period` s."""
    hip_fit, knee_fit = gait_fit(harmonics)
    hip_scale = conventions.hip_from_flexion(1.0)     # rad per degree of flexion, with the sign
    knee_scale = conventions.knee_from_flexion(1.0)
    return (hip_fit.trajectory(stride_period, hip_scale, phase),
            knee_fit.trajectory(stride_period, knee_scale, phase))


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) not in (2, 3) or args[0] != "derive":
        print("usage: python -m hurex_mj.tasks.gait derive RAW.csv [OUT.csv]", file=sys.stderr)
        return 2
    out = write_table(derive_table(args[1]), args[2] if len(args) == 3 else TABLE_PATH)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
