"""The legend (bottom left): the PMA pressure colour scale, 0 to 6 bar, and what the green ghost shank means."""

from __future__ import annotations

from hurex_mj.video.look import OVERLAY_GREEN, OVERLAY_WHITE, PMA_MAX_PRESSURE_BAR, pressure_rgba
from hurex_mj.video.overlay.fonts import Box, Canvas, Style

#: Colour steps of the pressure scale.
SCALE_STEPS = 24


def legend_box(style: Style) -> tuple[float, float, float, float]:
    """The legend's box in the bottom left corner, px (one row when compact, two else)."""
    pad = style.pad
    rows = 1 if style.compact else 2
    legend_h = rows * (style.small + pad) + 2 * pad
    return (pad, style.height - pad - legend_h, min(style.width - pad, pad + int(style.small * 17)),
            style.height - pad)


def draw_legend(canvas: Canvas, style: Style, box: Box) -> None:
    """Draw the legend in `box` (shaded beforehand)."""
    draw = canvas.draw
    x0, y0, x1, _ = box
    pad, small, font = style.pad, style.small, style.font_small
    x, y = x0 + pad, y0 + pad
    label = "PMA" if style.compact else "PMA pressure"
    canvas.text((x, y), label, font, OVERLAY_WHITE)
    bx = x + draw.textlength(label, font=font) + pad
    end_text = f"{PMA_MAX_PRESSURE_BAR:g} bar"
    bar_w = max(10.0, x1 - pad - bx - draw.textlength("0 " + end_text, font=font) - 2 * pad)
    canvas.text((bx, y), "0", font, OVERLAY_WHITE)
    bx += draw.textlength("0 ", font=font)
    for k in range(SCALE_STEPS):
        r, g, b, _ = pressure_rgba(PMA_MAX_PRESSURE_BAR * (k + 0.5) / SCALE_STEPS)
        xa = bx + bar_w * k / SCALE_STEPS
        draw.rectangle((xa, y + 1, xa + bar_w / SCALE_STEPS + 1, y + small),
                       fill=(int(255 * r), int(255 * g), int(255 * b)))
    canvas.text((bx + bar_w + pad, y), end_text, font, OVERLAY_WHITE)
    if not style.compact:
        y += small + pad
        draw.rectangle((x, y + 1, x + small * 1.6, y + small), fill=OVERLAY_GREEN)
        canvas.text((x + small * 2.2, y), "ghost shank = reference angle", font, OVERLAY_GREEN)
