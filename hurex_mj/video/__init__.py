"""Layer 6, video: offscreen videos of runs (geometry, scene decorations, overlay, writers, recorder, bench)."""

from hurex_mj.video.legacy import *  # noqa: F401,F403  TEMPORARY
from hurex_mj.video.legacy import _Overlay, _Geometry  # noqa: F401
