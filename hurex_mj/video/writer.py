"""Writing frames to a file: the format a path asks for, the MP4 and GIF / WebP writers, the GIF fallback.

Formats by file extension: ``.mp4`` (H.264, yuv420p, through the ffmpeg executable
bundled with ``imageio-ffmpeg``; even width and height), ``.gif`` and ``.webp`` (Pillow).
When MP4 is asked for but no ffmpeg can be found the recorder falls back to GIF beside
the requested path and says so (``VideoInfo.fallback``). GIF and WebP keep the frames in
memory until closing (about ``w * h`` bytes a frame for GIF, ``3 w h`` for WebP): use
them for short clips. Both merge identical consecutive frames (adding their delays), so a
reader may count fewer frames than were written when nothing moved; the overlay's clock
changes every frame.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Protocol

import numpy as np

from hurex_mj.core.fields import InputError
from hurex_mj.video.options import FORMATS, MAX_GIF_FPS


class FrameWriter(Protocol):
    """What the recorder hands frames to: (height, width, 3) uint8 frames, then close()."""

    def write(self, frame: np.ndarray) -> None: ...

    def close(self) -> None: ...


def video_format(path: Path | str) -> str:
    """The format a file extension asks for ('mp4', 'gif', 'webp'); ValueError otherwise."""
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in FORMATS:
        raise InputError(f"out = {str(path)!r}: unsupported video extension {Path(path).suffix!r}; "
                         f"allowed: {', '.join('.' + f for f in FORMATS)}")
    return suffix


class Mp4Writer:
    """H.264 MP4 through imageio-ffmpeg's ffmpeg, frames streamed as they come."""

    def __init__(self, path: Path, size: tuple[int, int], fps: float) -> None:
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()  # raises RuntimeError when there is none
        self._gen = imageio_ffmpeg.write_frames(
            str(path), size, fps=fps, codec="libx264", pix_fmt_out="yuv420p", quality=None,
            macro_block_size=2, ffmpeg_log_level="error",
            output_params=["-crf", "20", "-preset", "veryfast", "-movflags", "+faststart"])
        self._gen.send(None)

    def write(self, frame: np.ndarray) -> None:
        self._gen.send(np.ascontiguousarray(frame))

    def close(self) -> None:
        self._gen.close()


class PillowWriter:
    """GIF / WebP through Pillow: frames are kept (GIF as palette images) until close."""

    def __init__(self, path: Path, fmt: str, fps: float) -> None:
        from PIL import Image  # noqa: F401 - fail now, not at close

        self._path, self._fmt, self._fps = path, fmt, fps
        self._frames: list = []

    def write(self, frame: np.ndarray) -> None:
        from PIL import Image

        image = Image.fromarray(frame)
        if self._fmt == "gif":
            image = image.quantize(colors=255, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
        self._frames.append(image)

    def close(self) -> None:
        if not self._frames:
            return
        n = len(self._frames)
        if self._fmt == "gif":
            # Delays in 10 ms units; accumulate so the total length stays n / fps.
            marks = [round(k * 100.0 / self._fps) * 10 for k in range(n + 1)]
            durations = [max(10, b - a) for a, b in zip(marks, marks[1:])]
            self._frames[0].save(self._path, save_all=True, append_images=self._frames[1:], duration=durations,
                                 loop=0, optimize=False, disposal=1)
        else:
            marks = [round(k * 1000.0 / self._fps) for k in range(n + 1)]
            durations = [max(1, b - a) for a, b in zip(marks, marks[1:])]
            self._frames[0].save(self._path, save_all=True, append_images=self._frames[1:], duration=durations,
                                 loop=0, quality=80, method=0, minimize_size=False, allow_mixed=False)
        self._frames = []


def open_writer(path: Path, fmt: str, size: tuple[int, int], fps: float,
                fallback: bool) -> tuple[FrameWriter, Path, str, str | None]:
    """(writer, path, format, fallback reason). MP4 without ffmpeg: GIF beside `path` at
    most MAX_GIF_FPS, with a RuntimeWarning, when `fallback`; else the error."""
    if fmt == "mp4":
        try:
            return Mp4Writer(path, size, fps), path, fmt, None
        except (ImportError, RuntimeError, OSError) as exc:
            if not fallback:
                raise
            gif = path.with_suffix(".gif")
            reason = f"MP4 needs ffmpeg (imageio-ffmpeg): {type(exc).__name__}: {exc}; wrote GIF {gif} instead"
            warnings.warn(reason, RuntimeWarning, stacklevel=3)  # at the caller of VideoRecorder(...)
            return PillowWriter(gif, "gif", min(fps, MAX_GIF_FPS)), gif, "gif", reason
    return PillowWriter(path, fmt, fps), path, fmt, None
