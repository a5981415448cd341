"""One segment of a cubic Hermite curve, in plain float arithmetic (also compiled by the native backend)."""

from __future__ import annotations


def hermite_segment(s: float, h: float, p0: float, p1: float, m0: float, m1: float) -> tuple[float, float, float]:
    """(value, first and second derivative) at s in [0, 1] of the segment of length `h`
    from `p0` to `p1` with end tangents `m0`, `m1` (already scaled by h).

    Products, not powers: a compiler may turn ``s ** 2`` into ``s * s`` while libm's pow
    differs from it in the last bit now and then, and both backends must agree bit for bit.
    """
    s2 = s * s
    s3 = s2 * s
    h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
    d00, d10, d01, d11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s
    a00, a10, a01, a11 = 12 * s - 6, 6 * s - 4, -12 * s + 6, 6 * s - 2
    value = h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1
    rate = (d00 * p0 + d10 * m0 + d01 * p1 + d11 * m1) / h
    curvature = (a00 * p0 + a10 * m0 + a01 * p1 + a11 * m1) / (h * h)
    return value, rate, curvature
