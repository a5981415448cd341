"""The PMA labels: each PMA's pressure, tension and contraction beside it, off the thigh, inside the frame."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Mapping, Sequence

import mujoco
import numpy as np

from hurex_mj.core.units import contraction_m_to_percent
from hurex_mj.video.geometry import DeviceGeometry, pma_segment
from hurex_mj.video.look import OVERLAY_PINK
from hurex_mj.video.overlay.fonts import Canvas, Style
from hurex_mj.video.overlay.panel import forces_text
from hurex_mj.video.scene import project

if TYPE_CHECKING:
    from hurex_mj.plant.twin import KneeTwin

Anchors = Mapping[str, tuple[float, float]]


def label_anchors(scene: mujoco.MjvScene, twin: KneeTwin, geometry: DeviceGeometry,
                  size: tuple[int, int]) -> dict[str, tuple[float, float]]:
    """Pixel (x, y) of each PMA's middle as drawn in the last rendered view of `scene`."""
    tops_ends = [pma_segment(twin, i, geometry) for i in (0, 1)]
    points = np.array([0.5 * (t + e) for t, e, _ in tops_ends])
    px = project(scene, points, size)
    return {"flexor": tuple(px[0]), "extensor": tuple(px[1])}


def place(style: Style, anchor: Sequence[float], direction: Sequence[float], tw: float, th: float, top: float,
          bottom: float) -> tuple[float, float, float]:
    """Top-left corner of a tw x th box beyond `anchor` along `direction` (its near edge a
    gap away), kept inside [top, bottom]; and how far keeping it inside moved it."""
    reach = style.px * 1.3 + abs(direction[0]) * tw / 2 + abs(direction[1]) * th / 2
    cx, cy = np.asarray(anchor, float) + reach * np.asarray(direction, float)
    tx, ty = cx - tw / 2, cy - th / 2
    fx = min(max(tx, 2), style.width - tw - 2)
    fy = min(max(ty, top), bottom - th)
    return fx, fy, float(math.hypot(fx - tx, fy - ty))


def draw_pma_labels(canvas: Canvas, style: Style, anchors: Anchors, pressures: Sequence[float],
                    forces: Sequence[float], contractions: Sequence[float], top: float, bottom: float) -> None:
    """Each PMA's numbers (`pressures` bar, `forces` N, `contractions` m) beside it, between
    heights `top` and `bottom` px; a PMA off the frame or off that band gets none."""
    fx, fy = anchors.get("flexor", (float("nan"), float("nan")))
    ex, ey = anchors.get("extensor", (float("nan"), float("nan")))
    if not all(math.isfinite(v) for v in (fx, fy, ex, ey)):
        return
    u = np.array([fx - ex, fy - ey])
    norm = float(np.hypot(*u))
    u = u / norm if norm > 1e-6 else np.array([-1.0, 0.0])
    for name, k, x, y, direction in (("flexor", 0, fx, fy, u), ("extensor", 1, ex, ey, -u)):
        if not (0 <= x <= style.width and top <= y <= bottom):
            continue
        pct = float(contraction_m_to_percent(contractions[k]))
        rows = [name, f"{pressures[k]:.1f} bar", forces_text(forces[k]), f"{pct:.0f} % shorter"]
        widths = [canvas.draw.textlength(row, font=style.font_small) for row in rows]
        tw, lh = max(widths), int(round(style.small * 1.25))
        th = lh * len(rows)
        tx, ty, moved = place(style, (x, y), direction, tw, th, top, bottom)
        if moved > th / 3:  # pushed back over the leg by the frame's edge: go sideways instead
            sideways = np.array([math.copysign(1.0, direction[0]), 0.0])
            tx, ty, _ = place(style, (x, y), sideways, tw, th, top, bottom)
        for row, width in zip(rows, widths):
            indent = tw - width if direction[0] < 0 else 0.0  # right-aligned on the left side
            canvas.text((tx + indent, ty), row, style.font_small, OVERLAY_PINK, stroke=1)
            ty += lh
