"""The paper's experiment set and the extended set, run with every controller, and the
per-run output files.

:data:`PAPER_SET` lists the shipped scenarios of section 5 of the paper (Figs 6-11) plus
the external torque disturbance; :data:`EXTENDED_SET` goes beyond the paper (a step, a
chirp, the gait trainer at several speeds, a patient knee with and without spasticity).
:func:`run_paper` runs the chosen sets (``sets`` "paper", "extended" or "all", the paper
set first) with both controllers (optionally in worker processes), writing every run's
files as soon as it finishes:

| path (under the output folder) | content |
|---|---|
| `<scenario>/<controller>/log.npz`, `log.csv` | the time series (:class:`hurex_mj.sim.runner.RunLog`) |
| `<scenario>/<controller>/metrics.json` | the run's metrics (:mod:`hurex_mj.analysis.metrics`), its `set` and, with a video, its frame count and rendering speed |
| `<scenario>/<controller>/*.png` | tracking, error, pressures, forces, duties |
| `<scenario>/<controller>/video.mp4` | with ``video``: the run itself, rendered offscreen (:mod:`hurex_mj.video.legacy`) |
| `<scenario>/comparison.png` | the controllers side by side |
| `saturation_<set>.png` | valve saturation and the PMA pressure range against the supply, every run of the set |
| `metrics.json` | list of every finished run's record (rewritten after each run) |
| `failures.json` | runs that raised, with the error and traceback (an empty list when none did) |
| `REPORT.md` | tables, targets, figures, videos, parameters, scenario files, versions |

With a video, the run is simulated once, by :func:`hurex_mj.video.legacy.record_scenario`, and
its log gives the metrics and the figures (the frames are the states the metrics see).

Every file is written atomically (temporary file + rename): an interrupted or failing
run never corrupts files already written. A run that hits a physically impossible state
keeps the video up to that moment as `video_partial.mp4` beside where `video.mp4` would be.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence, TextIO

from hurex_mj.core.files import atomic_write, file_mode


def json_safe(record: dict[str, Any]) -> dict[str, Any]:
    """:func:`hurex_mj.analysis.metrics.json_safe` (imported on use: this module loads without MuJoCo,
    so the command line can read its constants cheaply)."""
    from hurex_mj.analysis.metrics import json_safe as safe

    return safe(record)


@dataclass(frozen=True)
class PaperEntry:
    """One scenario of the paper set and its role in the targets (what it reproduces is
    the scenario file's `figure`)."""

    scenario: str
    role: str


PAPER_SET: tuple[PaperEntry, ...] = (
    PaperEntry("nominal_sine", "nominal"),
    PaperEntry("sine_position_noise", "noise"),
    PaperEntry("shank_mass_plus50", "robustness"),
    PaperEntry("shank_mass_minus50", "robustness"),
    PaperEntry("friction_plus50", "robustness"),
    PaperEntry("friction_minus50", "robustness"),
    PaperEntry("torque_disturbance", "disturbance"),
)
PAPER_CONTROLLERS = ("pid", "ff_pid")

#: Beyond the paper: run after the paper set by ``hurex-mj paper`` (REPORT.md section
#: "Beyond the paper: gait trainer and patient"); no targets apply.
EXTENDED_SET: tuple[str, ...] = ("step_response", "chirp", "gait_walking", "gait_trainer_4s", "gait_slow_16s",
                                 "gait_patient", "gait_spastic")
#: The values of ``sets`` / ``--set``.
SET_CHOICES = ("paper", "extended", "all")
#: (with spasticity, without): the report gives the RMSE ratio of the pair per controller.
SPASTICITY_PAIR = ("gait_spastic", "gait_patient")

#: Video defaults of ``hurex-mj paper --video`` (small and slow enough to render quickly).
VIDEO_SIZE = (480, 360)
VIDEO_FPS = 25.0
#: Camera of the report's videos.
VIDEO_CAMERA = "side"


def set_of(name: str) -> str:
    """The set of a scenario: "paper" for one of :data:`PAPER_SET`, else "extended"."""
    return "paper" if name in {e.scenario for e in PAPER_SET} else "extended"


def set_scenarios(sets: str = "all") -> list[str]:
    """The scenario names of a set choice ("paper", "extended" or "all": paper first)."""
    if sets not in SET_CHOICES:
        raise ValueError(f"set = {sets!r} is not one of the allowed values: {', '.join(SET_CHOICES)}")
    names = [e.scenario for e in PAPER_SET] if sets in ("paper", "all") else []
    return names + (list(EXTENDED_SET) if sets in ("extended", "all") else [])


# ---------------------------------------------------------------------------------------------
# Atomic files
# ---------------------------------------------------------------------------------------------

# file_mode and atomic_write live in hurex_mj.core.files (shared with the figures).


def write_text(path: Path | str, text: str) -> Path:
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_json(path: Path | str, value: Any) -> Path:
    return write_text(path, json.dumps(value, indent=2, allow_nan=False) + "\n")


# ---------------------------------------------------------------------------------------------
# One run and its files
# ---------------------------------------------------------------------------------------------

def run_folder(out_dir: Path | str, scenario: str, controller: str) -> Path:
    return Path(out_dir) / scenario / controller


def write_run(folder: Path | str, log: Any, record: dict[str, Any], title: str, figures: bool = True,
              files: dict[str, str] | None = None) -> dict[str, str]:
    """Write a run's log (npz, csv), metrics.json and figures into `folder`; returns the file
    names (after `files`, those already there, e.g. the video)."""
    from hurex_mj.analysis import plots

    folder = Path(folder)
    files = {**(files or {}), "log_npz": "log.npz", "log_csv": "log.csv", "metrics": "metrics.json"}
    atomic_write(folder / files["log_npz"], log.save_npz)
    atomic_write(folder / files["log_csv"], log.save_csv)
    if figures:
        for stem, path in plots.plot_run(log, folder, title, record.get("supply_pressure_bar")).items():
            files[stem] = path.name
    write_json(folder / files["metrics"], json_safe({**record, "files": files}))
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
    from hurex_mj.video import legacy as video
    from hurex_mj.plant.model import compile_model
    from hurex_mj.physics.params import TwinParams

    model, _ = compile_model(TwinParams())
    video.check_options(model, settings.fps, tuple(settings.size), settings.camera, "mp4")
    ok, why = video.gl_available()
    if not ok:
        raise VideoUnavailable(why)


def record_video(scenario: Any, controller: str, folder: Path, settings: VideoSettings, *,
                 duration: float | None = None, progress: Callable[[float], None] | None = None) -> tuple[Any, Path]:
    """Run `scenario` x `controller` once while rendering it into `folder`/video.mp4
    (atomically: a temporary file renamed when complete); returns (VideoInfo, path).

    A PhysicallyImpossibleState is re-raised (naming scenario, controller and time) after
    the frames up to it are kept as `folder`/video_partial.<ext>.
    """
    from hurex_mj.video import legacy as video
    from hurex_mj.plant.twin import PhysicallyImpossibleState

    folder.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=".tmp-", suffix="-video.mp4", dir=folder)
    os.close(fd)
    tmp = Path(name)
    candidates = (tmp, tmp.with_suffix(".gif"))  # the recorder falls back to GIF without ffmpeg
    try:
        info = video.record_scenario(scenario, controller, tmp, duration=duration, size=tuple(settings.size),
                                     fps=settings.fps, camera=settings.camera, progress=progress)
    except PhysicallyImpossibleState as exc:
        message = str(exc).split(" (the video up to that moment is in ", 1)[0]
        kept = None
        for partial_tmp in candidates:
            if kept is None and partial_tmp.exists() and partial_tmp.stat().st_size > 0:
                kept = folder / f"video_partial{partial_tmp.suffix}"
                os.chmod(partial_tmp, file_mode())
                os.replace(partial_tmp, kept)
            partial_tmp.unlink(missing_ok=True)
        message += f" (the video up to that moment is in {kept})" if kept else " (no video frame was kept)"
        raise PhysicallyImpossibleState(message) from exc
    except BaseException:
        for leftover in candidates:
            leftover.unlink(missing_ok=True)
        raise
    final = folder / f"video.{info.format}"
    os.chmod(info.path, file_mode())
    os.replace(info.path, final)
    for leftover in candidates:
        leftover.unlink(missing_ok=True)
    return info, final


def execute(scenario_spec: str, controller: str, out_dir: Path | str, *, duration: float | None = None,
            figures: bool = True, progress: Callable[[float], None] | None = None,
            video: VideoSettings | None = None, set_name: str | None = None) -> dict[str, Any]:
    """Load, run, measure and write one scenario x controller; returns the metrics record.

    With `video` the run is simulated once, while rendering `video.mp4` into the run's
    folder, and the metrics and figures come from that run's log. `set_name` ("paper" or
    "extended"; default from the scenario's name, :func:`set_of`) is recorded as `set`.
    Raises the run's error (ScenarioError, PhysicallyImpossibleState, ...) unchanged.
    """
    from hurex_mj.analysis.metrics import compute_metrics
    from hurex_mj.analysis.plots import controller_label
    from hurex_mj.sim.scenario import load_scenario, run_scenario

    out_dir = Path(out_dir)
    scenario = load_scenario(scenario_spec)
    folder = run_folder(out_dir, scenario.name, controller)
    files: dict[str, str] = {}
    tic = time.perf_counter()
    if video is None:
        log, info = run_scenario(scenario, controller, duration=duration, progress=progress), None
    else:
        info, video_path = record_video(scenario, controller, folder, video, duration=duration, progress=progress)
        log = info.log
        files["video"] = video_path.name
    wall = time.perf_counter() - tic
    record = {"set": set_name or set_of(scenario.name),
              **compute_metrics(log, scenario.plant.supply_pressure_bar, scenario=scenario.name, controller=controller),
              "valve_area_max_m2": float(scenario.plant.valve_area_max),
              "wall_s": wall}
    record = {"scenario": record.pop("scenario"), "controller": record.pop("controller"), **record}
    if info is not None:
        record.update({"video_file": files["video"], "video_format": info.format, "video_frames": int(info.frames),
                       "video_fps": float(info.fps), "video_size": f"{info.size[0]}x{info.size[1]}",
                       "video_render_fps": float(info.render_fps), "video_render_s": float(info.render_seconds),
                       "video_encode_s": float(info.encode_seconds), "video_fallback": info.fallback})
    title = f"{scenario.name}, {controller_label(controller)}"
    record["folder"] = str(folder.relative_to(out_dir)) if folder.is_relative_to(out_dir) else str(folder)
    record["files"] = write_run(folder, log, record, title, figures, files)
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


def run_job(job: Job) -> dict[str, Any]:
    """Worker entry: never raises; returns {"ok": record} or {"error": ...} with the failure."""
    from hurex_mj.plant.twin import PhysicallyImpossibleState

    tic = time.perf_counter()
    try:
        return {"ok": execute(job.scenario, job.controller, job.out_dir, duration=job.duration, figures=job.figures,
                              video=job.video, set_name=job.set_name)}
    except Exception as exc:  # reported by the parent, which decides the exit status
        return {"error": {"scenario": job.name, "controller": job.controller, "set": job.set_name,
                          "type": type(exc).__name__, "message": str(exc),
                          "physically_impossible": isinstance(exc, PhysicallyImpossibleState),
                          "wall_s": time.perf_counter() - tic, "traceback": traceback.format_exc()}}


# ---------------------------------------------------------------------------------------------
# The paper set
# ---------------------------------------------------------------------------------------------

@dataclass
class PaperResult:
    """What :func:`run_paper` produced (mutable while the set runs, then returned)."""

    out_dir: Path
    records: list[dict[str, Any]] = field(default_factory=list)
    failures: list[dict[str, Any]] = field(default_factory=list)
    elapsed_s: float = 0.0
    report: Path | None = None
    #: scenario name -> "paper" or "extended"
    sets: dict[str, str] = field(default_factory=dict)
    video: VideoSettings | None = None

    @property
    def exit_code(self) -> int:
        if any(f["physically_impossible"] for f in self.failures):
            return 3
        return 1 if self.failures else 0


def paper_jobs(scenarios: Sequence[Any], controllers: Sequence[str], out_dir: Path, duration: float | None,
               figures: bool = True, sets: dict[str, str] | None = None,
               video: VideoSettings | None = None) -> list[Job]:
    """One job per scenario (a loaded Scenario) x controller."""
    sets = sets or {}
    return [Job(str(s.source), s.name, c, str(out_dir), duration, figures, sets.get(s.name, set_of(s.name)), video)
            for s in scenarios for c in controllers]


def select_scenarios(sets: str | None = None, scenarios: Sequence[str] | None = None) -> list[str]:
    """The scenarios to run: `scenarios` when given (names or paths, restricted to the set
    `sets` when that is given too), else every scenario of `sets` (default "all").

    ValueError when `sets` is not an allowed value, or a listed shipped scenario belongs to
    the other set.
    """
    if scenarios is None:
        return set_scenarios(sets or "all")
    if sets is None or sets == "all":
        return list(scenarios)
    allowed = set_scenarios(sets)
    for spec in scenarios:
        name = Path(spec).stem
        if name not in allowed and name in set_scenarios("all"):
            raise ValueError(f"scenario {name!r} is not in set {sets!r}; that set has: {', '.join(allowed)}")
    return list(scenarios)


def earlier_records(path: Path, rerun: set[tuple[str, str]]) -> list[dict[str, Any]]:
    """Records of an earlier metrics.json in the same folder that this run does not redo,
    so running a subset into a folder keeps the other results (their run folders stay too).
    An unreadable file is left out of the merge (and overwritten), not an error."""
    try:
        previous = json.loads(path.read_text())
    except (OSError, ValueError):
        return []
    if not isinstance(previous, list):
        return []
    return [r for r in previous if isinstance(r, dict)
            and (r.get("scenario"), r.get("controller")) not in rerun]


def run_paper(out_dir: Path | str, *, duration: float | None = None, workers: int = 1,
              scenarios: Sequence[str] | None = None, controllers: Sequence[str] = PAPER_CONTROLLERS,
              figures: bool = True, command: str = "", stream: TextIO | None = sys.stderr,
              sets: str | None = None, video: VideoSettings | None = None) -> PaperResult:
    """Run the paper set and the extended set (`sets`: "paper", "extended" or "all", the
    default; or `scenarios`, see :func:`select_scenarios`) with `controllers`; write every
    run, metrics.json and REPORT.md.

    Every scenario file is loaded (validated) before anything runs, so a bad file fails
    at once; so do bad `video` settings (ValueError) and, with `video`, a machine where no
    OpenGL context can be made (:class:`VideoUnavailable`). Worker processes inherit
    ``MUJOCO_GL`` (set to "egl" here when unset; MuJoCo reads it when first imported, so
    library users set it before importing MuJoCo). Progress goes to `stream`, one line per
    finished run with its wall time.
    """
    from hurex_mj.analysis import report
    from hurex_mj.sim.scenario import load_scenario

    out_dir = Path(out_dir)
    names = select_scenarios(sets, scenarios)
    loaded = [load_scenario(name) for name in names]
    set_names = {s.name: set_of(s.name) for s in loaded}
    loaded = ([s for s in loaded if set_names[s.name] == "paper"]
              + [s for s in loaded if set_names[s.name] != "paper"])  # the paper set first
    if video is not None:
        os.environ.setdefault("MUJOCO_GL", "egl")  # inherited by the spawned workers
        check_video(video)
    jobs = paper_jobs(loaded, controllers, out_dir, duration, figures, set_names, video)
    earlier = earlier_records(out_dir / "metrics.json", {(s.name, c) for s in loaded for c in controllers})
    result = PaperResult(out_dir, sets=set_names, video=video)
    started = time.time()
    tic = time.perf_counter()
    counts = ", ".join(f"{sum(1 for v in set_names.values() if v == k)} {k}" for k in ("paper", "extended")
                       if k in set_names.values())
    _say(stream, f"hurex-mj paper: {len(jobs)} runs ({len(loaded)} scenarios: {counts}; x {len(controllers)} "
                 f"controllers), {workers} worker(s){', with video' if video else ''}, output in {out_dir}")
    for k, outcome in enumerate(_outcomes(jobs, workers), start=1):
        _collect(result, outcome, [s.name for s in loaded], controllers)
        _say(stream, f"[{k}/{len(jobs)}] {_summary(outcome)} (total {time.perf_counter() - tic:.1f} s)")
        write_json(out_dir / "metrics.json", earlier + [json_safe(r) for r in result.records])
        write_json(out_dir / "failures.json", result.failures)
    if figures:
        report.write_comparisons(out_dir, loaded, controllers, result.records)
        report.write_saturation_figures(out_dir, loaded, controllers, result.records, set_names)
    result.elapsed_s = time.perf_counter() - tic
    result.report = report.write_report(out_dir, loaded, controllers, result, duration=duration,
                                        command=command, started=started)
    _say(stream, f"done in {result.elapsed_s:.1f} s: {len(result.records)} runs ok, {len(result.failures)} failed; "
                 f"report {result.report}")
    return result


def _outcomes(jobs: list[Job], workers: int) -> Iterable[dict[str, Any]]:
    if workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            yield run_job(job)
        return
    context = multiprocessing.get_context("spawn")
    with context.Pool(processes=min(workers, len(jobs))) as pool:
        yield from pool.imap_unordered(run_job, jobs)


def _collect(result: PaperResult, outcome: dict[str, Any], names: list[str], controllers: Sequence[str]) -> None:
    if "ok" in outcome:
        result.records.append(outcome["ok"])
    else:
        result.failures.append(outcome["error"])
    order = {(n, c): (i, j) for i, n in enumerate(names) for j, c in enumerate(controllers)}
    result.records.sort(key=lambda r: order.get((r["scenario"], r["controller"]), (math.inf, math.inf)))


def _summary(outcome: dict[str, Any]) -> str:
    if "ok" in outcome:
        r = outcome["ok"]
        text = (f"{r['scenario']} / {r['controller']}: RMSE {r['rmse_deg']:.4f} deg, max {r['max_abs_error_deg']:.4f} deg, "
                f"air {r['air_used_g']:.2f} g, saturated {100.0 * r['duty_saturation_fraction']:.0f} %, {r['wall_s']:.1f} s")
        if "video_frames" in r:
            text += f", video {r['video_frames']} frames at {r['video_render_fps']:.0f} frames/s"
        return text
    e = outcome["error"]
    return f"{e['scenario']} / {e['controller']}: FAILED ({e['type']}): {e['message']}"


def _say(stream: TextIO | None, line: str) -> None:
    if stream is not None:
        print(line, file=stream, flush=True)


# ---------------------------------------------------------------------------------------------
# Targets (issue section 6)
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class TargetResult:
    """One target: what is required, what was measured, and whether it holds (None: no data)."""

    target: str
    required: str
    measured: str
    passed: bool | None


def _index(records: Iterable[dict[str, Any]]) -> dict[tuple[str, str], dict[str, Any]]:
    return {(r["scenario"], r["controller"]): r for r in records}


def evaluate_targets(records: Sequence[dict[str, Any]], scenarios: Sequence[str] | None = None,
                     tick_limit_us: float = 100.0) -> list[TargetResult]:
    """The issue's targets, checked against the records of `scenarios` (default: the paper
    set; records of other scenarios, e.g. the extended set, are ignored; missing runs give
    passed=None)."""
    names = list(scenarios) if scenarios is not None else [e.scenario for e in PAPER_SET]
    records = [r for r in records if r["scenario"] in names]
    by = _index(records)
    roles = {e.scenario: e.role for e in PAPER_SET}
    results = [_beats(by, s) for s in names]
    results.append(_rmse_limit(by, "nominal_sine", 0.05))
    results += [_rmse_limit(by, s, 0.3) for s in names if roles.get(s) == "robustness"]
    results.append(_rmse_limit(by, "sine_position_noise", 0.15))
    results.append(_pid_ratio(by))
    results += [_air_le(by, s) for s in names]
    results.append(_noise_air(by))
    results += [_tick(records, c, tick_limit_us) for c in PAPER_CONTROLLERS]
    return results


def _get(by: dict, scenario: str, controller: str, key: str) -> float | None:
    value = by.get((scenario, controller), {}).get(key)
    return None if value is None or (isinstance(value, float) and not math.isfinite(value)) else float(value)


def _beats(by: dict, s: str) -> TargetResult:
    pid, ff = _get(by, s, "pid", "rmse_deg"), _get(by, s, "ff_pid", "rmse_deg")
    ok = None if pid is None or ff is None else ff < pid
    measured = "missing" if ok is None else f"FF+PID {ff:.4f} vs PID {pid:.4f} deg"
    return TargetResult(f"{s}: FF+PID beats PID on RMSE", "FF+PID < PID", measured, ok)


def _rmse_limit(by: dict, s: str, limit: float) -> TargetResult:
    ff = _get(by, s, "ff_pid", "rmse_deg")
    return TargetResult(f"{s}: FF+PID RMSE", f"<= {limit:g} deg",
                        "missing" if ff is None else f"{ff:.4f} deg", None if ff is None else ff <= limit)


def _pid_ratio(by: dict) -> TargetResult:
    pid, ff = _get(by, "nominal_sine", "pid", "rmse_deg"), _get(by, "nominal_sine", "ff_pid", "rmse_deg")
    if pid is None or ff is None:
        return TargetResult("nominal_sine: PID RMSE / FF+PID RMSE", ">= 3", "missing", None)
    ratio = pid / ff if ff > 0 else math.inf
    return TargetResult("nominal_sine: PID RMSE / FF+PID RMSE (same feedback gains)", ">= 3", f"{ratio:.1f}", ratio >= 3.0)


def _air_le(by: dict, s: str) -> TargetResult:
    pid, ff = _get(by, s, "pid", "air_used_g"), _get(by, s, "ff_pid", "air_used_g")
    ok = None if pid is None or ff is None else ff <= pid
    measured = "missing" if ok is None else f"FF+PID {ff:.3f} g vs PID {pid:.3f} g"
    return TargetResult(f"{s}: FF+PID air <= PID air", "FF+PID <= PID", measured, ok)


def _noise_air(by: dict) -> TargetResult:
    noisy, clean = _get(by, "sine_position_noise", "ff_pid", "air_used_g"), _get(by, "nominal_sine", "ff_pid", "air_used_g")
    if noisy is None or clean is None:
        return TargetResult("sine_position_noise: FF+PID air / its noiseless run", "<= 2", "missing", None)
    ratio = noisy / clean if clean > 0 else math.inf
    return TargetResult("sine_position_noise: FF+PID air / its noiseless run (nominal_sine)", "<= 2",
                        f"{ratio:.2f} ({noisy:.3f} g / {clean:.3f} g)", ratio <= 2.0)


def _tick(records: Sequence[dict[str, Any]], controller: str, limit: float) -> TargetResult:
    ticks = [r["tick_mean_us"] for r in records if r["controller"] == controller]
    if not ticks:
        return TargetResult(f"{controller}: controller tick (mean per run, worst run)", f"<= {limit:g} us", "missing", None)
    worst = max(ticks)
    own = [r for r in records if r["controller"] == controller]
    median = max((r["tick_median_us"] for r in own if "tick_median_us" in r), default=math.nan)
    p99 = max(r["tick_p99_us"] for r in own)
    return TargetResult(f"{controller}: controller tick (mean per run, worst run)", f"<= {limit:g} us",
                        f"{worst:.1f} us (worst run median {median:.1f} us, p99 {p99:.1f} us)", worst <= limit)
