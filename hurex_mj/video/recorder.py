"""Recording a run: frames of a twin, gated by simulated time into a file, as the closed-loop runner's observer.

:class:`FrameRenderer` owns a ``mujoco.Renderer`` for one twin and makes frames; a
:class:`VideoRecorder` gates them by simulated time and writes the file; :func:`record_run`
runs the closed loop with :func:`hurex_mj.sim.runner.run`, the recorder its ``on_tick``
observer; :func:`record_scenario` does so for a scenario and controller by name.

Frames are gated by simulated time, not by physics steps: frame ``k`` shows the first
state at or after ``k / fps`` s (a state is offered at every controller tick), so a run of
``T`` s gives ``floor(T * fps) + 1`` frames (the first at t = 0) whatever the physics
timestep. If ``fps`` exceeds the tick rate a frame is repeated to keep the clock right.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time as wallclock
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import mujoco
import numpy as np

from hurex_mj.controllers.base import Controller
from hurex_mj.core.files import file_mode, partial_name, writable_file
from hurex_mj.plant.twin import KneeTwin, PhysicallyImpossibleState
from hurex_mj.sim import runner
from hurex_mj.sim.build import build
from hurex_mj.sim.scenario import Scenario, load_scenario
from hurex_mj.video.geometry import resolve_geometry
from hurex_mj.video.look import SEE_THROUGH_ALPHA
from hurex_mj.video.options import (
    DEFAULT_CAMERA,
    DEFAULT_FPS,
    DEFAULT_QUALITY,
    DEFAULT_SIZE,
    MAX_GIF_FPS,
    check_options,
)
from hurex_mj.video.overlay import Overlay, label_anchors
from hurex_mj.video.scene import add_decorations, fade, make_camera, make_renderer, see_through_geoms
from hurex_mj.video.writer import open_writer, video_format

#: Tolerance on the frame clock, s (floating-point sums of timesteps).
_CLOCK_TOLERANCE_S = 1e-6


def frames_due(elapsed: float, fps: float) -> int:
    """How many frames a video of `fps` should hold once `elapsed` s are shown (first at 0)."""
    if elapsed < -_CLOCK_TOLERANCE_S:
        return 0
    return int(math.floor(elapsed * fps + _CLOCK_TOLERANCE_S * fps)) + 1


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
    | log | | the run's :class:`hurex_mj.sim.runlog.RunLog` when made by :func:`record_run` |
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


class FrameRenderer:
    """Makes frames of a twin: a ``mujoco.Renderer`` plus the live PMAs, cables, ghost and
    the text/chart overlay. See :class:`VideoRecorder` for the options."""

    def __init__(self, model: mujoco.MjModel, *, camera: str = DEFAULT_CAMERA, size: tuple[int, int] = DEFAULT_SIZE,
                 quality: str = DEFAULT_QUALITY, labels: Mapping[str, str] | None = None,
                 duration: float | None = None,
                 reference_curve: tuple[Sequence[float], Sequence[float]] | None = None,
                 overlay: bool = True) -> None:
        check_options(model, DEFAULT_FPS, tuple(size), camera, "webp", quality)  # any rate, any size
        self.size = (int(size[0]), int(size[1]))
        self.camera = camera
        self._camera = make_camera(model, camera)
        self.quality = quality
        self.geometry = resolve_geometry(model)
        self._see_through = see_through_geoms(model, camera)
        self.option = mujoco.MjvOption()
        self.option.geomgroup[2] = 0          # the static PMA visuals: replaced by the live ones
        self.option.sitegroup[:] = 0          # the PMA end sites sit at the rest length
        self.overlay = Overlay(self.size, dict(labels or {}), duration, reference_curve) if overlay else None
        self.renderer = make_renderer(model, self.size, quality)
        self.rendered = 0
        self.seconds = 0.0

    def render(self, twin: KneeTwin, reference_angle: float, error_rad: float | None = None, *,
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
            fade(renderer.scene, self._see_through, SEE_THROUGH_ALPHA)
        frame = renderer.render()
        if self.overlay is not None:
            knee = twin.knee
            error = knee - reference_angle if error_rad is None else float(error_rad)
            anchors = label_anchors(renderer.scene, twin, self.geometry, self.size)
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
    as a context manager, or as the ``on_tick`` observer of :func:`hurex_mj.sim.runner.run`
    (as :func:`record_run` does).

    `labels` (e.g. ``{"scenario": "nominal_sine", "controller": "pid"}``) go in the title
    line; `duration` (s) fixes the chart's time axis; `reference_curve` ``(times, angles)``
    (s, rad) draws the whole reference ahead in the chart. `quality` "fast" turns shadows,
    reflections and multisampling off (see :func:`hurex_mj.video.render_speed.benchmark_render`);
    "high" keeps the scene's settings. `overlay` False leaves out the text, chart and
    legend. `fallback` writes GIF when MP4 is asked for and no ffmpeg is available (else it
    raises).
    """

    def __init__(self, twin: KneeTwin, out_path: Path | str, *, fps: float = DEFAULT_FPS, camera: str = DEFAULT_CAMERA,
                 size: tuple[int, int] = DEFAULT_SIZE, quality: str = DEFAULT_QUALITY,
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
            self._writer, self.path, self.format, self.fallback = open_writer(path, fmt, self.size, self.fps,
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

    def set_alert(self, events: Sequence[Any]) -> None:
        """Show the supervisor's events (:class:`hurex_mj.sim.supervisor.Event`) in the overlay
        from now on: the first one and its reaction, and how many followed."""
        overlay = self._frames.overlay
        if overlay is None or not events:
            return
        first = events[0]
        more = f" (+{len(events) - 1})" if len(events) > 1 else ""
        overlay.alert = f"SUPERVISOR {first.time:.2f} s: {first.cause} -> {first.reaction}{more}"

    def capture(self, twin: KneeTwin, reference_angle: float, error_rad: float | None = None) -> int:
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


def reference_curve(reference: runner.Reference, duration: float, points: int = 600) -> tuple[np.ndarray, np.ndarray]:
    """(times, angles) of the reference over the run, for the chart."""
    times = np.linspace(0.0, duration, max(2, points))
    return times, np.array([reference.sample(float(t)).angle for t in times])


def record_run(twin: KneeTwin, controller: Controller, reference: runner.Reference, duration: float,
               out_path: Path | str, *, fps: float = DEFAULT_FPS, camera: str = DEFAULT_CAMERA,
               size: tuple[int, int] = DEFAULT_SIZE, quality: str = DEFAULT_QUALITY,
               labels: Mapping[str, str] | None = None, initial_mean_force: float | None = None,
               overlay: bool = True, fallback: bool = True,
               progress: Callable[[float], None] | None = None, supervisor: Any = None,
               faults: Any = None) -> VideoInfo:
    """Run `controller` on `twin` tracking `reference` for `duration` s with
    :func:`hurex_mj.sim.runner.run` (from rest on the reference) and record it.

    Returns :class:`VideoInfo`; its ``log`` is the run's RunLog (the same run, so metrics
    can be taken from it). `labels` default to the controller's name; `initial_mean_force`
    (N) is the mean cable tension of the initial rest state, as for the runner (None: its
    default). `supervisor` and `faults` are the runner's; the overlay shows the
    supervisor's events from the tick they happen.
    """
    if labels is None:
        labels = {"controller": str(getattr(controller, "name", type(controller).__name__))}
    curve = reference_curve(reference, duration) if overlay else None
    recorder = VideoRecorder(twin, out_path, fps=fps, camera=camera, size=size, quality=quality, labels=labels,
                             duration=duration, reference_curve=curve, overlay=overlay, fallback=fallback)
    try:
        def on_tick(tw: KneeTwin, ref: Any) -> None:
            if supervisor is not None and supervisor.events:
                recorder.set_alert(supervisor.events)
            recorder.capture(tw, ref.angle)

        log = runner.run(twin, controller, reference, duration, initial_mean_force=initial_mean_force,
                         progress=progress, on_tick=on_tick, supervisor=supervisor, faults=faults)
    finally:
        info = recorder.close()
    return _with_log(info, log)


def record_scenario(scenario: Scenario | str | Path, controller_name: str | None, out_path: Path | str | None = None, *,
                    duration: float | None = None, **options: Any) -> VideoInfo:
    """Build and record one scenario (a :class:`hurex_mj.sim.scenario.Scenario`, a name or a
    path) with one controller (None: its first), as :func:`hurex_mj.sim.build.run_scenario`
    runs it; `options` go to :func:`record_run` (fps, camera, size, quality, ...).

    `out_path` defaults to ``<scenario>_<controller>.mp4``. A PhysicallyImpossibleState or a
    failed run (:class:`hurex_mj.sim.runner.RunFailed`) is re-raised with the scenario, the
    controller and the time (the video up to it is kept).
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    name = controller_name or scenario.run.controllers[0]
    setup = build(scenario, name, duration=duration)
    out = Path(out_path) if out_path is not None else Path(f"{scenario.name}_{name}.mp4")
    writable_file(out, "out")
    video_format(out)  # an unsupported extension is an error about `out`, before anything is rendered
    options.setdefault("labels", {"scenario": scenario.name, "controller": name})
    # Written under a temporary name, renamed when complete: `out` is the old file or the
    # whole new video, never a truncated one.
    tmp = out.with_name(f".tmp-{os.getpid()}-{out.name}")
    try:
        info = record_run(setup.twin, setup.controller, setup.reference, setup.duration, tmp,
                          initial_mean_force=setup.initial_mean_force, supervisor=setup.supervisor,
                          faults=setup.faults, **options)
    except BaseException as exc:
        kept = _keep_partial(tmp, out)
        if isinstance(exc, PhysicallyImpossibleState):
            raise exc.during(scenario.name, name, setup.twin.time).kept(str(kept) if kept else None) from exc
        if isinstance(exc, runner.RunFailed):
            raise exc.during(scenario.name, name).kept(str(kept) if kept else None) from exc
        raise
    final = out.with_suffix(info.path.suffix)  # a GIF fallback keeps its own extension
    os.chmod(info.path, file_mode())
    os.replace(info.path, final)
    return dataclasses.replace(info, path=final)


def _keep_partial(tmp: Path, out: Path) -> Path | None:
    """Move what was written of an unfinished video to ``<stem>_partial<ext>`` (None: nothing)."""
    kept = None
    for written in (tmp, tmp.with_suffix(".gif")):  # the GIF fallback of an MP4
        if written.exists():
            if written.stat().st_size > 0 and kept is None:
                kept = partial_name(out.with_suffix(written.suffix))
                os.replace(written, kept)
            else:
                written.unlink()
    return kept


def _with_log(info: VideoInfo, log) -> VideoInfo:
    values = {f.name: getattr(info, f.name) for f in fields(info)}
    values["log"] = log
    return VideoInfo(**values)
