"""One run of a scenario x controller and its files: log, metrics.json, figures, optionally a video.

| path (under the run's folder, ``<out>/<scenario>/<controller>/``) | content |
|---|---|
| `log.npz`, `log.csv` | the time series (:class:`hurex_mj.sim.runlog.RunLog`) |
| `metrics.json` | the run's metrics (:mod:`hurex_mj.analysis.metrics`), the supervisor's events (`events`, an empty list when there were none; `event_count`, `first_event_s`), its `set`, for a scenario with faults the fault figures (`fault`: :func:`hurex_mj.experiments.fault_checks.fault_figures`) and, with a video, its frame count and rendering speed |
| `*.png` | tracking, error, pressures, forces, duties (supervisor events marked on the time axis) |
| `video.mp4` | with a video: the run itself, rendered offscreen (:mod:`hurex_mj.video`) |

With a video, the run is simulated once, by :func:`hurex_mj.video.record_scenario`, and
its log gives the metrics and the figures (the frames are the states the metrics see).
A run is written into ``<controller>.partial/`` and swapped into place when complete, so
the run's folder is the old one or the complete new one. A run that hits a physically
impossible state keeps the video up to that moment as
``<controller>.partial/video_partial.mp4``; a run without the supervisor whose controller
fails (:class:`hurex_mj.sim.runner.RunFailed`) keeps its log up to the failure there
(``log.npz``, ``log.csv``) and the video so far.
"""

from __future__ import annotations

import dataclasses
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from hurex_mj.analysis import plots
from hurex_mj.analysis.records import controller_label
from hurex_mj.core.files import PARTIAL, atomic_write, refuse_links, replace_folder, staging_folder, write_json
from hurex_mj.experiments.fault_checks import fault_figures
from hurex_mj.experiments.record import run_record
from hurex_mj.physics.params import TwinParams
from hurex_mj.plant.model import compile_model
from hurex_mj.plant.twin import PhysicallyImpossibleState
from hurex_mj.sim.build import run_scenario
from hurex_mj.sim.runner import RunFailed
from hurex_mj.sim.scenario import load_scenario

#: Video defaults of ``hurex-mj paper --video`` (small and slow enough to render quickly).
VIDEO_SIZE = (480, 360)
VIDEO_FPS = 25.0
#: Camera of the report's videos.
VIDEO_CAMERA = "side"


def run_folder(out_dir: Path | str, scenario: str, controller: str) -> Path:
    """``<out_dir>/<scenario>/<controller>``, reached through no symbolic link below
    `out_dir`, its staging name ``<controller>.partial`` no link either (an InputError
    naming the link: :func:`hurex_mj.core.files.refuse_links`)."""
    folder = refuse_links(out_dir, Path(out_dir) / scenario / controller)
    refuse_links(out_dir, folder.with_name(folder.name + PARTIAL))
    return folder


def write_run(folder: Path | str, log: Any, record: dict[str, Any], title: str, figures: bool = True,
              files: dict[str, str] | None = None) -> dict[str, str]:
    """Write a run's log (npz, csv), metrics.json and figures into `folder`; returns the file
    names (after `files`, those already there, e.g. the video)."""
    folder = Path(folder)
    files = {**(files or {}), "log_npz": "log.npz", "log_csv": "log.csv", "metrics": "metrics.json"}
    atomic_write(folder / files["log_npz"], log.save_npz)
    atomic_write(folder / files["log_csv"], log.save_csv)
    if figures:
        for stem, path in plots.plot_run(log, folder, title, record.get("supply_pressure_bar")).items():
            files[stem] = path.name
    write_json(folder / files["metrics"], {**record, "files": files})
    return files


@dataclass(frozen=True)
class VideoSettings:
    """How ``run_paper(video=...)`` renders each run: (width, height) px, frames per second."""

    size: tuple[int, int] = VIDEO_SIZE
    fps: float = VIDEO_FPS
    camera: str = VIDEO_CAMERA


class VideoUnavailable(RuntimeError):
    """No offscreen OpenGL context: videos cannot be rendered here."""


def check_video(settings: VideoSettings) -> None:
    """Raise ValueError (naming size or fps and the allowed range) for settings the
    scene cannot render to MP4; :class:`VideoUnavailable` when no OpenGL context can be made."""
    from hurex_mj import video  # optional extra: Pillow and imageio-ffmpeg

    model, _ = compile_model(TwinParams())
    video.check_options(model, settings.fps, tuple(settings.size), settings.camera, "mp4")
    ok, why = video.gl_available()
    if not ok:
        raise VideoUnavailable(why)


def record_video(scenario: Any, controller: str, folder: Path, settings: VideoSettings, *,
                 duration: float | None = None, progress: Callable[[float], None] | None = None) -> tuple[Any, Path]:
    """Run `scenario` x `controller` once while rendering it into `folder`/video.mp4
    (written whole or not at all, :func:`hurex_mj.video.record_scenario`); returns
    (VideoInfo, path). A PhysicallyImpossibleState is re-raised naming the scenario, the
    controller, the time and `folder`/video_partial.mp4, the frames up to it."""
    from hurex_mj import video  # optional extra: Pillow and imageio-ffmpeg

    info = video.record_scenario(scenario, controller, folder / "video.mp4", duration=duration,
                                 size=tuple(settings.size), fps=settings.fps, camera=settings.camera,
                                 progress=progress)
    return info, info.path


def execute(scenario_spec: str, controller: str, out_dir: Path | str, *, duration: float | None = None,
            figures: bool = True, progress: Callable[[float], None] | None = None,
            video: VideoSettings | None = None, set_name: str | None = None,
            backend: str | None = None) -> dict[str, Any]:
    """Load, run, measure and write one scenario x controller; returns the metrics record.

    With `video` the run is simulated once, while rendering `video.mp4` into the run's
    folder, and the metrics and figures come from that run's log. `set_name` ("paper" or
    "extended"; default from the scenario's tags) is recorded as `set`.
    `backend` overrides the scenario's ``[run] backend``.
    Raises the run's error (ScenarioError, PhysicallyImpossibleState, ...) unchanged, but a
    :class:`~hurex_mj.sim.runner.RunFailed`, whose log is written to ``<controller>.partial/``
    and which is re-raised naming the scenario, the controller and that folder.
    """
    out_dir = Path(out_dir)
    scenario = load_scenario(scenario_spec)
    if backend is not None:
        scenario = dataclasses.replace(scenario, run=dataclasses.replace(scenario.run, backend=backend))
    folder = run_folder(out_dir, scenario.name, controller)
    # Everything is written into <controller>.partial and swapped in when complete: the
    # run's folder is the old one or the whole new one, and what an interrupted or failed
    # run left (a partial video) stays under the .partial name.
    staging = staging_folder(folder)
    try:
        record = _measure_and_write(scenario, controller, out_dir, folder, staging, duration, figures, progress,
                                    video, set_name)
    except RunFailed as exc:  # a failed run: what it simulated is kept beside the old result
        if exc.log is not None:
            atomic_write(staging / "log.npz", exc.log.save_npz)
            atomic_write(staging / "log.csv", exc.log.save_csv)
        raise exc.during(scenario.name, controller).kept(str(staging) if any(staging.iterdir()) else None) from exc
    except BaseException:
        if not any(staging.iterdir()):
            staging.rmdir()
        raise
    replace_folder(staging, folder)
    return record


def _measure_and_write(scenario: Any, controller: str, out_dir: Path, folder: Path, staging: Path,
                       duration: float | None, figures: bool, progress: Callable[[float], None] | None,
                       video: VideoSettings | None, set_name: str | None) -> dict[str, Any]:
    files: dict[str, str] = {}
    tic = time.perf_counter()
    if video is None:
        log, info = run_scenario(scenario, controller, duration=duration, progress=progress), None
    else:
        info, video_path = record_video(scenario, controller, staging, video, duration=duration, progress=progress)
        log = info.log
        files["video"] = video_path.name
    wall = time.perf_counter() - tic
    record = {**run_record(log, scenario, controller, set_name), "wall_s": wall}
    if scenario.faults:
        record["fault"] = fault_figures(log, scenario)
    if info is not None:
        record.update({"video_file": files["video"], "video_format": info.format, "video_frames": int(info.frames),
                       "video_fps": float(info.fps), "video_size": f"{info.size[0]}x{info.size[1]}",
                       "video_render_fps": float(info.render_fps), "video_render_s": float(info.render_seconds),
                       "video_encode_s": float(info.encode_seconds), "video_fallback": info.fallback})
    title = f"{scenario.name}, {controller_label(controller)}"
    record["folder"] = str(folder.relative_to(out_dir)) if folder.is_relative_to(out_dir) else str(folder)
    record["files"] = write_run(staging, log, record, title, figures, files)
    return record


@dataclass(frozen=True)
class Job:
    """One scenario x controller run for a worker process (plain, picklable values)."""

    scenario: str
    name: str
    controller: str
    out_dir: str
    duration: float | None = None
    figures: bool = True
    set_name: str | None = None
    video: VideoSettings | None = None
    backend: str | None = None


def run_job(job: Job) -> dict[str, Any]:
    """Worker entry: never raises; returns {"ok": record} or {"error": ...} with the failure."""
    tic = time.perf_counter()
    try:
        return {"ok": execute(job.scenario, job.controller, job.out_dir, duration=job.duration,
                              figures=job.figures, video=job.video, set_name=job.set_name, backend=job.backend)}
    except Exception as exc:  # reported by the parent, which decides the exit status
        return {"error": {"scenario": job.name, "controller": job.controller, "set": job.set_name,
                          "type": type(exc).__name__, "message": str(exc),
                          "physically_impossible": isinstance(exc, PhysicallyImpossibleState),
                          "failed_run": isinstance(exc, (PhysicallyImpossibleState, RunFailed)),
                          "wall_s": time.perf_counter() - tic, "traceback": traceback.format_exc()}}




__all__ = ["VIDEO_SIZE", "VIDEO_FPS", "VIDEO_CAMERA", "VideoSettings", "VideoUnavailable", "check_video",
           "record_video", "run_folder", "write_run", "execute", "Job", "run_job"]
