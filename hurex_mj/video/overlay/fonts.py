"""The overlay's drawing primitives: fonts and sizes for a frame size, cached text sprites, shaded boxes."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

RGB = tuple[int, int, int]
#: A box on the frame, px: (left, top, right, bottom).
Box = Sequence[float]
#: Outline drawn round stroked text (8-bit RGB).
STROKE_RGB = (20, 20, 20)


def load_font(px: int) -> Any:
    """Pillow's default font at `px` pixels (its fixed bitmap font where it cannot scale)."""
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=px)
    except TypeError:  # Pillow < 10.1 or no FreeType: fixed bitmap font
        return ImageFont.load_default()


@dataclass(frozen=True)
class Style:
    """Sizes (px) and fonts of the overlay for one frame size: `px` the text height,
    `small` the small text's, `pad` the margin; `compact` under 400 px wide (shorter
    text, no chart, no PMA labels)."""

    width: int
    height: int
    px: int
    small: int
    pad: int
    compact: bool
    font: Any
    font_small: Any

    @classmethod
    def for_size(cls, size: tuple[int, int]) -> "Style":
        width, height = size
        px = max(9, int(round(height / 30)))
        small = max(8, int(round(px * 0.8)))
        return cls(width, height, px, small, max(3, px // 3), width < 400, load_font(px), load_font(small))


class SpriteCache:
    """Rendered strings by (text, font, colour, stroke): text rendering is most of the
    overlay's cost, and labels repeat from frame to frame."""

    #: Strings kept before the cache is emptied (a long run's clock never repeats).
    LIMIT = 4096

    def __init__(self) -> None:
        self._sprites: dict = {}

    def stamp(self, image: Any, xy: Sequence[float], text: str, font: Any, fill: RGB, stroke: int = 0) -> None:
        """Paste `text` onto the Pillow `image` at `xy`, as ImageDraw.text would draw it."""
        from PIL import Image, ImageDraw

        key = (text, id(font), fill, stroke)
        sprite = self._sprites.get(key)
        if sprite is None:
            if len(self._sprites) > self.LIMIT:
                self._sprites.clear()
            left, top, right, bottom = font.getbbox(text, stroke_width=stroke)
            rendered = Image.new("RGBA", (max(1, int(right - left)), max(1, int(bottom - top))), (0, 0, 0, 0))
            ImageDraw.Draw(rendered).text((-left, -top), text, font=font, fill=fill, stroke_width=stroke,
                                          stroke_fill=STROKE_RGB)
            sprite = (rendered, int(left), int(top))
            self._sprites[key] = sprite
        rendered, left, top = sprite
        image.paste(rendered, (int(round(xy[0])) + left, int(round(xy[1])) + top), rendered)


class Canvas:
    """The frame being drawn on: a Pillow image, its ImageDraw (`draw`, for lines, boxes
    and text widths) and :meth:`text` from the overlay's sprite cache."""

    def __init__(self, image: Any, sprites: SpriteCache) -> None:
        from PIL import ImageDraw

        self.image = image
        self.draw = ImageDraw.Draw(image)
        self._sprites = sprites

    def text(self, xy: Sequence[float], text: str, font: Any, fill: RGB, stroke: int = 0) -> None:
        self._sprites.stamp(self.image, xy, text, font, fill, stroke)


def shade(frame: np.ndarray, box: Box, factor: float = 0.35) -> None:
    """Darken `box` of `frame` (height, width, 3) uint8 in place to `factor` of its brightness."""
    x0, y0, x1, y1 = (max(0, int(round(v))) for v in box)
    region = frame[y0:y1, x0:x1]
    region[:] = (region * factor).astype(np.uint8)
