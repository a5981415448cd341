"""Rendering speed: frames per wall second, model alone and whole frame, per scene quality (`--benchmark`)."""

from __future__ import annotations

import time as wallclock
from typing import Mapping, Sequence

from hurex_mj.plant.twin import KneeTwin
from hurex_mj.video.options import DEFAULT_CAMERA, DEFAULT_FPS, DEFAULT_SIZE, check_options
from hurex_mj.video.recorder import FrameRenderer
from hurex_mj.video.scene import QUALITIES, make_camera, make_renderer


def benchmark_render(twin: KneeTwin | None = None, *, size: tuple[int, int] = DEFAULT_SIZE,
                     camera: str = DEFAULT_CAMERA, frames: int = 60,
                     qualities: Sequence[str] = QUALITIES) -> dict[str, dict[str, float]]:
    """Rendering speed, frames per wall second, for each scene quality.

    For each quality: ``render`` (update_scene + mjr_render + read-back, the model alone),
    ``frame`` (the whole frame: live PMAs, cables, ghost and the Pillow overlay). The twin
    (default: a nominal KneeTwin) is posed at 0.5 rad with a reference of 0.4 rad.
    """
    if twin is None:
        twin = KneeTwin()
        twin.reset(knee=0.5, pressures_bar=(3.0, 1.0))
    results: dict[str, dict[str, float]] = {}
    for quality in qualities:
        check_options(twin.model, DEFAULT_FPS, tuple(size), camera, "webp", quality)  # any rate, any size
        renderer = make_renderer(twin.model, tuple(size), quality)
        try:
            view = make_camera(twin.model, camera)
            renderer.update_scene(twin.data, camera=view)
            renderer.render()
            tic = wallclock.perf_counter()
            for _ in range(frames):
                renderer.update_scene(twin.data, camera=view)
                renderer.render()
            plain = frames / (wallclock.perf_counter() - tic)
        finally:
            renderer.close()
        with FrameRenderer(twin.model, camera=camera, size=size, quality=quality,
                           labels={"scenario": "benchmark", "controller": "none"}, duration=10.0) as maker:
            maker.render(twin, 0.4, elapsed=0.0)
            tic = wallclock.perf_counter()
            for k in range(frames):
                maker.render(twin, 0.4, elapsed=k / 30.0)  # the clock of a 30 fps video
            full = frames / (wallclock.perf_counter() - tic)
        results[quality] = {"render": plain, "frame": full}
    return results


def benchmark_text(results: Mapping[str, Mapping[str, float]], size: tuple[int, int] = DEFAULT_SIZE) -> str:
    """Markdown table of :func:`benchmark_render` results."""
    rows = [f"| scene quality ({size[0]}x{size[1]}) | model only, frames/s "
            "| full frame (decorations + overlay), frames/s |",
            "|---|---|---|"]
    described = {"fast": "fast: no shadows, no reflections, no MSAA", "high": "high: the scene's settings (shadows, "
                 "reflections, 4x MSAA)"}
    for quality, r in results.items():
        rows.append(f"| {described.get(quality, quality)} | {r['render']:.0f} | {r['frame']:.0f} |")
    return "\n".join(rows)
