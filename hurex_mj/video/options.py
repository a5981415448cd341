"""The video options (fps, size, camera, quality, format), declared once, and check_options, the one checker.

| option | default | allowed |
|---|---|---|
| fps | 30 frames/s | [1, 120]; for GIF [1, 50] |
| size | 640x480 px | WIDTHxHEIGHT from 16x16 up to the scene's offscreen buffer (1280x720 for the HuREx scene); even for MP4 |
| camera | side | the model's named cameras and :data:`hurex_mj.video.scene.VIRTUAL_CAMERAS` |
| quality | fast | fast, high (:data:`hurex_mj.video.scene.QUALITIES`) |
| format | the file extension | mp4, gif, webp |

A bad value raises :class:`hurex_mj.core.fields.FieldError` (a ValueError) naming the
option, the value and the allowed range.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import mujoco

from hurex_mj.core.fields import Choice, Field, FieldError, Spec, check
from hurex_mj.video.scene import QUALITIES, camera_names

#: Allowed frame rates, frames per second: (0, MAX_FPS]; GIF delays are in 10 ms units
#: and browsers slow down delays under 20 ms, so GIF is limited to MAX_GIF_FPS.
MAX_FPS = 120.0
MAX_GIF_FPS = 50.0
#: Smallest width and height, px.
MIN_SIDE_PX = 16
#: Video formats, by file extension.
FORMATS = ("mp4", "gif", "webp")

DEFAULT_FPS = 30.0
DEFAULT_SIZE = (640, 480)
DEFAULT_CAMERA = "side"
DEFAULT_QUALITY = "fast"

#: At least one frame a second: a slower video shows no motion (0.001 fps would render one frame in 1000 s).
MIN_FPS = 1.0
FPS = Field("frames/s", MIN_FPS, MAX_FPS, source="frames per second of the video; at least one, or it shows no motion")
GIF_FPS = Field("frames/s", MIN_FPS, MAX_GIF_FPS,
                source="GIF delays are in 10 ms steps and browsers slow down delays under 20 ms")
#: Width or height; the upper bound is the model's offscreen buffer (vis.global offwidth / offheight).
SIDE = Field("px", MIN_SIDE_PX, integer=True, source="the scene's offscreen buffer bounds it from above")
QUALITY = Choice(QUALITIES, source="fast: no shadows, reflections or MSAA; high: the scene's settings")
FORMAT = Choice(FORMATS, source="the output file's extension")


def parse_size(text: str) -> tuple[int, int]:
    """'640x480' -> (640, 480)."""
    parts = str(text).lower().replace("*", "x").split("x")
    try:
        width, height = (int(p) for p in parts)
    except ValueError:
        raise FieldError("size", text, "WIDTHxHEIGHT",
                         f"size = {text!r} must be WIDTHxHEIGHT in pixels, e.g. 640x480") from None
    return width, height


def max_size(model: mujoco.MjModel) -> tuple[int, int]:
    """The largest (width, height) px the model's offscreen buffer renders."""
    return int(model.vis.global_.offwidth), int(model.vis.global_.offheight)


def _check(name: str, value: Any, spec: Spec, message: str) -> Any:
    """:func:`check`, a failure worded as `message`: the video's messages predate
    core.fields, and users and tests match them."""
    try:
        return check(name, value, spec)
    except FieldError as exc:
        raise FieldError(name, value, exc.allowed, message) from None


def check_options(model: mujoco.MjModel, fps: float, size: tuple[int, int], camera: str, fmt: str,
                  quality: str = DEFAULT_QUALITY) -> None:
    """Raise FieldError (a ValueError) naming the option, its value and the allowed range."""
    check("format", fmt, FORMAT)
    _check("fps", fps, FPS, f"fps = {fps!r} is outside the allowed range {FPS.range_text()}")
    if fmt == "gif":
        _check("fps", fps, GIF_FPS, f"fps = {fps!r} is outside the allowed range for GIF {GIF_FPS.range_text()} "
                                    "(GIF delays are in 10 ms steps); use .mp4 or .webp for higher rates")
    try:
        width, height = (int(v) for v in size)
        if (width, height) != tuple(size):
            raise ValueError
    except (TypeError, ValueError):
        raise FieldError("size", size, "(width, height)",
                         f"size = {size!r} must be (width, height) in whole pixels") from None
    limit = max_size(model)
    allowed = f"{MIN_SIDE_PX}x{MIN_SIDE_PX} to {limit[0]}x{limit[1]} px"
    message = f"size = {width}x{height} is outside the allowed range {allowed} (the scene's offscreen buffer)"
    _check("size", width, dataclasses.replace(SIDE, high=limit[0]), message)
    _check("size", height, dataclasses.replace(SIDE, high=limit[1]), message)
    if fmt == "mp4" and (width % 2 or height % 2):
        raise FieldError("size", (width, height), "even width and height",
                         f"size = {width}x{height}: MP4 (H.264, yuv420p) needs an even width and height")
    names = camera_names(model)
    _check("camera", camera, Choice(tuple(names)), f"camera = {camera!r} is not one of {names}")
    _check("quality", quality, QUALITY, f"quality = {quality!r} is not one of {list(QUALITIES)}")
