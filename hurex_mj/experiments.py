"""The paper's experiment set, run with every controller, and the per-run output files.

:data:`PAPER_SET` lists the shipped scenarios of section 5 of the paper (Figs 6-11) plus
the external torque disturbance; :func:`run_paper` runs each with both controllers
(optionally in worker processes), writing every run's files as soon as it finishes:

| path (under the output folder) | content |
|---|---|
| `<scenario>/<controller>/log.npz`, `log.csv` | the time series (:class:`hurex_mj.runner.RunLog`) |
| `<scenario>/<controller>/metrics.json` | the run's metrics (:mod:`hurex_mj.metrics`) |
| `<scenario>/<controller>/*.png` | tracking, error, pressures, forces, duties |
| `<scenario>/comparison.png` | the controllers side by side |
| `metrics.json` | list of every finished run's record (rewritten after each run) |
| `failures.json` | runs that raised, with the error and traceback (an empty list when none did) |
| `REPORT.md` | tables, targets, figures, parameters, scenario files, versions |

Every file is written atomically (temporary file + rename): an interrupted or failing
run never corrupts files already written.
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

from hurex_mj.metrics import compute_metrics, json_safe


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


# ---------------------------------------------------------------------------------------------
# Atomic files
# ---------------------------------------------------------------------------------------------

def atomic_write(path: Path | str, write: Callable[[Path], Any]) -> Path:
    """Call ``write(tmp)`` on a temporary path in `path`'s folder, then rename it to `path`.

    The temporary name ends with `path`'s name, so writers that add or expect a suffix
    (``numpy.savez``) keep it.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=".tmp-", suffix=f"-{path.name}", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_text(path: Path | str, text: str) -> Path:
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_json(path: Path | str, value: Any) -> Path:
    return write_text(path, json.dumps(value, indent=2, allow_nan=False) + "\n")


# ---------------------------------------------------------------------------------------------
# One run and its files
# ---------------------------------------------------------------------------------------------

def run_folder(out_dir: Path | str, scenario: str, controller: str) -> Path:
    return Path(out_dir) / scenario / controller


def write_run(folder: Path | str, log: Any, record: dict[str, Any], title: str, figures: bool = True) -> dict[str, str]:
    """Write a run's log (npz, csv), metrics.json and figures into `folder`; returns the file names."""
    from hurex_mj import plots

    folder = Path(folder)
    files = {"log_npz": "log.npz", "log_csv": "log.csv", "metrics": "metrics.json"}
    atomic_write(folder / files["log_npz"], log.save_npz)
    atomic_write(folder / files["log_csv"], log.save_csv)
    if figures:
        for stem, path in plots.plot_run(log, folder, title).items():
            files[stem] = path.name
    write_json(folder / files["metrics"], json_safe({**record, "files": files}))
    return files


def execute(scenario_spec: str, controller: str, out_dir: Path | str, *, duration: float | None = None,
            figures: bool = True, progress: Callable[[float], None] | None = None) -> dict[str, Any]:
    """Load, run, measure and write one scenario x controller; returns the metrics record.

    Raises the run's error (ScenarioError, PhysicallyImpossibleState, ...) unchanged.
    """
    from hurex_mj.plots import controller_label
    from hurex_mj.scenario import load_scenario, run_scenario

    scenario = load_scenario(scenario_spec)
    tic = time.perf_counter()
    log = run_scenario(scenario, controller, duration=duration, progress=progress)
    wall = time.perf_counter() - tic
    record = compute_metrics(log, scenario=scenario.name, controller=controller)
    record["wall_s"] = wall
    folder = run_folder(out_dir, scenario.name, controller)
    title = f"{scenario.name}, {controller_label(controller)}"
    record["folder"] = str(folder.relative_to(out_dir)) if folder.is_relative_to(out_dir) else str(folder)
    record["files"] = write_run(folder, log, record, title, figures)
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


def run_job(job: Job) -> dict[str, Any]:
    """Worker entry: never raises; returns {"ok": record} or {"error": ...} with the failure."""
    from hurex_mj.twin import PhysicallyImpossibleState

    tic = time.perf_counter()
    try:
        return {"ok": execute(job.scenario, job.controller, job.out_dir, duration=job.duration, figures=job.figures)}
    except Exception as exc:  # reported by the parent, which decides the exit status
        return {"error": {"scenario": job.name, "controller": job.controller,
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

    @property
    def exit_code(self) -> int:
        if any(f["physically_impossible"] for f in self.failures):
            return 3
        return 1 if self.failures else 0


def paper_jobs(scenarios: Sequence[Any], controllers: Sequence[str], out_dir: Path, duration: float | None,
               figures: bool = True) -> list[Job]:
    """One job per scenario (a loaded Scenario) x controller."""
    return [Job(str(s.source), s.name, c, str(out_dir), duration, figures) for s in scenarios for c in controllers]


def run_paper(out_dir: Path | str, *, duration: float | None = None, workers: int = 1,
              scenarios: Sequence[str] | None = None, controllers: Sequence[str] = PAPER_CONTROLLERS,
              figures: bool = True, command: str = "", stream: TextIO | None = sys.stderr) -> PaperResult:
    """Run the paper set (or `scenarios`) with `controllers`; write every run, metrics.json and REPORT.md.

    Every scenario file is loaded (validated) before anything runs, so a bad file fails
    at once. Progress goes to `stream`, one line per finished run with its wall time.
    """
    from hurex_mj import report
    from hurex_mj.scenario import load_scenario

    out_dir = Path(out_dir)
    names = list(scenarios) if scenarios is not None else [e.scenario for e in PAPER_SET]
    loaded = [load_scenario(name) for name in names]
    jobs = paper_jobs(loaded, controllers, out_dir, duration, figures)
    result = PaperResult(out_dir)
    started = time.time()
    tic = time.perf_counter()
    _say(stream, f"hurex-mj paper: {len(jobs)} runs ({len(loaded)} scenarios x {len(controllers)} controllers), "
                 f"{workers} worker(s), output in {out_dir}")
    for k, outcome in enumerate(_outcomes(jobs, workers), start=1):
        _collect(result, outcome, [s.name for s in loaded], controllers)
        _say(stream, f"[{k}/{len(jobs)}] {_summary(outcome)} (total {time.perf_counter() - tic:.1f} s)")
        write_json(out_dir / "metrics.json", [json_safe(r) for r in result.records])
        write_json(out_dir / "failures.json", result.failures)
    if figures:
        report.write_comparisons(out_dir, loaded, controllers, result.records)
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
        return (f"{r['scenario']} / {r['controller']}: RMSE {r['rmse_deg']:.4f} deg, max {r['max_abs_error_deg']:.4f} deg, "
                f"air {r['air_used_g']:.2f} g, {r['wall_s']:.1f} s")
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
    """The issue's targets, checked against `records` (missing runs give passed=None)."""
    by = _index(records)
    names = list(scenarios) if scenarios is not None else [e.scenario for e in PAPER_SET]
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
