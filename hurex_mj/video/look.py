"""The look of a frame: colours, radii and bulge, and the pure maths of a drawn PMA (length, radius, colour).

What a frame shows (a viewer should understand the run without the plots):

| element | look |
|---|---|
| leg and device | the model's own geoms (thigh, shank, foot, frame, pulley) |
| PMAs (flexor behind the thigh, extensor in front) | cylinders hanging from their thigh mount: length ``0.3 m - contraction``, radius bulging up to 1.5x at 25 % contraction, colour pale (0 bar) to saturated red (6 bar) |
| cables | thin dark capsules from each PMA's lower end to its tangent point on the pulley rim, wrapped over the rim to an anchor (dot) that turns with the shank |
| reference | a translucent green ghost shank and foot at the reference knee angle |
| text | scenario, controller, time, reference / actual knee angle, tracking error (knee - reference, deg, coloured by size), per PMA pressure and cable tension |
| chart | knee angle (white) against the reference (green, drawn ahead for the whole run) |
| legend | the pressure colour scale and the ghost |
"""

from __future__ import annotations

import math

from hurex_mj.core.units import PMA_REST_LENGTH_M

# ---- the 3D decorations (RGBA in 0-1, lengths in m) ----

#: Pressure shown as fully saturated red, bar gauge (Festo DMSP-40 maximum).
PMA_MAX_PRESSURE_BAR = 6.0
#: Radius growth at maximum contraction, as a fraction of the rest radius (a visual cue:
#: a braided muscle thickens as it shortens).
PMA_BULGE = 0.5
#: PMA colour at 0 bar and at PMA_MAX_PRESSURE_BAR (RGBA, linear interpolation between).
PMA_RGBA_EMPTY = (0.92, 0.86, 0.80, 1.0)
PMA_RGBA_FULL = (0.85, 0.04, 0.04, 1.0)
#: Colour of the PMA end fittings, the cables and their anchors.
FITTING_RGBA = (0.25, 0.25, 0.28, 1.0)
CABLE_RGBA = (0.08, 0.08, 0.08, 1.0)
CABLE_RADIUS_M = 0.0025
#: The reference ghost (translucent green).
GHOST_RGBA = (0.30, 1.00, 0.40, 0.30)
#: Opacity of the geoms a camera sees through.
SEE_THROUGH_ALPHA = 0.15

# ---- the 2D overlay (8-bit RGB) ----

#: The reference: its text, its curve in the chart and the ghost's legend swatch.
OVERLAY_GREEN = (90, 235, 110)
#: The reference drawn ahead for the whole run, in the chart.
OVERLAY_DARK_GREEN = (55, 125, 65)
#: Text and the knee's curve.
OVERLAY_WHITE = (245, 245, 245)
#: The chart's axis labels.
OVERLAY_GREY = (185, 185, 185)
#: The PMAs' numbers (pressure, tension, contraction).
OVERLAY_PINK = (250, 215, 200)


def pma_length(contraction: float, rest_length: float = PMA_REST_LENGTH_M) -> float:
    """Drawn PMA length, m: rest length minus the contraction (clipped to 0-25 %)."""
    c = min(max(float(contraction), 0.0), 0.25 * rest_length)
    return rest_length - c


def pma_radius(contraction: float, rest_radius: float, rest_length: float = PMA_REST_LENGTH_M) -> float:
    """Drawn PMA radius, m: ``rest_radius`` at 0 %, ``(1 + PMA_BULGE)`` times it at 25 %."""
    c = min(max(float(contraction), 0.0), 0.25 * rest_length)
    return rest_radius * (1.0 + PMA_BULGE * c / (0.25 * rest_length))


def pressure_rgba(pressure_bar: float) -> tuple[float, float, float, float]:
    """PMA colour for a gauge pressure: pale at 0 bar to saturated red at 6 bar (clipped)."""
    s = min(max(float(pressure_bar) / PMA_MAX_PRESSURE_BAR, 0.0), 1.0) if math.isfinite(pressure_bar) else 0.0
    return tuple(a + s * (b - a) for a, b in zip(PMA_RGBA_EMPTY, PMA_RGBA_FULL))  # type: ignore[return-value]
