"""Offscreen videos of closed-loop runs: ``hurex-mj video SCENARIO``.

A :class:`FrameRenderer` owns a ``mujoco.Renderer`` for one twin and makes frames; a
:class:`VideoRecorder` gates them by simulated time and writes the file;
:func:`record_run` runs the closed loop (as :func:`hurex_mj.sim.runner.run` does) and records
it; :func:`record_scenario` does so for a scenario and controller by name; :func:`main` is
the ``hurex-mj video`` subcommand. Rendering is headless:
``MUJOCO_GL=egl`` works on CPU-only machines (Mesa llvmpipe).

What a frame shows (a viewer should understand the run without the plots):

| element | look |
|---|---|
| leg and device | the model's own geoms (thigh, shank, foot, frame, pulley) |
| PMAs (flexor behind the thigh, extensor in front) | cylinders hanging from their thigh mount: length ``0.3 m - contraction``, radius bulging up to 1.5x at 25 % contraction, colour pale (0 bar) to saturated red (6 bar) |
| cables | thin dark capsules from each PMA's lower end to its tangent point on the pulley rim, wrapped over the rim to an anchor (dot) that turns with the shank |
| reference | a translucent green ghost shank and foot at the reference knee angle |
| text | scenario, controller, time, reference / actual knee angle, tracking error (knee - reference, deg, coloured by size), per PMA pressure and cable tension |
| chart | knee angle (white) against the reference (green, drawn ahead for the whole run) |
| legend | the pressure colour scale and the ghost |

Frames are gated by simulated time, not by physics steps: frame ``k`` shows the first
state at or after ``k / fps`` s (a state is offered at every controller tick), so a run of
``T`` s gives ``floor(T * fps) + 1`` frames (the first at t = 0) whatever the physics
timestep. If ``fps`` exceeds the tick rate a frame is repeated to keep the clock right.

Formats by file extension: ``.mp4`` (H.264, yuv420p, through the ffmpeg executable
bundled with ``imageio-ffmpeg``; even width and height), ``.gif`` and ``.webp`` (Pillow).
When MP4 is asked for but no ffmpeg can be found the recorder falls back to GIF beside
the requested path and says so (``VideoInfo.fallback``). GIF and WebP keep the frames in
memory until closing (about ``w * h`` bytes a frame for GIF, ``3 w h`` for WebP): use
them for short clips. Both merge identical consecutive frames (adding their delays), so a
reader may count fewer frames than were written when nothing moved; the overlay's clock
changes every frame.

Cameras: the scene's ``side`` (default), ``three_quarter`` and ``knee_closeup``, and
``device_side`` / ``device_closeup``, the mirrored sagittal views from the device's side
where the pulley and the cable wrap face the camera (see VIRTUAL_CAMERAS).

Headless rendering needs ``MUJOCO_GL=egl`` in the environment before MuJoCo is first
imported (MuJoCo picks its GL backend on import); the ``hurex-mj`` command sets it, the
Makefile exports it, and library users set it themselves.

Scene quality: ``"fast"`` (default) renders without shadows, reflections or multisample
anti-aliasing, about 5x faster than ``"high"`` (the scene's own settings) on llvmpipe;
``hurex-mj video --benchmark`` (:func:`benchmark_render`) measures it.
"""

from __future__ import annotations

import os
import argparse
import math
import sys
import time as wallclock
import warnings
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import mujoco
import numpy as np

from hurex_mj.sim import runner
from hurex_mj.core.units import PMA_REST_LENGTH_M

# ---------------------------------------------------------------------------------------------
# Constants of the look
# ---------------------------------------------------------------------------------------------

#: Pressure shown as fully saturated red, bar gauge (Festo DMSP-40 maximum).
PMA_MAX_PRESSURE_BAR = 6.0
#: Radius growth at maximum contraction, as a fraction of the rest radius (a visual cue:
#: a braided muscle thickens as it shortens).
PMA_BULGE = 0.5
#: PMA colour at 0 bar and at PMA_MAX_PRESSURE_BAR (RGBA, linear interpolation between).
PMA_RGBA_EMPTY = (0.92, 0.86, 0.80, 1.0)
PMA_RGBA_FULL = (0.85, 0.04, 0.04, 1.0)
#: Colour of the PMA end fittings, the cables and their anchors.
FITTING_RGBA = (0.25, 0.25, 0.28, 1.0)
CABLE_RGBA = (0.08, 0.08, 0.08, 1.0)
CABLE_RADIUS_M = 0.0025
#: The reference ghost (translucent green).
GHOST_RGBA = (0.30, 1.00, 0.40, 0.30)
#: Wrapped arc of each cable on the pulley at theta_k = 0 beyond the knee limit, rad (so
#: both cables stay wrapped over the whole range of motion).
CABLE_WRAP_MARGIN_RAD = 0.1
#: Largest arc one cable segment on the pulley spans, rad.
ARC_STEP_RAD = 0.2

#: Allowed frame rates, frames per second: (0, MAX_FPS]; GIF delays are in 10 ms units
#: and browsers slow down delays under 20 ms, so GIF is limited to MAX_GIF_FPS.
MAX_FPS = 120.0
MAX_GIF_FPS = 50.0
#: Tolerance on the frame clock, s (floating-point sums of timesteps).
_CLOCK_TOLERANCE_S = 1e-6
FORMATS = ("mp4", "gif", "webp")
#: Cameras of the video besides the scene's own (side, three_quarter, knee_closeup): the
#: mirrored sagittal views from the device's side of the leg (+y), where the frame, the
#: pulley and the cable wrap face the camera (+x, forward, is then to the left). The gait
#: trainer's post stands between them and the knee, so it is drawn see-through. Free
#: cameras framed like `side` / `knee_closeup` (distance given for a 40 deg fovy, scaled
#: to the model's).
VIRTUAL_CAMERAS: dict[str, dict[str, Any]] = {
    "device_side": {"lookat": (0.0, 0.0, 0.6), "distance_at_fovy40": 2.0, "azimuth": -90.0, "elevation": 0.0,
                    "see_through": ("trainer_post",)},
    "device_closeup": {"lookat": (0.0, 0.0, 0.55), "distance_at_fovy40": 0.8 * math.tan(math.radians(17.5))
                       / math.tan(math.radians(20.0)), "azimuth": -90.0, "elevation": 0.0,
                       "see_through": ("trainer_post",)},
}
#: Opacity of the geoms a camera sees through.
SEE_THROUGH_ALPHA = 0.15
QUALITIES = ("fast", "high")
DEFAULT_SIZE = (640, 480)


# ---------------------------------------------------------------------------------------------
# The decoration maths (pure functions, tested by hand-computed values)
# ---------------------------------------------------------------------------------------------

def pma_length(contraction: float, rest_length: float = PMA_REST_LENGTH_M) -> float:
    """Drawn PMA length, m: rest length minus the contraction (clipped to 0-25 %)."""
    c = min(max(float(contraction), 0.0), 0.25 * rest_length)
    return rest_length - c


def pma_radius(contraction: float, rest_radius: float, rest_length: float = PMA_REST_LENGTH_M) -> float:
    """Drawn PMA radius, m: ``rest_radius`` at 0 %, ``(1 + PMA_BULGE)`` times it at 25 %."""
    c = min(max(float(contraction), 0.0), 0.25 * rest_length)
    return rest_radius * (1.0 + PMA_BULGE * c / (0.25 * rest_length))


def pressure_rgba(pressure_bar: float) -> tuple[float, float, float, float]:
    """PMA colour for a gauge pressure: pale at 0 bar to saturated red at 6 bar (clipped)."""
    s = min(max(float(pressure_bar) / PMA_MAX_PRESSURE_BAR, 0.0), 1.0) if math.isfinite(pressure_bar) else 0.0
    return tuple(a + s * (b - a) for a, b in zip(PMA_RGBA_EMPTY, PMA_RGBA_FULL))  # type: ignore[return-value]


def rot_y(angle: float) -> np.ndarray:
    """Rotation matrix about +y by `angle` rad (the knee and hip hinge axis)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rim_point(psi: float, radius: float) -> np.ndarray:
    """Point of a pulley rim in the thigh's sagittal (x, z) plane relative to its centre:
    psi = 0 at the bottom, +pi/2 in front (+x), -pi/2 behind."""
    return np.array([radius * math.sin(psi), 0.0, -radius * math.cos(psi)])


def tangent_angle(point_xz: Sequence[float], radius: float, side: int) -> float:
    """Rim angle psi (see :func:`rim_point`) where a line from an outside point touches the
    pulley: `side` -1 for the tangent behind (flexor), +1 in front (extensor).

    `point_xz` is the point's (x, z) relative to the pulley centre, in the thigh frame.
    """
    x, z = float(point_xz[0]), float(point_xz[1])
    d = math.hypot(x, z)
    if d <= radius:
        return side * math.pi / 2.0
    beta = math.atan2(x, -z)  # the point itself is at d * (sin beta, -cos beta)
    return beta - side * math.acos(radius / d)


def cable_anchor_angle(knee: float, side: int, knee_limit: float) -> float:
    """Rim angle psi (see :func:`rim_point`) of a cable's anchor on the pulley at knee angle
    theta_k, rad; `side` -1 flexor, +1 extensor.

    The anchor is fixed to the shank, so it turns by -theta_k with it. A cable leaving the
    rim at psi = side * pi/2 (a vertical cable) winds from there round the bottom to its
    anchor over ``A - theta_k`` (flexor) or ``A + theta_k`` (extensor) rad, with
    ``A = knee_limit + CABLE_WRAP_MARGIN_RAD``: the flexor cable unwinds (shortens) by r per
    rad of flexion and the extensor cable winds on, like the model's tendons, and both stay
    wrapped over the whole range of motion.
    """
    a = knee_limit + CABLE_WRAP_MARGIN_RAD
    return -side * (a - math.pi / 2.0) - knee


# ---------------------------------------------------------------------------------------------
# Options and results
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class VideoInfo:
    """What was written.

    | field | unit | meaning |
    |---|---|---|
    | path | | the file written (may differ from the request after a fallback) |
    | format | | "mp4", "gif" or "webp" |
    | frames | | frames in the file |
    | fps | 1/s | frame rate |
    | size | px | (width, height) |
    | duration | s | video length, frames / fps |
    | simulated | s | simulated time the frames span (first to last state shown) |
    | render_seconds | s | wall time spent making frames (scene, render, overlay) |
    | render_fps | 1/s | frames rendered per wall second (the rendering speed) |
    | encode_seconds | s | wall time spent handing frames to the encoder and closing it |
    | wall_seconds | s | wall time from opening to closing, simulation included |
    | fallback | | why the requested format was replaced, or None |
    | log | | the run's :class:`hurex_mj.sim.runner.RunLog` when made by :func:`record_run` |
    """

    path: Path
    format: str
    frames: int
    fps: float
    size: tuple[int, int]
    duration: float
    simulated: float
    render_seconds: float
    render_fps: float
    encode_seconds: float
    wall_seconds: float
    fallback: str | None = None
    log: Any = field(default=None, repr=False, compare=False)

    def summary(self) -> str:
        w, h = self.size
        text = (f"wrote {self.path} ({self.format}, {self.frames} frames at {self.fps:g} fps, {w}x{h}, "
                f"{self.simulated:.2f} s simulated); rendering {self.render_fps:.1f} frames/s")
        if self.fallback:
            text += f" [fallback: {self.fallback}]"
        return text


def parse_size(text: str) -> tuple[int, int]:
    """'640x480' -> (640, 480)."""
    parts = str(text).lower().replace("*", "x").split("x")
    try:
        width, height = (int(p) for p in parts)
    except ValueError:
        raise ValueError(f"size = {text!r} must be WIDTHxHEIGHT in pixels, e.g. 640x480") from None
    return width, height


def video_format(path: Path | str) -> str:
    """The format a file extension asks for ('mp4', 'gif', 'webp'); ValueError otherwise."""
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in FORMATS:
        raise ValueError(f"out = {str(path)!r}: unsupported video extension {Path(path).suffix!r}; "
                         f"allowed: {', '.join('.' + f for f in FORMATS)}")
    return suffix


def check_options(model: mujoco.MjModel, fps: float, size: tuple[int, int], camera: str, fmt: str,
                  quality: str = "fast") -> None:
    """Raise ValueError naming the option, its value and the allowed range."""
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not math.isfinite(fps) or not 0 < fps <= MAX_FPS:
        raise ValueError(f"fps = {fps!r} is outside the allowed range (0, {MAX_FPS:g}] frames/s")
    if fmt == "gif" and fps > MAX_GIF_FPS:
        raise ValueError(f"fps = {fps!r} is outside the allowed range for GIF (0, {MAX_GIF_FPS:g}] frames/s "
                         "(GIF delays are in 10 ms steps); use .mp4 or .webp for higher rates")
    try:
        width, height = (int(v) for v in size)
        if (width, height) != tuple(size):
            raise ValueError
    except (TypeError, ValueError):
        raise ValueError(f"size = {size!r} must be (width, height) in whole pixels") from None
    limit = (model.vis.global_.offwidth, model.vis.global_.offheight)
    if not (16 <= width <= limit[0] and 16 <= height <= limit[1]):
        raise ValueError(f"size = {width}x{height} is outside the allowed range 16x16 to {limit[0]}x{limit[1]} px "
                         "(the scene's offscreen buffer)")
    if fmt == "mp4" and (width % 2 or height % 2):
        raise ValueError(f"size = {width}x{height}: MP4 (H.264, yuv420p) needs an even width and height")
    names = camera_names(model)
    if camera not in names:
        raise ValueError(f"camera = {camera!r} is not one of {names}")
    if quality not in QUALITIES:
        raise ValueError(f"quality = {quality!r} is not one of {list(QUALITIES)}")


def camera_names(model: mujoco.MjModel) -> list[str]:
    """The cameras a video can use: the model's named cameras and VIRTUAL_CAMERAS."""
    return [model.camera(i).name for i in range(model.ncam) if model.camera(i).name] + list(VIRTUAL_CAMERAS)


def make_camera(model: mujoco.MjModel, name: str) -> str | mujoco.MjvCamera:
    """What Renderer.update_scene takes for camera `name` (a model camera's name, or a free
    MjvCamera for a virtual one)."""
    spec = VIRTUAL_CAMERAS.get(name)
    if spec is None:
        return name
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = spec["lookat"]
    fovy = float(model.vis.global_.fovy)
    camera.distance = spec["distance_at_fovy40"] * math.tan(math.radians(20.0)) / math.tan(math.radians(fovy / 2.0))
    camera.azimuth = spec["azimuth"]
    camera.elevation = spec["elevation"]
    return camera


def frames_due(elapsed: float, fps: float) -> int:
    """How many frames a video of `fps` should hold once `elapsed` s are shown (first at 0)."""
    if elapsed < -_CLOCK_TOLERANCE_S:
        return 0
    return int(math.floor(elapsed * fps + _CLOCK_TOLERANCE_S * fps)) + 1


def expected_frames(duration: float, fps: float) -> int:
    """Frames of a recorded run of `duration` s: floor(duration * fps) + 1."""
    return frames_due(duration, fps)


def gl_available() -> tuple[bool, str]:
    """Whether an offscreen OpenGL context can be made here, and why not."""
    try:
        model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='0.1'/></worldbody></mujoco>")
        with mujoco.Renderer(model, 16, 16) as renderer:
            renderer.update_scene(mujoco.MjData(model))
            renderer.render()
    except Exception as exc:  # noqa: BLE001 - any failure means no context
        backend = os.environ.get("MUJOCO_GL", "(unset)")
        return False, f"cannot create an OpenGL context (MUJOCO_GL={backend}): {type(exc).__name__}: {exc}"
    return True, ""


# ---------------------------------------------------------------------------------------------
# Writers
# ---------------------------------------------------------------------------------------------

class _Mp4Writer:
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


class _PillowWriter:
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


def _open_writer(path: Path, fmt: str, size: tuple[int, int], fps: float, fallback: bool):
    """(writer, path, format, fallback reason)."""
    if fmt == "mp4":
        try:
            return _Mp4Writer(path, size, fps), path, fmt, None
        except (ImportError, RuntimeError, OSError) as exc:
            if not fallback:
                raise
            gif = path.with_suffix(".gif")
            reason = f"MP4 needs ffmpeg (imageio-ffmpeg): {type(exc).__name__}: {exc}; wrote GIF {gif} instead"
            warnings.warn(reason, RuntimeWarning, stacklevel=3)
            return _PillowWriter(gif, "gif", min(fps, MAX_GIF_FPS)), gif, "gif", reason
    return _PillowWriter(path, fmt, fps), path, fmt, None


# ---------------------------------------------------------------------------------------------
# Scene geometry of the twin, resolved once
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class _Geometry:
    thigh: int
    shank: int
    pma_top: tuple[np.ndarray, np.ndarray]     # thigh frame, upper mount of each PMA
    pma_down: tuple[np.ndarray, np.ndarray]    # thigh frame, unit vector mount -> lower end
    pma_radius: tuple[float, float]
    pulley_geom: int
    pulley_radius: float
    pulley_half_width: float
    ghost_geoms: tuple[int, ...]
    knee_limit: float


def _resolve_geometry(model: mujoco.MjModel) -> _Geometry:
    def gid(name: str) -> int:
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        if i < 0:
            raise ValueError(f"the model has no geom {name!r}; the video needs the HuREx knee scene")
        return i

    thigh = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "thigh")
    shank = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "shank")
    tops, downs, radii = [], [], []
    for name in ("flexor_pma_visual", "extensor_pma_visual"):
        g = gid(name)
        mat = np.empty(9)
        mujoco.mju_quat2Mat(mat, model.geom_quat[g])
        axis = mat.reshape(3, 3)[:, 2]
        half = float(model.geom_size[g][1])
        tops.append(np.array(model.geom_pos[g]) + half * axis)
        downs.append(-axis)
        radii.append(float(model.geom_size[g][0]))
    pulley = gid("pulley_disc")
    knee = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "knee")
    limit = float(max(abs(model.jnt_range[knee][0]), abs(model.jnt_range[knee][1])))
    ghosts = tuple(i for i in range(model.ngeom) if model.geom_bodyid[i] == shank)
    return _Geometry(thigh, shank, (tops[0], tops[1]), (downs[0], downs[1]), (radii[0], radii[1]), pulley,
                     float(model.geom_size[pulley][0]), float(model.geom_size[pulley][1]), ghosts, limit)


# ---------------------------------------------------------------------------------------------
# The recorder
# ---------------------------------------------------------------------------------------------

class FrameRenderer:
    """Makes frames of a twin: a ``mujoco.Renderer`` plus the live PMAs, cables, ghost and
    the text/chart overlay. See :class:`VideoRecorder` for the options."""

    def __init__(self, model: mujoco.MjModel, *, camera: str = "side", size: tuple[int, int] = DEFAULT_SIZE,
                 quality: str = "fast", labels: Mapping[str, str] | None = None, duration: float | None = None,
                 reference_curve: tuple[Sequence[float], Sequence[float]] | None = None,
                 overlay: bool = True) -> None:
        check_options(model, 30.0, tuple(size), camera, "webp", quality)
        self.size = (int(size[0]), int(size[1]))
        self.camera = camera
        self._camera = make_camera(model, camera)
        self.quality = quality
        self.geometry = _resolve_geometry(model)
        names = VIRTUAL_CAMERAS.get(camera, {}).get("see_through", ())
        self._see_through = tuple(i for i in (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in names)
                                  if i >= 0)
        self.option = mujoco.MjvOption()
        self.option.geomgroup[2] = 0          # the static PMA visuals: replaced by the live ones
        self.option.sitegroup[:] = 0          # the PMA end sites sit at the rest length
        self.overlay = _Overlay(self.size, dict(labels or {}), duration, reference_curve) if overlay else None
        self.renderer = _make_renderer(model, self.size, quality)
        self.rendered = 0
        self.seconds = 0.0

    def render(self, twin, reference_angle: float, error_rad: float | None = None, *,
               elapsed: float | None = None) -> np.ndarray:
        """The frame (height, width, 3) uint8 of the twin's current state.

        `error_rad` is the tracking error knee - reference (default: from the twin's true
        knee); `elapsed` the time shown (default: twin.time).
        """
        tic = wallclock.perf_counter()
        renderer = self.renderer
        renderer.update_scene(twin.data, camera=self._camera, scene_option=self.option)
        add_decorations(renderer.scene, twin, reference_angle, self.geometry)
        if self._see_through:
            _fade(renderer.scene, self._see_through, SEE_THROUGH_ALPHA)
        frame = renderer.render()
        if self.overlay is not None:
            knee = twin.knee
            error = knee - reference_angle if error_rad is None else float(error_rad)
            anchors = _label_anchors(renderer.scene, twin, self.geometry, self.size)
            frame = self.overlay.draw(frame, twin.time if elapsed is None else elapsed, knee, reference_angle, error,
                                      twin.pressures_bar, twin.cable_forces, twin.contractions, anchors)
        self.rendered += 1
        self.seconds += wallclock.perf_counter() - tic
        return frame

    def close(self) -> None:
        self.renderer.close()

    def __enter__(self) -> "FrameRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class VideoRecorder:
    """Turns a twin's states into a video file.

    ``capture(twin, reference_angle)`` is offered a state at every controller tick and adds
    the frames the clock asks for (frame k at the first state at or after k / fps s from
    the first capture); ``close()`` finishes the file and returns :class:`VideoInfo`. Use it
    as a context manager.

    `labels` (e.g. ``{"scenario": "nominal_sine", "controller": "pid"}``) go in the title
    line; `duration` (s) fixes the chart's time axis; `reference_curve` ``(times, angles)``
    (s, rad) draws the whole reference ahead in the chart. `quality` "fast" turns shadows,
    reflections and multisampling off (see :func:`benchmark_render`); "high" keeps the
    scene's settings. `overlay` False leaves out the text, chart and legend. `fallback`
    writes GIF when MP4 is asked for and no ffmpeg is available (else it raises).
    """

    def __init__(self, twin, out_path: Path | str, *, fps: float = 30.0, camera: str = "side",
                 size: tuple[int, int] = DEFAULT_SIZE, quality: str = "fast",
                 labels: Mapping[str, str] | None = None, duration: float | None = None,
                 reference_curve: tuple[Sequence[float], Sequence[float]] | None = None,
                 overlay: bool = True, fallback: bool = True) -> None:
        path = Path(out_path)
        fmt = video_format(path)
        size = tuple(size)  # type: ignore[assignment]
        check_options(twin.model, fps, size, camera, fmt, quality)
        self.fps = float(fps)
        self.size = (int(size[0]), int(size[1]))
        self._frames = FrameRenderer(twin.model, camera=camera, size=self.size, quality=quality, labels=labels,
                                     duration=duration, reference_curve=reference_curve, overlay=overlay)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._writer, self.path, self.format, self.fallback = _open_writer(path, fmt, self.size, self.fps,
                                                                                fallback)
        except BaseException:
            self._frames.close()
            raise
        if self.format == "gif":
            self.fps = min(self.fps, MAX_GIF_FPS)
        self.frames = 0
        self._t0: float | None = None
        self._last_shown = 0.0
        self._encode_seconds = 0.0
        self._opened = wallclock.perf_counter()
        self._closed: VideoInfo | None = None

    def capture(self, twin, reference_angle: float, error_rad: float | None = None) -> int:
        """Offer the twin's current state; adds the frames now due (0, 1 or more) and returns
        how many. `error_rad`: tracking error knee - reference (default: from the true knee)."""
        if self._closed is not None:
            raise RuntimeError("capture() after close()")
        if self._t0 is None:
            self._t0 = twin.time
        elapsed = twin.time - self._t0
        due = frames_due(elapsed, self.fps)
        if self.frames >= due:
            return 0
        frame = self._frames.render(twin, reference_angle, error_rad, elapsed=elapsed)
        self._last_shown = elapsed
        added = due - self.frames
        tic = wallclock.perf_counter()
        for _ in range(added):
            self._writer.write(frame)
        self.frames = due
        self._encode_seconds += wallclock.perf_counter() - tic
        return added

    def close(self) -> VideoInfo:
        """Finish the file (idempotent) and return what was written."""
        if self._closed is not None:
            return self._closed
        tic = wallclock.perf_counter()
        try:
            self._writer.close()
        finally:
            self._frames.close()
        self._encode_seconds += wallclock.perf_counter() - tic
        seconds = self._frames.seconds
        self._closed = VideoInfo(
            path=self.path, format=self.format, frames=self.frames, fps=self.fps, size=self.size,
            duration=self.frames / self.fps, simulated=self._last_shown, render_seconds=seconds,
            render_fps=self._frames.rendered / seconds if seconds > 0 else float("nan"),
            encode_seconds=self._encode_seconds, wall_seconds=wallclock.perf_counter() - self._opened,
            fallback=self.fallback)
        return self._closed

    def __enter__(self) -> "VideoRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _make_renderer(model: mujoco.MjModel, size: tuple[int, int], quality: str) -> mujoco.Renderer:
    """A Renderer; "fast" without multisampling (set on the model only while the GL context
    is made), shadows or reflections."""
    width, height = size
    samples = model.vis.quality.offsamples
    if quality == "fast":
        model.vis.quality.offsamples = 0
    try:
        renderer = mujoco.Renderer(model, height=height, width=width)
    finally:
        model.vis.quality.offsamples = samples
    if quality == "fast":
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
    return renderer


# ---------------------------------------------------------------------------------------------
# Decorations: user geoms appended to the scene after update_scene
# ---------------------------------------------------------------------------------------------

def _fade(scene: mujoco.MjvScene, geom_ids: Sequence[int], alpha: float) -> None:
    """Lower the opacity of the scene's copies of model geoms `geom_ids` to at most `alpha`."""
    for k in range(scene.ngeom):
        geom = scene.geoms[k]
        if geom.objtype == mujoco.mjtObj.mjOBJ_GEOM and geom.objid in geom_ids:
            geom.rgba[3] = min(float(geom.rgba[3]), alpha)
            geom.transparent = 1


def _add_geom(scene: mujoco.MjvScene, gtype: int, size, pos, mat, rgba) -> mujoco.MjvGeom | None:
    if scene.ngeom >= scene.maxgeom:
        return None
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, int(gtype), np.asarray(size, float), np.asarray(pos, float),
                        np.asarray(mat, float).reshape(9), np.asarray(rgba, np.float32))
    geom.category = mujoco.mjtCatBit.mjCAT_DECOR
    if rgba[3] < 1.0:
        geom.transparent = 1
    scene.ngeom += 1
    return geom


def _add_connector(scene: mujoco.MjvScene, gtype: int, width: float, start, end, rgba) -> None:
    geom = _add_geom(scene, gtype, np.zeros(3), np.zeros(3), np.eye(3), rgba)
    if geom is not None:
        mujoco.mjv_connector(geom, int(gtype), float(width), np.asarray(start, float), np.asarray(end, float))


def pma_segment(twin, index: int, geometry: _Geometry | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """World (mount, lower end, radius) of PMA `index` (0 flexor, 1 extensor) as drawn."""
    g = geometry or _resolve_geometry(twin.model)
    xpos = np.array(twin.data.xpos[g.thigh])
    xmat = np.array(twin.data.xmat[g.thigh]).reshape(3, 3)
    contraction = float(twin.contractions[index])
    top_local = g.pma_top[index]
    end_local = top_local + pma_length(contraction) * g.pma_down[index]
    return xpos + xmat @ top_local, xpos + xmat @ end_local, pma_radius(contraction, g.pma_radius[index])


def cable_path(twin, index: int, geometry: _Geometry | None = None) -> list[np.ndarray]:
    """World points of cable `index`: PMA end, tangent on the pulley, wrap, anchor (last).

    The cable's centre line runs at the rim radius plus the cable radius (it lies on the
    rim), in a groove a quarter of the pulley's width to the flexor (-y) or extensor (+y) side.
    """
    g = geometry or _resolve_geometry(twin.model)
    side = -1 if index == 0 else 1
    _, end, _ = pma_segment(twin, index, g)
    xmat = np.array(twin.data.xmat[g.thigh]).reshape(3, 3)
    centre = np.array(twin.data.geom_xpos[g.pulley_geom])
    groove = xmat @ np.array([0.0, side * 0.5 * g.pulley_half_width, 0.0])
    rel = xmat.T @ (end - centre)
    psi_t = tangent_angle((rel[0], rel[2]), g.pulley_radius, side)
    anchor = cable_anchor_angle(twin.knee, side, g.knee_limit)
    # From the tangent point the cable winds (psi growing for the flexor, falling for the
    # extensor) down round the bottom to the anchor.
    arc = max((anchor - psi_t) * -side, 0.0)
    n = max(1, int(math.ceil(arc / ARC_STEP_RAD)))
    points = [end]
    for k in range(n + 1):
        psi = psi_t - side * arc * k / n
        points.append(centre + groove + xmat @ rim_point(psi, g.pulley_radius + CABLE_RADIUS_M))
    return points


def ghost_pose(twin, reference_angle: float, geometry: _Geometry | None = None) -> tuple[np.ndarray, np.ndarray]:
    """World (position, rotation matrix) of the shank frame at the reference knee angle."""
    g = geometry or _resolve_geometry(twin.model)
    # From the thigh's pose (the same kinematics the scene draws), so the ghost is at the
    # reference relative to the drawn thigh even if qpos moved since the last kinematics.
    thigh = np.array(twin.data.xmat[g.thigh]).reshape(3, 3)
    offset = np.empty(9)
    mujoco.mju_quat2Mat(offset, twin.model.body_quat[g.shank])
    return np.array(twin.data.xpos[g.shank]), thigh @ offset.reshape(3, 3) @ rot_y(reference_angle)


def add_decorations(scene: mujoco.MjvScene, twin, reference_angle: float, geometry: _Geometry | None = None) -> None:
    """Append the live PMAs, the cables, the pulley's index mark and the reference ghost to
    `scene` (after update_scene)."""
    g = geometry or _resolve_geometry(twin.model)
    model = twin.model
    pressures = twin.pressures_bar
    for i in (0, 1):
        top, end, radius = pma_segment(twin, i, g)
        _add_connector(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, radius, top, end, pressure_rgba(float(pressures[i])))
        axis = (end - top) / max(np.linalg.norm(end - top), 1e-9)
        for point in (top, end):  # end fittings
            _add_connector(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, g.pma_radius[i] * 1.15,
                           point - 0.008 * axis, point + 0.008 * axis, FITTING_RGBA)
        points = cable_path(twin, i, g)
        for a, b in zip(points, points[1:]):
            if np.linalg.norm(b - a) > 1e-6:
                _add_connector(scene, mujoco.mjtGeom.mjGEOM_CAPSULE, CABLE_RADIUS_M, a, b, CABLE_RGBA)
        _add_geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, (2.4 * CABLE_RADIUS_M, 0, 0), points[-1], np.eye(3),
                  FITTING_RGBA)
    # An index mark across the pulley, fixed to the shank, so its rotation shows.
    shank_mat = np.array(twin.data.xmat[g.shank]).reshape(3, 3)
    centre = np.array(twin.data.geom_xpos[g.pulley_geom])
    r = g.pulley_radius
    _add_geom(scene, mujoco.mjtGeom.mjGEOM_BOX, (0.12 * r, g.pulley_half_width + 0.0008, 0.45 * r),
              centre + shank_mat @ np.array([0.0, 0.0, -0.5 * r]), shank_mat, FITTING_RGBA)
    pos, mat = ghost_pose(twin, reference_angle, g)
    for geom_id in g.ghost_geoms:
        local = np.empty(9)
        mujoco.mju_quat2Mat(local, model.geom_quat[geom_id])
        world_pos = pos + mat @ model.geom_pos[geom_id]
        world_mat = mat @ local.reshape(3, 3)
        _add_geom(scene, int(model.geom_type[geom_id]), model.geom_size[geom_id], world_pos, world_mat, GHOST_RGBA)


# ---------------------------------------------------------------------------------------------
# Projection (for labels next to 3D objects)
# ---------------------------------------------------------------------------------------------

def project(scene: mujoco.MjvScene, points: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Pixel (x, y) of world points (n, 3) in the last rendered view of `scene` (perspective
    camera; x right, y down from the top-left corner). Points behind the camera give NaN."""
    # The scene holds a stereo pair (eyes +-ipd/2 apart); a mono image is rendered from
    # their mean, as mjr_render does.
    cam, other = scene.camera[0], scene.camera[1]
    width, height = size
    pos = 0.5 * (np.array(cam.pos, float) + np.array(other.pos, float))
    forward = 0.5 * (np.array(cam.forward, float) + np.array(other.forward, float))
    forward /= np.linalg.norm(forward)
    up = 0.5 * (np.array(cam.up, float) + np.array(other.up, float))
    up /= np.linalg.norm(up)
    right = np.cross(forward, up)
    v = np.atleast_2d(np.asarray(points, float)) - pos
    zc, xc, yc = v @ forward, v @ right, v @ up
    near, top, bottom = cam.frustum_near, cam.frustum_top, cam.frustum_bottom
    half_width = 0.5 * (width / height) * (top - bottom)
    left = cam.frustum_center - half_width
    with np.errstate(divide="ignore", invalid="ignore"):
        xn, yn = near * xc / zc, near * yc / zc
        px = (xn - left) / (2.0 * half_width) * width
        py = (top - yn) / (top - bottom) * height
    out = np.column_stack([px, py])
    out[zc <= 0] = np.nan
    return out


def _label_anchors(scene, twin, g: _Geometry, size) -> dict[str, tuple[float, float]]:
    tops_ends = [pma_segment(twin, i, g) for i in (0, 1)]
    points = np.array([0.5 * (t + e) for t, e, _ in tops_ends])
    px = project(scene, points, size)
    return {"flexor": tuple(px[0]), "extensor": tuple(px[1])}


# ---------------------------------------------------------------------------------------------
# The 2D overlay (Pillow)
# ---------------------------------------------------------------------------------------------

def _font(px: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=px)
    except TypeError:  # Pillow < 10.1 or no FreeType: fixed bitmap font
        return ImageFont.load_default()


def _error_colour(error_deg: float) -> tuple[int, int, int]:
    e = abs(error_deg)
    return (120, 230, 120) if e < 2.0 else (255, 200, 60) if e < 5.0 else (255, 90, 80)


def _forces_text(force: float) -> str:
    return f"{max(float(force), 0.0) + 0.0:.0f} N"  # + 0.0: no "-0 N"


class _Overlay:
    """Text panel (top left), knee-angle chart (top right), legend (bottom left) and the
    PMA labels beside the PMAs, burnt into the frame with Pillow."""

    GREEN = (90, 235, 110)
    DARK_GREEN = (55, 125, 65)
    WHITE = (245, 245, 245)
    GREY = (185, 185, 185)
    PINK = (250, 215, 200)

    def __init__(self, size: tuple[int, int], labels: Mapping[str, str], duration: float | None,
                 reference_curve) -> None:
        self.w, self.h = size
        self.labels = labels
        self.duration = duration
        self.px = max(9, int(round(self.h / 30)))
        self.small = max(8, int(round(self.px * 0.8)))
        self.font = _font(self.px)
        self.font_small = _font(self.small)
        self.compact = self.w < 400
        self.pad = max(3, self.px // 3)
        self.history: list[tuple[float, float, float]] = []
        self._sprites: dict = {}
        self._image = None
        self.curve = None
        if reference_curve is not None:
            t, a = (np.asarray(v, float) for v in reference_curve)
            if t.size:
                self.curve = (t, np.degrees(a))

    def _text(self, xy, text: str, font, fill, stroke: int = 0) -> None:
        """Draw `text` at `xy` (as ImageDraw.text) on the frame being made, from a cache of
        rendered strings (text rendering is most of the overlay's cost; labels repeat)."""
        from PIL import Image, ImageDraw

        key = (text, id(font), fill, stroke)
        sprite = self._sprites.get(key)
        if sprite is None:
            if len(self._sprites) > 4096:
                self._sprites.clear()
            left, top, right, bottom = font.getbbox(text, stroke_width=stroke)
            image = Image.new("RGBA", (max(1, int(right - left)), max(1, int(bottom - top))), (0, 0, 0, 0))
            ImageDraw.Draw(image).text((-left, -top), text, font=font, fill=fill, stroke_width=stroke,
                                       stroke_fill=(20, 20, 20))
            sprite = (image, int(left), int(top))
            self._sprites[key] = sprite
        image, left, top = sprite
        self._image.paste(image, (int(round(xy[0])) + left, int(round(xy[1])) + top), image)

    @staticmethod
    def _shade(frame: np.ndarray, box, factor: float = 0.35) -> None:
        x0, y0, x1, y1 = (max(0, int(round(v))) for v in box)
        region = frame[y0:y1, x0:x1]
        region[:] = (region * factor).astype(np.uint8)

    def draw(self, frame: np.ndarray, t: float, knee: float, ref: float, error: float, pressures, forces,
             contractions, anchors) -> np.ndarray:
        from PIL import Image, ImageDraw

        frame = np.array(frame, copy=True)
        self.history.append((t, math.degrees(ref), math.degrees(knee)))
        pad, lh = self.pad, int(self.px * 1.25)
        lines = self._text_lines(t, knee, ref, error, pressures, forces)
        measure = ImageDraw.Draw(Image.new("RGB", (1, 1)))
        text_w = max(measure.textlength(text, font=self.font) for text, _ in lines)
        panel = (pad, pad, min(self.w - pad, 3 * pad + text_w), 2 * pad + len(lines) * lh)
        boxes = [panel]
        chart = None
        if not self.compact and self.w - panel[2] - 2 * pad > 0.28 * self.w:
            chart = (panel[2] + pad, pad, self.w - pad, max(panel[3], pad + 6 * lh))
            boxes.append(chart)
        legend_rows = 1 if self.compact else 2
        legend_h = legend_rows * (self.small + pad) + 2 * pad
        legend = (pad, self.h - pad - legend_h, min(self.w - pad, pad + int(self.small * 17)), self.h - pad)
        if legend[1] > panel[3] + pad:
            boxes.append(legend)
        else:
            legend = None
        for box in boxes:
            self._shade(frame, box)
        image = Image.fromarray(frame)
        self._image = image
        draw = ImageDraw.Draw(image)
        y = pad + pad // 2
        for text, colour in lines:
            self._text((2 * pad, y), text, self.font, colour)
            y += lh
        if chart is not None:
            self._chart(draw, chart, t)
        if legend is not None:
            self._legend(draw, legend)
        if not self.compact:
            top = max(b[3] for b in boxes[:2]) + self.small
            bottom = (legend[1] if legend is not None else self.h) - self.small
            self._pma_labels(draw, anchors, pressures, forces, contractions, top, bottom)
        return np.asarray(image)

    def _text_lines(self, t, knee, ref, error, pressures, forces) -> list[tuple[str, tuple[int, int, int]]]:
        e_deg = round(math.degrees(error), 2) + 0.0  # + 0.0: no "-0.00"
        if self.compact:
            title = "  ".join(str(v) for v in self.labels.values())
            lines = [(title, self.WHITE)] if title else []
            lines += [(f"t {t:.2f} s", self.WHITE),
                      (f"ref {math.degrees(ref):.1f}\u00b0 knee {math.degrees(knee):.1f}\u00b0", self.WHITE),
                      (f"error {e_deg:+.2f}\u00b0", _error_colour(e_deg)),
                      (f"{pressures[0]:.1f} / {pressures[1]:.1f} bar", self.PINK)]
            return lines
        title = "   ".join(f"{k}: {v}" for k, v in self.labels.items())
        clock = f"t = {t:6.2f} s" + (f"  of {self.duration:.1f} s" if self.duration else "")
        lines = [(title, self.WHITE)] if title else []
        lines += [(clock, self.WHITE),
                  (f"knee: reference {math.degrees(ref):6.1f}\u00b0   actual {math.degrees(knee):6.1f}\u00b0", self.WHITE),
                  (f"tracking error (knee - ref) {e_deg:+6.2f}\u00b0", _error_colour(e_deg)),
                  (f"flexor {pressures[0]:4.2f} bar {_forces_text(forces[0]):>6}   "
                   f"extensor {pressures[1]:4.2f} bar {_forces_text(forces[1]):>6}", self.PINK)]
        return lines

    def _chart(self, draw, box, t) -> None:
        x0, y0, x1, y1 = box
        pad, small, font = self.pad, self.small, self.font_small
        self._text((x0 + pad, y0 + pad // 2), "knee angle, deg", font, self.WHITE)
        # legend: a line sample and a name for each curve, right-aligned
        x = x1 - pad
        for name, colour in (("reference", self.GREEN), ("knee", self.WHITE)):
            x -= draw.textlength(name, font=font)
            self._text((x, y0 + pad // 2), name, font, colour)
            x -= small * 1.6
            ym = y0 + pad // 2 + small * 0.6
            draw.line([(x, ym), (x + small * 1.2, ym)], fill=colour, width=2)
            x -= small
        label_w = draw.textlength("-000", font=font) + pad
        px0, px1 = x0 + pad + label_w, x1 - 2 * pad
        py0, py1 = y0 + small + 2 * pad, y1 - small - 2 * pad
        if px1 - px0 < 20 or py1 - py0 < 10:
            return
        hist = np.array(self.history)
        t_end = self.duration if self.duration else max(10.0, t)
        t_start = 0.0 if self.duration else max(0.0, t - 10.0)
        values = [hist[:, 1], hist[:, 2]] + ([self.curve[1]] if self.curve is not None else [])
        lo = min(float(np.min(v)) for v in values)
        hi = max(float(np.max(v)) for v in values)
        if hi - lo < 2.0:
            mid = 0.5 * (hi + lo)
            lo, hi = mid - 1.0, mid + 1.0
        margin = 0.08 * (hi - lo)
        lo, hi = lo - margin, hi + margin

        def xy(ts, vs):
            xs = px0 + (np.asarray(ts, float) - t_start) / max(t_end - t_start, 1e-9) * (px1 - px0)
            ys = py1 - (np.asarray(vs, float) - lo) / (hi - lo) * (py1 - py0)
            return list(zip(xs.tolist(), ys.tolist()))

        draw.rectangle((px0, py0, px1, py1), outline=(110, 110, 110))
        for value in (lo + margin, hi - margin):
            y = xy([t_start], [value])[0][1]
            text = f"{round(value) + 0.0:.0f}"
            self._text((px0 - pad - draw.textlength(text, font=font), y - small / 2), text, font, self.GREY)
        self._text((px0, py1 + pad // 2), f"{t_start:.0f} s", font, self.GREY)
        end_text = f"{t_end:.0f} s"
        self._text((px1 - draw.textlength(end_text, font=font), py1 + pad // 2), end_text, font, self.GREY)
        if self.curve is not None:
            ct, ca = self.curve
            keep = (ct >= t_start) & (ct <= t_end)
            if keep.sum() > 1:
                draw.line(xy(ct[keep], ca[keep]), fill=self.DARK_GREEN, width=1)
        recent = hist[hist[:, 0] >= t_start]
        if len(recent) > 1:
            draw.line(xy(recent[:, 0], recent[:, 1]), fill=self.GREEN, width=2)
            draw.line(xy(recent[:, 0], recent[:, 2]), fill=self.WHITE, width=2)
        cursor = xy([t], [lo])[0][0]
        draw.line([(cursor, py0), (cursor, py1)], fill=(150, 150, 150), width=1)

    def _legend(self, draw, box) -> None:
        x0, y0, x1, _ = box
        pad, small, font = self.pad, self.small, self.font_small
        x, y = x0 + pad, y0 + pad
        label = "PMA" if self.compact else "PMA pressure"
        self._text((x, y), label, font, self.WHITE)
        bx = x + draw.textlength(label, font=font) + pad
        end_text = f"{PMA_MAX_PRESSURE_BAR:g} bar"
        bar_w = max(10.0, x1 - pad - bx - draw.textlength("0 " + end_text, font=font) - 2 * pad)
        self._text((bx, y), "0", font, self.WHITE)
        bx += draw.textlength("0 ", font=font)
        steps = 24
        for k in range(steps):
            r, g, b, _ = pressure_rgba(PMA_MAX_PRESSURE_BAR * (k + 0.5) / steps)
            xa = bx + bar_w * k / steps
            draw.rectangle((xa, y + 1, xa + bar_w / steps + 1, y + small), fill=(int(255 * r), int(255 * g), int(255 * b)))
        self._text((bx + bar_w + pad, y), end_text, font, self.WHITE)
        if not self.compact:
            y += small + pad
            r, g, b, _ = GHOST_RGBA
            draw.rectangle((x, y + 1, x + small * 1.6, y + small), fill=self.GREEN)
            self._text((x + small * 2.2, y), "ghost shank = reference angle", font, self.GREEN)

    def _pma_labels(self, draw, anchors, pressures, forces, contractions, top: float, bottom: float) -> None:
        """Each PMA's numbers beside it, on the far side from the other PMA (so off the thigh)."""
        fx, fy = anchors.get("flexor", (float("nan"), float("nan")))
        ex, ey = anchors.get("extensor", (float("nan"), float("nan")))
        if not all(math.isfinite(v) for v in (fx, fy, ex, ey)):
            return
        u = np.array([fx - ex, fy - ey])
        norm = float(np.hypot(*u))
        u = u / norm if norm > 1e-6 else np.array([-1.0, 0.0])
        for name, k, x, y, direction in (("flexor", 0, fx, fy, u), ("extensor", 1, ex, ey, -u)):
            if not (0 <= x <= self.w and top <= y <= bottom):
                continue
            pct = 100.0 * float(contractions[k]) / PMA_REST_LENGTH_M
            rows = [name, f"{pressures[k]:.1f} bar", _forces_text(forces[k]), f"{pct:.0f} % shorter"]
            widths = [draw.textlength(row, font=self.font_small) for row in rows]
            tw, lh = max(widths), int(round(self.small * 1.25))
            th = lh * len(rows)
            tx, ty, moved = self._place((x, y), direction, tw, th, top, bottom)
            if moved > th / 3:  # pushed back over the leg by the frame's edge: go sideways instead
                sideways = np.array([math.copysign(1.0, direction[0]), 0.0])
                tx, ty, _ = self._place((x, y), sideways, tw, th, top, bottom)
            for row, width in zip(rows, widths):
                indent = tw - width if direction[0] < 0 else 0.0  # right-aligned on the left side
                self._text((tx + indent, ty), row, self.font_small, self.PINK, stroke=1)
                ty += lh

    def _place(self, anchor, direction, tw, th, top, bottom) -> tuple[float, float, float]:
        """Top-left corner of a tw x th box beyond `anchor` along `direction` (its near edge a
        gap away), kept inside [top, bottom]; and how far keeping it inside moved it."""
        reach = self.px * 1.3 + abs(direction[0]) * tw / 2 + abs(direction[1]) * th / 2
        cx, cy = np.asarray(anchor, float) + reach * np.asarray(direction, float)
        tx, ty = cx - tw / 2, cy - th / 2
        fx = min(max(tx, 2), self.w - tw - 2)
        fy = min(max(ty, top), bottom - th)
        return fx, fy, float(math.hypot(fx - tx, fy - ty))


# ---------------------------------------------------------------------------------------------
# Recording a closed-loop run
# ---------------------------------------------------------------------------------------------

def reference_curve(reference, duration: float, points: int = 600) -> tuple[np.ndarray, np.ndarray]:
    """(times, angles) of the reference over the run, for the chart."""
    times = np.linspace(0.0, duration, max(2, points))
    return times, np.array([reference.sample(float(t)).angle for t in times])


def record_run(twin, controller, reference, duration: float, out_path: Path | str, *, fps: float = 30.0,
               camera: str = "side", size: tuple[int, int] = DEFAULT_SIZE, quality: str = "fast",
               labels: Mapping[str, str] | None = None, initial_mean_force: float | None = None,
               overlay: bool = True, fallback: bool = True,
               progress: Callable[[float], None] | None = None) -> VideoInfo:
    """Run `controller` on `twin` tracking `reference` for `duration` s (as
    :func:`hurex_mj.sim.runner.run` does, from rest on the reference) and record it.

    Returns :class:`VideoInfo`; its ``log`` is the run's RunLog (the same run, so metrics
    can be taken from it). `labels` default to the controller's name.
    """
    if labels is None:
        labels = {"controller": str(getattr(controller, "name", type(controller).__name__))}
    curve = reference_curve(reference, duration) if overlay else None
    recorder = VideoRecorder(twin, out_path, fps=fps, camera=camera, size=size, quality=quality, labels=labels,
                             duration=duration, reference_curve=curve, overlay=overlay, fallback=fallback)
    try:
        log = runner.run(twin, controller, reference, duration, initial_mean_force=initial_mean_force,
                         progress=progress, on_tick=lambda tw, ref: recorder.capture(tw, ref.angle))
    finally:
        info = recorder.close()
    return _with_log(info, log)


def record_scenario(scenario, controller_name: str | None, out_path: Path | str | None = None, *,
                    duration: float | None = None, **options: Any) -> VideoInfo:
    """Build and record one scenario (a :class:`hurex_mj.sim.scenario.Scenario`, a name or a
    path) with one controller (None: its first), as :func:`hurex_mj.sim.scenario.run_scenario`
    runs it; `options` go to :func:`record_run` (fps, camera, size, quality, ...).

    `out_path` defaults to ``<scenario>_<controller>.mp4``. A PhysicallyImpossibleState is
    re-raised with the scenario, the controller and the time (the video up to it is kept).
    """
    from hurex_mj.sim import scenario as scenarios
    from hurex_mj.plant.twin import PhysicallyImpossibleState

    if not isinstance(scenario, scenarios.Scenario):
        scenario = scenarios.load_scenario(scenario)
    name = controller_name or scenario.run.controllers[0]
    setup = scenarios.build(scenario, name, duration=duration)
    out = Path(out_path) if out_path is not None else Path(f"{scenario.name}_{name}.mp4")
    options.setdefault("labels", {"scenario": scenario.name, "controller": name})
    try:
        return record_run(setup.twin, setup.controller, setup.reference, setup.duration, out,
                          initial_mean_force=setup.initial_mean_force, **options)
    except PhysicallyImpossibleState as exc:
        raise PhysicallyImpossibleState(
            f"scenario {scenario.name!r}, controller {name!r}, t = {setup.twin.time:.3f} s: {exc} "
            f"(the video up to that moment is in {out})") from exc


def _with_log(info: VideoInfo, log) -> VideoInfo:
    values = {f.name: getattr(info, f.name) for f in fields(info)}
    values["log"] = log
    return VideoInfo(**values)




# ---------------------------------------------------------------------------------------------
# Rendering speed
# ---------------------------------------------------------------------------------------------

def benchmark_render(twin=None, *, size: tuple[int, int] = DEFAULT_SIZE, camera: str = "side", frames: int = 60,
                     qualities: Sequence[str] = QUALITIES) -> dict[str, dict[str, float]]:
    """Rendering speed, frames per wall second, for each scene quality.

    For each quality: ``render`` (update_scene + mjr_render + read-back, the model alone),
    ``frame`` (the whole frame: live PMAs, cables, ghost and the Pillow overlay). The twin
    (default: a nominal KneeTwin) is posed at 0.5 rad with a reference of 0.4 rad.
    """
    if twin is None:
        from hurex_mj.plant.twin import KneeTwin

        twin = KneeTwin()
        twin.reset(knee=0.5, pressures_bar=(3.0, 1.0))
    results: dict[str, dict[str, float]] = {}
    for quality in qualities:
        check_options(twin.model, 30.0, tuple(size), camera, "webp", quality)
        renderer = _make_renderer(twin.model, tuple(size), quality)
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
                maker.render(twin, 0.4, elapsed=k / 30.0)
            full = frames / (wallclock.perf_counter() - tic)
        results[quality] = {"render": plain, "frame": full}
    return results


def benchmark_text(results: Mapping[str, Mapping[str, float]], size: tuple[int, int] = DEFAULT_SIZE) -> str:
    """Markdown table of :func:`benchmark_render` results."""
    rows = [f"| scene quality ({size[0]}x{size[1]}) | model only, frames/s | full frame (decorations + overlay), frames/s |",
            "|---|---|---|"]
    described = {"fast": "fast: no shadows, no reflections, no MSAA", "high": "high: the scene's settings (shadows, "
                 "reflections, 4x MSAA)"}
    for quality, r in results.items():
        rows.append(f"| {described.get(quality, quality)} | {r['render']:.0f} | {r['frame']:.0f} |")
    return "\n".join(rows)


# ---------------------------------------------------------------------------------------------
# The `hurex-mj video` subcommand
# ---------------------------------------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hurex-mj video",
        description="Render a closed-loop run of a scenario to a video (headless; MUJOCO_GL=egl). "
                    "The format follows the extension of --out: .mp4 (default), .gif or .webp.")
    parser.add_argument("scenario", nargs="?", help="scenario name (see `hurex-mj scenarios`) or path to a .toml file")
    parser.add_argument("--controller", help="controller name (default: the scenario's first controller)")
    parser.add_argument("--out", help="output file (default: <scenario>_<controller>.mp4 in the current directory)")
    parser.add_argument("--fps", type=float, default=30.0, help=f"frames per second, (0, {MAX_FPS:g}] (default 30)")
    parser.add_argument("--camera", default="side",
                        help="camera: side, three_quarter, knee_closeup (the scene's), device_side, device_closeup "
                             "(mirrored views from the device's side: pulley and cables in front); default side")
    parser.add_argument("--size", default=f"{DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]}", type=str,
                        help="WIDTHxHEIGHT in pixels, up to 1280x720, even for MP4 (default 640x480)")
    parser.add_argument("--duration", type=float, help="simulated seconds (default: the scenario's run length)")
    parser.add_argument("--quality", choices=QUALITIES, default="fast",
                        help="fast: no shadows/reflections/MSAA (default); high: the scene's settings")
    parser.add_argument("--benchmark", action="store_true",
                        help="measure the rendering speed (frames/s) for both qualities and exit")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """``hurex-mj video SCENARIO [--controller NAME] [--out FILE] [--fps 30] [--camera NAME]
    [--size WxH] [--duration S] [--quality fast|high]``; ``--benchmark`` measures the rendering speed.

    Exit status as ``hurex-mj``: 0 written, 2 bad input, 3 a physically impossible state
    (the video up to it is kept), 1 no OpenGL context.
    """
    parser = build_parser()
    args = parser.parse_args(list(argv) if argv is not None else None)
    try:
        size = parse_size(args.size)
    except ValueError as exc:
        parser.error(str(exc))
    ok, why = gl_available()
    if not ok:
        print(f"hurex-mj video: error: {why}; on a headless machine set MUJOCO_GL=egl", file=sys.stderr)
        return 1
    if args.benchmark:
        results = benchmark_render(size=size, camera=args.camera)
        print(benchmark_text(results, size))
        return 0
    if not args.scenario:
        parser.error("the scenario is required (a name or a .toml path), unless --benchmark")
    from hurex_mj.plant.twin import PhysicallyImpossibleState

    progress = _progress_printer(sys.stderr) if sys.stderr.isatty() else None
    try:
        info = record_scenario(args.scenario, args.controller, args.out, duration=args.duration, fps=args.fps,
                               camera=args.camera, size=size, quality=args.quality, progress=progress)
    except (ValueError, FileNotFoundError) as exc:
        print(f"hurex-mj video: error: {exc}", file=sys.stderr)
        return 2
    except PhysicallyImpossibleState as exc:
        print(f"hurex-mj video: error: {exc}", file=sys.stderr)
        return 3
    print(info.summary())
    return 0


def _progress_printer(stream) -> Callable[[float], None]:
    def show(fraction: float) -> None:
        stream.write(f"\rrendering {100 * fraction:5.1f} %")
        if fraction >= 1.0:
            stream.write("\n")
        stream.flush()
    return show


__all__ = ["VideoRecorder", "FrameRenderer", "VideoInfo", "record_run", "record_scenario", "benchmark_render", "benchmark_text", "main",
           "pma_length", "pma_radius", "pressure_rgba", "tangent_angle", "cable_anchor_angle", "project", "expected_frames",
           "frames_due", "gl_available", "camera_names", "make_camera", "VIRTUAL_CAMERAS", "parse_size", "video_format", "check_options", "add_decorations",
           "pma_segment", "cable_path", "ghost_pose", "reference_curve"]


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
