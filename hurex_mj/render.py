"""Offscreen rendering of the twin (MUJOCO_GL=egl works headless on CPU-only machines)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from hurex_mj.twin import KneeTwin


def render_frame(twin: KneeTwin, camera: str = "side", size: tuple[int, int] = (640, 480)) -> np.ndarray:
    """RGB image (height, width, 3) uint8 of the twin's current state from a named camera.

    `size` is (width, height) in pixels, bounded by the scene's offscreen buffer (1280x720).
    """
    width, height = size
    limit = (twin.model.vis.global_.offwidth, twin.model.vis.global_.offheight)
    if not (0 < width <= limit[0] and 0 < height <= limit[1]):
        raise ValueError(f"size = {width}x{height} is outside the allowed range 1x1 to {limit[0]}x{limit[1]} px")
    if mujoco.mj_name2id(twin.model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
        names = [twin.model.camera(i).name for i in range(twin.model.ncam)]
        raise ValueError(f"camera = {camera!r} is not one of {names}")
    with mujoco.Renderer(twin.model, height=height, width=width) as renderer:
        renderer.update_scene(twin.data, camera=camera)
        return renderer.render().copy()


def save_png(image: np.ndarray, path: Path | str) -> Path:
    """Write an RGB uint8 image to PNG (matplotlib, no extra dependency)."""
    import matplotlib.image

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    matplotlib.image.imsave(path, image)
    return path
