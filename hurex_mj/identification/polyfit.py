"""Polynomial surfaces P(contraction, F) as MATLAB's ``fit(..., 'polyMN')``: terms, least squares, 95 % bounds, R^2.

``polyMN`` (M the order in x = contraction %, N in y = force N) has every term x^i y^j
with i <= M, j <= N and i + j <= max(M, N), named ``p{i}{j}`` and ordered by total degree,
x's power first (p00, p10, p01, p20, p11, p02, ...): poly31 is exactly eq 10's seven
terms. Adding an order only adds terms (the sets are nested), so R^2 never decreases.

Bounds are MATLAB's: coefficient +- t_{0.975, n - p} * its standard error, the error
variance estimated from the residuals (scipy.stats.t; scipy is in the test extra).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hurex_mj.core.extras import install_hint

#: Orders tried, as in the paper's Table 1.
ORDERS = (1, 2, 3, 4, 5)


def terms(m: int, n: int) -> list[tuple[int, int]]:
    """(i, j) powers of polyMN in MATLAB's order."""
    top = max(m, n)
    return [(i, d - i) for d in range(top + 1) for i in range(d, -1, -1) if i <= m and d - i <= n]


def term_names(m: int, n: int) -> list[str]:
    return [f"p{i}{j}" for i, j in terms(m, n)]


def design(x: np.ndarray, y: np.ndarray, m: int, n: int) -> np.ndarray:
    """The regression matrix of polyMN at the points (x, y)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    return np.column_stack([x ** i * y ** j for i, j in terms(m, n)])


@dataclass(frozen=True)
class SurfaceFit:
    """A fitted polyMN: coefficients and their 95 % bounds (in :func:`term_names` order), R^2."""

    m: int
    n: int
    coefficients: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    r2: float
    rmse: float
    points: int

    @property
    def names(self) -> list[str]:
        return term_names(self.m, self.n)

    def evaluate(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return design(np.ravel(x), np.ravel(y), self.m, self.n) @ self.coefficients

    def as_dict(self) -> dict[str, float]:
        return dict(zip(self.names, (float(c) for c in self.coefficients)))


def fit(x: np.ndarray, y: np.ndarray, z: np.ndarray, m: int, n: int, confidence: float = 0.95) -> SurfaceFit:
    """Least-squares polyMN of z(x, y) with `confidence` bounds (t distribution, as MATLAB)."""
    try:
        from scipy.stats import t as student
    except ImportError as exc:
        raise ImportError(f"the surface fits need scipy for their confidence bounds: {install_hint('sweep')}") \
            from exc
    a = design(x, y, m, n)
    z = np.asarray(z, float)
    scale = np.linalg.norm(a, axis=0)
    scale[scale == 0.0] = 1.0
    q, r = np.linalg.qr(a / scale)  # scaled columns: x^5 y^5 spans ~30 decades
    coef_scaled = np.linalg.solve(r, q.T @ z)
    residual = z - (a / scale) @ coef_scaled
    dof = z.size - a.shape[1]
    if dof <= 0:
        raise ValueError(f"poly{m}{n} has {a.shape[1]} terms but only {z.size} points")
    sigma2 = float(residual @ residual) / dof
    r_inv = np.linalg.inv(r)
    se = np.sqrt(sigma2 * np.sum(r_inv ** 2, axis=1)) / scale
    coef = coef_scaled / scale
    half = student.ppf(0.5 + confidence / 2.0, dof) * se
    total = float(np.sum((z - z.mean()) ** 2))
    r2 = 1.0 - float(residual @ residual) / total
    return SurfaceFit(m, n, coef, coef - half, coef + half, r2, float(np.sqrt(np.mean(residual ** 2))), z.size)


def r2_table(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """R^2 of every polyMN, shape (5, 5): row = force order N - 1, column = contraction order M - 1
    (the layout of the paper's Table 1)."""
    return np.array([[fit(x, y, z, m, n).r2 for m in ORDERS] for n in ORDERS])


def smallest_order(table: np.ndarray, threshold: float) -> tuple[int, int] | None:
    """(M, N) with the fewest terms (then lowest M + N) whose R^2 >= `threshold`; None if none."""
    cells = [(len(terms(m, n)), m + n, m, n) for n in ORDERS for m in ORDERS if table[n - 1, m - 1] >= threshold]
    return (min(cells)[2], min(cells)[3]) if cells else None
