"""Layer 6, video: offscreen videos of closed-loop runs (geometry, scene, overlay, writers, options, recorder, bench).

| module | its job |
|---|---|
| :mod:`~hurex_mj.video.look` | colours, radii, bulge; a PMA's drawn length, radius and colour |
| :mod:`~hurex_mj.video.geometry` | the device geometry resolved once; world poses of PMAs, cables, ghost |
| :mod:`~hurex_mj.video.scene` | cameras, the renderer and its qualities, decorations, projection |
| :mod:`~hurex_mj.video.overlay` | the 2D overlay: text panel, chart, legend, PMA labels |
| :mod:`~hurex_mj.video.writer` | MP4, GIF and WebP writers, the GIF fallback |
| :mod:`~hurex_mj.video.options` | fps, size, camera, quality, format: declared once and checked |
| :mod:`~hurex_mj.video.recorder` | frames of a twin, gated by simulated time, as the runner's observer |
| :mod:`~hurex_mj.video.render_speed` | rendering speed |

The ``hurex-mj video`` command is :mod:`hurex_mj.cli.video`.
"""

from hurex_mj.video.geometry import cable_anchor_angle, cable_path, ghost_pose, pma_segment, tangent_angle
from hurex_mj.video.look import pma_length, pma_radius, pressure_rgba
from hurex_mj.video.options import DEFAULT_SIZE, MAX_FPS, check_options, parse_size
from hurex_mj.video.recorder import (
                                     FrameRenderer,
                                     VideoInfo,
                                     VideoRecorder,
                                     frames_due,
                                     record_run,
                                     record_scenario,
                                     reference_curve,
)
from hurex_mj.video.render_speed import benchmark_render, benchmark_text
from hurex_mj.video.scene import (
                                     QUALITIES,
                                     VIRTUAL_CAMERAS,
                                     add_decorations,
                                     camera_names,
                                     gl_available,
                                     make_camera,
                                     project,
)
from hurex_mj.video.writer import video_format

__all__ = ["DEFAULT_SIZE", "MAX_FPS", "QUALITIES", "VideoRecorder", "FrameRenderer", "VideoInfo", "record_run",
           "record_scenario", "benchmark_render", "benchmark_text", "pma_length", "pma_radius", "pressure_rgba", "tangent_angle", "cable_anchor_angle",
           "project", "frames_due", "gl_available", "camera_names", "make_camera", "VIRTUAL_CAMERAS", "parse_size",
           "video_format", "check_options", "add_decorations", "pma_segment", "cable_path", "ghost_pose",
           "reference_curve"]
