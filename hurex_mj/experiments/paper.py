"""``hurex-mj paper``: run the chosen sets with every controller, write metrics.json and REPORT.md.

| path (under the output folder) | content |
|---|---|
| `<scenario>/<controller>/...` | each run's files (:mod:`hurex_mj.experiments.runs`) |
| `<scenario>/comparison.png` | the controllers side by side |
| `saturation_<set>.png` | valve saturation and the PMA pressure range against the supply, every run of the set |
| `metrics.json` | list of every finished run's record (rewritten after each run), with its supervisor events |
| `failures.json` | runs that raised, with the error and traceback (an empty list when none did) |
| `REPORT.md` | tables, targets, figures, videos, parameters, scenario files, versions |

Every file is written atomically: an interrupted or failing run never corrupts files
already written. The runs go to :mod:`hurex_mj.experiments.worker_pool`, and metrics.json
is rewritten as each run's record comes back, so an interrupted paper keeps every run
that finished.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence, TextIO

from hurex_mj.analysis import report
from hurex_mj.analysis.claims import ACCURATE_DEG, ROBUST_DEG
from hurex_mj.analysis.plots import plot_gain_study
from hurex_mj.analysis.records import index_runs
from hurex_mj.analysis.targets import PAPER_CONTROLLERS
from hurex_mj.core.fields import InputError
from hurex_mj.core.files import writable_folder, write_json
from hurex_mj.experiments import gain_study
from hurex_mj.experiments.runs import Job, VideoSettings, check_video, run_folder, run_job
from hurex_mj.experiments.sets import select_scenarios
from hurex_mj.experiments.worker_pool import as_finished, check_workers
from hurex_mj.sim.scenario import load_scenario


@dataclass
class PaperResult:
    """What :func:`run_paper` produced (mutable while the set runs, then returned)."""

    out_dir: Path
    records: list[dict[str, Any]] = field(default_factory=list)
    failures: list[dict[str, Any]] = field(default_factory=list)
    elapsed_s: float = 0.0
    report: Path | None = None
    #: scenario name -> "paper", "extended" or "faults"
    sets: dict[str, str] = field(default_factory=dict)
    video: VideoSettings | None = None
    #: Earlier records of the output folder's metrics.json kept because this run did not redo them.
    kept_earlier: int = 0
    #: The gain study's rows (:func:`hurex_mj.experiments.gain_study.summarise`), when it ran.
    gain_study: list[dict[str, Any]] = field(default_factory=list)

    @property
    def exit_code(self) -> int:
        if any(f["physically_impossible"] or f.get("failed_run") for f in self.failures):
            return 3
        return 1 if self.failures else 0


def paper_jobs(scenarios: Sequence[Any], controllers: Sequence[str], out_dir: Path, duration: float | None,
               figures: bool = True, sets: dict[str, str] | None = None,
               video: VideoSettings | None = None, backend: str | None = None) -> list[Job]:
    """One job per scenario (a loaded Scenario) x controller."""
    sets = sets or {}
    return [Job(str(s.source), s.name, c, str(out_dir), duration, figures, sets.get(s.name, s.set_name), video,
                backend) for s in scenarios for c in controllers]


#: The default progress stream of :func:`run_paper`: sys.stderr at the time of the call.
STDERR = object()


def earlier_records(path: Path, stream: TextIO | None = None) -> list[dict[str, Any]]:
    """The records of an earlier metrics.json in the output folder, kept until their run is
    redone (so an interrupted or partial re-run loses none). A file that cannot be read as
    a list of records is moved aside, never deleted, and the move is reported."""
    if not path.exists():
        return []
    try:
        previous = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(previous, list) or not all(isinstance(r, dict) and "scenario" in r and "controller" in r
                                                     for r in previous):
            raise ValueError("not a list of run records")
    except (OSError, ValueError) as exc:
        stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
        aside = path.with_name(f"{path.stem}.unreadable-{stamp}{path.suffix}")
        os.replace(path, aside)
        _say(stream, f"warning: the earlier {path} could not be read ({exc}); it is kept as {aside}")
        return []
    return previous


def merged_records(earlier: Sequence[dict[str, Any]], new: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """`new` records, after the earlier ones whose run they do not redo."""
    redone = set(index_runs(new))
    return [r for r in earlier if (r["scenario"], r["controller"]) not in redone] + list(new)


def _reject_name_clashes(scenarios: Sequence[Any]) -> None:
    """InputError when two scenarios share a name: their runs would share an output folder."""
    seen: dict[str, Any] = {}
    for s in scenarios:
        if s.name in seen:
            raise InputError(f"scenarios {seen[s.name].source} and {s.source} are both named {s.name!r}: their "
                             "results would overwrite each other; give one a different `name`")
        seen[s.name] = s


def run_paper(out_dir: Path | str, *, duration: float | None = None, workers: int = 1,
              scenarios: Sequence[str] | None = None, controllers: Sequence[str] = PAPER_CONTROLLERS,
              figures: bool = True, command: str = "", stream: TextIO | None | object = STDERR,
              sets: str | None = None, video: VideoSettings | None = None,
              with_gain_study: bool = True, backend: str | None = None) -> PaperResult:
    """Run the paper set and the extended set (`sets`: "paper", "extended" or "all", the
    default, or "faults", the fault set; or `scenarios`, see :func:`select_scenarios`) with
    `controllers`; write every run, metrics.json and REPORT.md (with the fault set's table
    when fault scenarios ran).

    Every scenario file is loaded (validated) before anything runs, so a bad file fails
    at once; so do bad `video` settings (ValueError) and, with `video`, a machine where no
    OpenGL context can be made (:class:`VideoUnavailable`). Worker processes inherit
    ``MUJOCO_GL``: the ``hurex-mj`` command sets it to "egl" when unset; library users set
    it before importing MuJoCo (MuJoCo reads it when first imported). Progress goes to
    `stream` (default: standard error; None: nowhere), one line per finished run with its
    wall time. `backend` overrides every scenario's ``[run] backend``.
    """
    out_dir = Path(out_dir)
    if stream is STDERR:  # looked up now: sys.stderr may have been replaced since import
        stream = sys.stderr
    workers = check_workers(workers)
    names = select_scenarios(sets, scenarios)
    loaded = [load_scenario(name) for name in names]
    _reject_name_clashes(loaded)
    set_names = {s.name: s.set_name for s in loaded}
    loaded = ([s for s in loaded if set_names[s.name] == "paper"]
              + [s for s in loaded if set_names[s.name] != "paper"])  # the paper set first
    if video is not None:
        check_video(video)
    writable_folder(out_dir, "out")  # after every check of the input, before anything runs
    for scenario in loaded:  # a run's folder is reached through no link (it would replace files elsewhere)
        for controller in controllers:
            run_folder(out_dir, scenario.name, controller)
    jobs = paper_jobs(loaded, controllers, out_dir, duration, figures, set_names, video, backend)
    earlier = earlier_records(out_dir / "metrics.json", stream)
    result = PaperResult(out_dir, sets=set_names, video=video)
    started = time.time()
    tic = time.perf_counter()
    counts = ", ".join(f"{sum(1 for v in set_names.values() if v == k)} {k}" for k in ("paper", "extended", "faults")
                       if k in set_names.values())
    _say(stream, f"hurex-mj paper: {len(jobs)} runs ({len(loaded)} scenarios: {counts}; x {len(controllers)} "
                 f"controllers), {workers} worker(s){', with video' if video else ''}, output in {out_dir}")
    for k, outcome in enumerate(as_finished(run_job, jobs, workers), start=1):
        _collect(result, outcome, [s.name for s in loaded], controllers)
        _say(stream, f"[{k}/{len(jobs)}] {_summary(outcome)} (total {time.perf_counter() - tic:.1f} s)")
        merged = merged_records(earlier, result.records)
        result.kept_earlier = len(merged) - len(result.records)
        write_json(out_dir / "metrics.json", merged)
        write_json(out_dir / "failures.json", result.failures)
    if figures:
        report.write_comparisons(out_dir, loaded, controllers, result.records)
        report.write_saturation_figures(out_dir, loaded, controllers, result.records, set_names)
    result.elapsed_s = time.perf_counter() - tic
    # The report of the runs first, so an interrupted or failing gain study leaves a report
    # that matches metrics.json; then again with the study.
    result.report = report.write_report(out_dir, loaded, controllers, result, duration=duration,
                                        command=command, started=started)
    if with_gain_study and _run_gain_study(result, loaded, duration, workers, figures, stream):
        result.elapsed_s = time.perf_counter() - tic
        result.report = report.write_report(out_dir, loaded, controllers, result, duration=duration,
                                            command=command, started=started)
    _say(stream, f"done in {result.elapsed_s:.1f} s: {len(result.records)} runs ok, {len(result.failures)} failed; "
                 f"report {result.report}")
    return result


def _run_gain_study(result: PaperResult, loaded: Sequence[Any], duration: float | None, workers: int,
                    figures: bool, stream: TextIO | None) -> bool:
    """The noise claim's gain study, when the paper set's nominal, noise and robustness runs
    all succeeded; the 1x runs are the paper records themselves. False when it did not run
    (a failed study run is reported as a failure of the study, not of the paper set)."""
    roles = {s.name: s.role for s in loaded if s.role in ("nominal", "noise", "robustness")}
    done = {(r["scenario"], r["controller"]): r for r in result.records}
    needed = [(s, c) for s in roles for c in gain_study.CONTROLLERS]
    if not {"nominal", "noise", "robustness"} <= set(roles.values()) or any(k not in done for k in needed):
        return False
    tic = time.perf_counter()
    scales = [s for s in gain_study.SCALES if s != 1.0]
    try:
        runs = gain_study.run_gain_study([s for s in loaded if s.name in roles], duration, workers, scales)
    except Exception as exc:  # the paper runs stand; the study is reported as failed
        result.failures.append({"scenario": "gain study", "controller": "both", "set": "paper",
                                "type": type(exc).__name__, "message": str(exc), "physically_impossible": False,
                                "wall_s": time.perf_counter() - tic, "traceback": ""})
        write_json(result.out_dir / "failures.json", result.failures)
        _say(stream, f"gain study FAILED ({type(exc).__name__}): {exc}")
        return True
    runs += [{"scenario": s, "controller": c, "scale": 1.0, "rmse_deg": done[(s, c)]["rmse_deg"],
              "air_used_g": done[(s, c)]["air_used_g"]} for s, c in needed]
    result.gain_study = gain_study.summarise(runs, roles)
    write_json(result.out_dir / "gain_study.json", {"runs": runs, "rows": result.gain_study})
    if figures:
        plot_gain_study(result.gain_study, result.out_dir / "gain_study.png", ACCURATE_DEG, ROBUST_DEG)
    _say(stream, f"gain study: {len(runs) - len(needed)} runs in {time.perf_counter() - tic:.1f} s (the 1x runs are "
                 "the paper's)")
    return True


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
        if r.get("event_count"):
            text += f", {r['event_count']} supervisor event(s) from {r['first_event_s']:.2f} s ({r['first_event_cause']})"
        return text
    e = outcome["error"]
    return f"{e['scenario']} / {e['controller']}: FAILED ({e['type']}): {e['message']}"


def _say(stream: TextIO | None, line: str) -> None:
    if stream is not None:
        print(line, file=stream, flush=True)




__all__ = ["PaperResult", "paper_jobs", "earlier_records", "merged_records", "run_paper"]
