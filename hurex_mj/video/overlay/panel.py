"""The text panel (top left): labels, clock, knee angles, tracking error, PMA pressures and tensions."""

from __future__ import annotations

import math
from typing import Mapping, Sequence

from hurex_mj.video.look import OVERLAY_PINK, OVERLAY_WHITE
from hurex_mj.video.overlay.fonts import RGB, Canvas, Style

Line = tuple[str, RGB]


def error_colour(error_deg: float) -> RGB:
    """Green under 2 deg of tracking error, amber under 5 deg, red beyond."""
    e = abs(error_deg)
    return (120, 230, 120) if e < 2.0 else (255, 200, 60) if e < 5.0 else (255, 90, 80)


def forces_text(force: float) -> str:
    """A cable tension, N, never negative (a slack cable pulls nothing)."""
    return f"{max(float(force), 0.0) + 0.0:.0f} N"  # + 0.0: no "-0 N"


def line_height(style: Style) -> int:
    """Distance between the panel's lines, px."""
    return int(style.px * 1.25)


def text_lines(style: Style, labels: Mapping[str, str], duration: float | None, t: float, knee: float, ref: float,
               error: float, pressures: Sequence[float], forces: Sequence[float]) -> list[Line]:
    """The panel's lines: time `t` s, angles `knee`, `ref` and `error` rad, `pressures`
    bar and `forces` N (flexor, extensor); shorter when the style is compact."""
    e_deg = round(math.degrees(error), 2) + 0.0  # + 0.0: no "-0.00"
    if style.compact:
        title = "  ".join(str(v) for v in labels.values())
        lines = [(title, OVERLAY_WHITE)] if title else []
        lines += [(f"t {t:.2f} s", OVERLAY_WHITE),
                  (f"ref {math.degrees(ref):.1f}\u00b0 knee {math.degrees(knee):.1f}\u00b0", OVERLAY_WHITE),
                  (f"error {e_deg:+.2f}\u00b0", error_colour(e_deg)),
                  (f"{pressures[0]:.1f} / {pressures[1]:.1f} bar", OVERLAY_PINK)]
        return lines
    title = "   ".join(f"{k}: {v}" for k, v in labels.items())
    clock = f"t = {t:6.2f} s" + (f"  of {duration:.1f} s" if duration else "")
    lines = [(title, OVERLAY_WHITE)] if title else []
    lines += [(clock, OVERLAY_WHITE),
              (f"knee: reference {math.degrees(ref):6.1f}\u00b0   actual {math.degrees(knee):6.1f}\u00b0",
               OVERLAY_WHITE),
              (f"tracking error (knee - ref) {e_deg:+6.2f}\u00b0", error_colour(e_deg)),
              (f"flexor {pressures[0]:4.2f} bar {forces_text(forces[0]):>6}   "
               f"extensor {pressures[1]:4.2f} bar {forces_text(forces[1]):>6}", OVERLAY_PINK)]
    return lines


def panel_box(style: Style, lines: Sequence[Line]) -> tuple[float, float, float, float]:
    """The panel's box, px, wide enough for the longest line (at most the frame's width)."""
    from PIL import Image, ImageDraw

    pad = style.pad
    measure = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    text_w = max(measure.textlength(text, font=style.font) for text, _ in lines)
    return (pad, pad, min(style.width - pad, 3 * pad + text_w), 2 * pad + len(lines) * line_height(style))


def draw_panel(canvas: Canvas, style: Style, lines: Sequence[Line]) -> None:
    """Write `lines` in the panel (its box shaded beforehand)."""
    pad, lh = style.pad, line_height(style)
    y = pad + pad // 2
    for text, colour in lines:
        canvas.text((2 * pad, y), text, style.font, colour)
        y += lh
