"""Run a sweep: check every case, run what is not done yet on a backend, write each run as it finishes, then the table, plots and SWEEP.md.

| path (under the output folder) | content |
|---|---|
| `sweep.json` | the spec (its text, design, axes), the number of cases and runs |
| `cases/<case>-<controller>.json` | one finished run: swept values, status, error, metrics, supervisor events, identity hash |
| `results.parquet`, `results.csv` | one row per case x controller (:mod:`hurex_mj.analysis.sweep_table`) |
| `plots/*.png` | metric vs each axis, heat maps, distributions (:mod:`hurex_mj.analysis.sweep_plots`) |
| `SWEEP.md`, `worst/*.toml` | summary, answer, worst runs as runnable scenarios (:mod:`hurex_mj.analysis.sweep_report`) |

Never lose a run: each run's file is written atomically the moment its outcome arrives,
so Ctrl-C, a killed worker or a failing case loses no finished run. Running the same
command again resumes: a run whose file holds the same identity hash (the resolved
scenario, the controller and the hurex-mj version, :meth:`Case.identity`) is reused; any
other is run again and its file replaced. So a changed spec reuses exactly the runs it
did not change (a run is deterministic given its scenario, seeds included) and reruns the
rest; files of runs the new spec no longer has stay in `cases/` but are in no table (the
count is reported). A failed run is kept as a result (a physically impossible state is
deterministic) unless `retry_failed`. The table, plots and report are rebuilt from the
files at the end of every invocation, each file atomically.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from hurex_mj.analysis import sweep_plots, sweep_report, sweep_table
from hurex_mj.core.files import refuse_links, writable_folder, write_json
from hurex_mj.experiments.sweep.backends import Backend, LocalBackend
from hurex_mj.experiments.sweep.design import Case, build_cases, design_points
from hurex_mj.experiments.sweep.spec import SweepSpec
from hurex_mj.experiments.sweep.task import Task
from hurex_mj.experiments.worker_pool import WorkerDied

#: progress(done, failed, total) after every finished run of this invocation.
Progress = Callable[[int, int, int], None]


@dataclass
class SweepResult:
    """What :func:`run_sweep` did and wrote."""

    out_dir: Path
    runs: int = 0
    reused: int = 0
    ran: int = 0
    failed: int = 0
    stale_files: int = 0
    elapsed_s: float = 0.0
    files: dict[str, Path] = field(default_factory=dict)
    #: The table's rows (:func:`hurex_mj.analysis.sweep_table.rows`) as last written.
    rows: list[dict[str, Any]] = field(default_factory=list)

    @property
    def exit_code(self) -> int:
        return 1 if self.failed else 0


def run_file(out_dir: Path, case: str, controller: str) -> Path:
    """The file of one run (generated names only: case ids and controller names)."""
    return out_dir / "cases" / f"{case}-{controller}.json"


def _read(path: Path) -> dict[str, Any] | None:
    try:
        value = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None  # absent, or not ours: the run is done again and the file replaced
    return value if isinstance(value, dict) else None


def _done(path: Path, identity: str, retry_failed: bool) -> bool:
    record = _read(path)
    if record is None or record.get("hash") != identity:
        return False
    return not (retry_failed and record.get("status") != "ok")


def write_run(out_dir: Path, case: Case, outcome: dict[str, Any]) -> Path:
    """One run's file, atomically: its values, status, error, metrics and supervisor events."""
    record = {"case": outcome["case"], "controller": outcome["controller"], "hash": outcome["hash"],
              "values": case.values, "status": outcome["status"], "wall_s": outcome["wall_s"],
              "error": outcome.get("error"), "metrics": outcome.get("metrics"),
              "events": list(outcome.get("events", ()))}
    return write_json(run_file(out_dir, outcome["case"], outcome["controller"]), record)


def results(out_dir: Path, cases: Sequence[Case], controllers: Sequence[str]) -> list[dict[str, Any]]:
    """The run files of the spec's runs whose identity matches, in case and controller order."""
    found = []
    for case in cases:
        for controller in controllers:
            record = _read(run_file(out_dir, case.case_id, controller))
            if record is not None and record.get("hash") == case.identity(controller):
                found.append(record)
    return found


def prepare(spec: SweepSpec, out_dir: Path | str, *, duration: float | None = None,
            limit: int | None = None) -> tuple[list[Case], Path]:
    """Every check before anything runs: the spec's cases (each as a scenario), the optional
    table extra, the output folder."""
    cases = build_cases(spec, duration, limit)
    sweep_table.require_pyarrow()
    out = writable_folder(out_dir, "--out")
    for folder in ("cases", "plots", "worst"):  # the sweep writes and replaces files there: never through a link
        refuse_links(out, out / folder)
    return cases, out


def run_sweep(spec: SweepSpec, out_dir: Path | str, *, backend: Backend | None = None, duration: float | None = None,
              limit: int | None = None, retry_failed: bool = False, progress: Progress | None = None,
              command: str = "", say: Callable[[str], None] | None = None) -> SweepResult:
    """Run the sweep into `out_dir` (module docstring); `limit` runs the first cases only (the
    rest are left for a later invocation without it), `duration` sets every run's length."""
    cases, out = prepare(spec, out_dir, duration=duration, limit=limit)
    backend = backend or LocalBackend()
    say = say or (lambda line: None)
    tic = time.perf_counter()
    by_id = {c.case_id: c for c in cases}
    tasks = [Task(c.case_id, name, c.scenario, c.identity(name)) for c in cases for name in spec.controllers]
    todo = [t for t in tasks if not _done(run_file(out, t.case_id, t.controller), t.identity, retry_failed)]
    result = SweepResult(out, runs=len(tasks), reused=len(tasks) - len(todo))
    write_json(out / "sweep.json", {"name": spec.name, "description": spec.description, "base": str(spec.base),
                                    "design": spec.design, "axes": list(spec.keys), "controllers": list(spec.controllers),
                                    "cases": len(cases), "runs": len(tasks), "duration_override_s": duration,
                                    "limit": limit, "spec": spec.text})
    say(f"hurex-mj sweep {spec.name}: {len(cases)} cases x {len(spec.controllers)} controllers = {len(tasks)} runs; "
        f"{result.reused} already done, {len(todo)} to run on {backend.name} ({getattr(backend, 'workers', 1)} "
        f"workers), output in {out}")
    failed = 0
    try:
        for outcome in backend.run(todo):
            write_run(out, by_id[outcome["case"]], outcome)
            result.ran += 1
            failed += outcome["status"] != "ok"
            if progress is not None:
                progress(result.ran, failed, len(todo))
    except WorkerDied as exc:
        result.failed = failed
        finish(spec, cases, out, result, tic, command)
        raise WorkerDied(f"{exc}; {result.ran} runs of this invocation finished and are kept, "
                         f"{len(todo) - result.ran} not run: run the same command again to run them") from None
    finish(spec, cases, out, result, tic, command)
    say(f"done in {result.elapsed_s:.1f} s: ran {result.ran}, reused {result.reused}, {result.failed} failed in the "
        f"table; SWEEP.md {result.files.get('report')}")
    return result


def finish(spec: SweepSpec, cases: Sequence[Case], out: Path, result: SweepResult, tic: float,
           command: str = "") -> SweepResult:
    """(Re)build the table, plots and SWEEP.md from the run files of the spec's runs."""
    records = results(out, cases, spec.controllers)
    matched = {run_file(out, r["case"], r["controller"]).name for r in records}
    result.stale_files = sum(1 for p in (out / "cases").glob("*.json") if p.name not in matched)
    rows = result.rows = sweep_table.rows(records, spec.keys)
    result.failed = sum(1 for r in rows if r["status"] != "ok")
    result.files.update(sweep_table.write_table(rows, out))
    # The answer's threshold is its controller's; the report's within_deg every controller's.
    target = {spec.answer.metric: spec.answer.at_most} if spec.answer else {"rmse_deg": spec.within_deg}
    result.files.update(sweep_plots.plot_sweep(rows, spec.keys, spec.design, spec.controllers, out / "plots",
                                               targets=target,
                                               target_controllers=(spec.answer.controller,) if spec.answer else None))
    result.elapsed_s = time.perf_counter() - tic
    data = {c.case_id: c.data for c in cases}
    result.files["report"] = sweep_report.write_report(
        out, rows, spec=sweep_report.SpecSummary.of(spec, len(design_points(spec))), case_data=data,
        figures=result.files, command=command, elapsed_s=result.elapsed_s)
    return result


__all__ = ["SweepResult", "run_sweep", "prepare", "finish", "results", "run_file", "write_run"]
