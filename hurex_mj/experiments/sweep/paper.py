"""The shipped sweeps as a section of the paper's REPORT.md (``hurex-mj paper --sweeps``).

Each shipped spec (:data:`SHIPPED`, ``scenarios/sweeps/``) runs into
``<out>/sweeps/<name>/`` on the local backend (resumable like ``hurex-mj sweep``: a rerun
of the paper reuses every finished run), and REPORT.md gets a "Sweeps" section with each
sweep's summary per controller and its answer, linking its SWEEP.md.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Sequence

from hurex_mj.analysis.sweep_report import SpecSummary, summary_lines
from hurex_mj.core.files import write_text
from hurex_mj.experiments.sweep.backends import LocalBackend
from hurex_mj.experiments.sweep.design import design_points
from hurex_mj.experiments.sweep.run import SweepResult, prepare, run_sweep
from hurex_mj.experiments.sweep.spec import SweepSpec, load_sweep

SHIPPED = ("robustness", "valve_sizing")


def check_shipped_sweeps(out_dir: Path | str, *, duration: float | None = None, limit: int | None = None,
                         names: Sequence[str] = SHIPPED) -> list[SweepSpec]:
    """Load and check every case of the sweeps before the paper runs (SweepError otherwise)."""
    specs = [load_sweep(name) for name in names]
    for spec in specs:
        prepare(spec, Path(out_dir) / "sweeps" / spec.name, duration=duration, limit=limit)
    return specs


def run_shipped_sweeps(specs: Sequence[SweepSpec], out_dir: Path | str, *, workers: int = 1,
                       duration: float | None = None, limit: int | None = None,
                       say: Callable[[str], None] | None = None) -> list[tuple[SweepSpec, SweepResult]]:
    """Run each sweep into `out_dir`/sweeps/<name>; returns (spec, result) pairs."""
    return [(spec, run_sweep(spec, Path(out_dir) / "sweeps" / spec.name, backend=LocalBackend(workers=workers),
                             duration=duration, limit=limit, say=say)) for spec in specs]


def report_section(done: Sequence[tuple[SweepSpec, SweepResult]], out_dir: Path | str) -> str:
    """The "Sweeps" section of REPORT.md."""
    lines = ["", "## Sweeps", "", "The shipped sweeps (`scenarios/sweeps/`, `hurex-mj sweep NAME`), each with its "
             "table, figures and worst runs in its folder."]
    for spec, result in done:
        folder = result.out_dir.relative_to(out_dir) if result.out_dir.is_relative_to(out_dir) else result.out_dir
        summary = SpecSummary.of(spec, len(design_points(spec)))
        partial = " (partial: the figures below are of the runs done only)" if len(result.rows) < summary.runs else ""
        lines += ["", f"### `{spec.name}`", "", spec.description, "",
                  f"{len(result.rows)} of {summary.runs} runs done{partial} ({result.failed} failed); details in "
                  f"[{folder}/SWEEP.md]({folder}/SWEEP.md).", ""]
        lines += summary_lines(result.rows, summary, "####")
    return "\n".join(lines) + "\n"


def add_to_report(report: Path, section: str) -> Path:
    """REPORT.md with `section` at its end, written whole (atomically)."""
    return write_text(report, report.read_text(encoding="utf-8").rstrip("\n") + "\n" + section)


__all__ = ["SHIPPED", "check_shipped_sweeps", "run_shipped_sweeps", "report_section", "add_to_report"]
