"""The 2D overlay burnt into each frame with Pillow: Overlay lays out and draws its panel, chart, legend, labels.

| part | where | module |
|---|---|---|
| text panel | top left | :mod:`hurex_mj.video.overlay.panel` |
| knee-angle chart | top right, where there is room | :mod:`hurex_mj.video.overlay.chart` |
| legend | bottom left, below the panel | :mod:`hurex_mj.video.overlay.legend` |
| PMA labels | beside each PMA, between the boxes | :mod:`hurex_mj.video.overlay.labels` |

Frames under 400 px wide get the compact style: shorter text, no chart, no PMA labels.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from hurex_mj.video.overlay.chart import chart_box, draw_chart
from hurex_mj.video.overlay.fonts import Canvas, SpriteCache, Style, shade
from hurex_mj.video.overlay.labels import Anchors, draw_pma_labels, label_anchors
from hurex_mj.video.overlay.legend import draw_legend, legend_box
from hurex_mj.video.overlay.panel import draw_panel, panel_box, text_lines


class Overlay:
    """Text panel (top left), knee-angle chart (top right), legend (bottom left) and the
    PMA labels beside the PMAs, for frames of `size` (width, height) px.

    `labels` go in the title line; `duration` (s) fixes the chart's time axis;
    `reference_curve` ``(times, angles)`` (s, rad) draws the whole reference ahead.
    """

    def __init__(self, size: tuple[int, int], labels: Mapping[str, str], duration: float | None,
                 reference_curve: tuple[Sequence[float], Sequence[float]] | None) -> None:
        self.style = Style.for_size(size)
        self.labels = labels
        #: A line about the supervisor's events (None: none yet), set by the recorder.
        self.alert: str | None = None
        self.duration = duration
        #: (t s, reference deg, knee deg) of every frame drawn, for the chart.
        self.history: list[tuple[float, float, float]] = []
        self._sprites = SpriteCache()
        self.curve = None
        if reference_curve is not None:
            t, a = (np.asarray(v, float) for v in reference_curve)
            if t.size:
                self.curve = (t, np.degrees(a))

    def draw(self, frame: np.ndarray, t: float, knee: float, ref: float, error: float, pressures: Sequence[float],
             forces: Sequence[float], contractions: Sequence[float], anchors: Anchors) -> np.ndarray:
        """A copy of `frame` with the overlay at time `t` s: angles `knee`, `ref`, `error`
        rad, `pressures` bar, `forces` N, `contractions` m (flexor, extensor), `anchors`
        the PMAs' pixel positions (:func:`label_anchors`)."""
        from PIL import Image

        style = self.style
        frame = np.array(frame, copy=True)
        self.history.append((t, math.degrees(ref), math.degrees(knee)))
        lines = text_lines(style, self.labels, self.duration, t, knee, ref, error, pressures, forces)
        if self.alert:  # the supervisor's latest event, in red
            lines = [*lines, (self.alert, ALERT_RED)]
        panel = panel_box(style, lines)
        boxes = [panel]
        chart = chart_box(style, panel)
        if chart is not None:
            boxes.append(chart)
        legend = legend_box(style)
        if legend[1] > panel[3] + style.pad:
            boxes.append(legend)
        else:
            legend = None
        for box in boxes:
            shade(frame, box)
        image = Image.fromarray(frame)
        canvas = Canvas(image, self._sprites)
        draw_panel(canvas, style, lines)
        if chart is not None:
            draw_chart(canvas, style, chart, t, self.history, self.duration, self.curve)
        if legend is not None:
            draw_legend(canvas, style, legend)
        if not style.compact:
            # boxes[:2]: the panel and the chart; without a chart the panel and the legend, so
            # top > bottom and no PMA label is drawn
            top = max(b[3] for b in boxes[:2]) + style.small
            bottom = (legend[1] if legend is not None else style.height) - style.small
            draw_pma_labels(canvas, style, anchors, pressures, forces, contractions, top, bottom)
        return np.asarray(image)


#: Colour of the supervisor's alert line (RGB).
ALERT_RED = (255, 80, 80)

__all__ = ["Overlay", "label_anchors", "ALERT_RED"]
