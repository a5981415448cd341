"""The knee-angle chart (top right): knee (white) and reference (green, drawn ahead), deg against s, a cursor."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from hurex_mj.video.look import OVERLAY_DARK_GREEN, OVERLAY_GREEN, OVERLAY_GREY, OVERLAY_WHITE
from hurex_mj.video.overlay.fonts import Box, Canvas, Style
from hurex_mj.video.overlay.panel import line_height

#: Time axis without a known duration: the last WINDOW_S s, s.
WINDOW_S = 10.0
#: Smallest span of the angle axis, deg.
MIN_SPAN_DEG = 2.0


def chart_box(style: Style, panel: Box) -> tuple[float, float, float, float] | None:
    """The chart's box right of the text panel, px, or None where there is no room for it
    (compact styles, or the panel leaves under 28 % of the width)."""
    pad = style.pad
    if style.compact or not style.width - panel[2] - 2 * pad > 0.28 * style.width:
        return None
    return (panel[2] + pad, pad, style.width - pad, max(panel[3], pad + 6 * line_height(style)))


def draw_chart(canvas: Canvas, style: Style, box: Box, t: float, history: Sequence[tuple[float, float, float]],
               duration: float | None, curve: tuple[np.ndarray, np.ndarray] | None) -> None:
    """Draw the chart in `box` at time `t` s: `history` the (t s, reference deg, knee deg)
    shown so far, `curve` the whole reference (times s, angles deg), `duration` s the time
    axis (None: a window of the last WINDOW_S s)."""
    draw = canvas.draw
    x0, y0, x1, y1 = box
    pad, small, font = style.pad, style.small, style.font_small
    canvas.text((x0 + pad, y0 + pad // 2), "knee angle, deg", font, OVERLAY_WHITE)
    # legend: a line sample and a name for each curve, right-aligned
    x = x1 - pad
    for name, colour in (("reference", OVERLAY_GREEN), ("knee", OVERLAY_WHITE)):
        x -= draw.textlength(name, font=font)
        canvas.text((x, y0 + pad // 2), name, font, colour)
        x -= small * 1.6
        ym = y0 + pad // 2 + small * 0.6
        draw.line([(x, ym), (x + small * 1.2, ym)], fill=colour, width=2)
        x -= small
    label_w = draw.textlength("-000", font=font) + pad
    px0, px1 = x0 + pad + label_w, x1 - 2 * pad
    py0, py1 = y0 + small + 2 * pad, y1 - small - 2 * pad
    if px1 - px0 < 20 or py1 - py0 < 10:
        return
    hist = np.array(history)
    t_end = duration if duration else max(WINDOW_S, t)
    t_start = 0.0 if duration else max(0.0, t - WINDOW_S)
    values = [hist[:, 1], hist[:, 2]] + ([curve[1]] if curve is not None else [])
    lo = min(float(np.min(v)) for v in values)
    hi = max(float(np.max(v)) for v in values)
    if hi - lo < MIN_SPAN_DEG:
        mid = 0.5 * (hi + lo)
        lo, hi = mid - 0.5 * MIN_SPAN_DEG, mid + 0.5 * MIN_SPAN_DEG
    margin = 0.08 * (hi - lo)
    lo, hi = lo - margin, hi + margin

    def xy(ts, vs):
        xs = px0 + (np.asarray(ts, float) - t_start) / max(t_end - t_start, 1e-9) * (px1 - px0)
        ys = py1 - (np.asarray(vs, float) - lo) / (hi - lo) * (py1 - py0)
        return list(zip(xs.tolist(), ys.tolist()))

    draw.rectangle((px0, py0, px1, py1), outline=(110, 110, 110))
    for value in (lo + margin, hi - margin):
        y = xy([t_start], [value])[0][1]
        text = f"{round(value) + 0.0:.0f}"
        canvas.text((px0 - pad - draw.textlength(text, font=font), y - small / 2), text, font, OVERLAY_GREY)
    canvas.text((px0, py1 + pad // 2), f"{t_start:.0f} s", font, OVERLAY_GREY)
    end_text = f"{t_end:.0f} s"
    canvas.text((px1 - draw.textlength(end_text, font=font), py1 + pad // 2), end_text, font, OVERLAY_GREY)
    if curve is not None:
        ct, ca = curve
        keep = (ct >= t_start) & (ct <= t_end)
        if keep.sum() > 1:
            draw.line(xy(ct[keep], ca[keep]), fill=OVERLAY_DARK_GREEN, width=1)
    recent = hist[hist[:, 0] >= t_start]
    if len(recent) > 1:
        draw.line(xy(recent[:, 0], recent[:, 1]), fill=OVERLAY_GREEN, width=2)
        draw.line(xy(recent[:, 0], recent[:, 2]), fill=OVERLAY_WHITE, width=2)
    cursor = xy([t], [lo])[0][0]
    draw.line([(cursor, py0), (cursor, py1)], fill=(150, 150, 150), width=1)
