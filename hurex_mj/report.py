"""REPORT.md of a paper run: side-by-side tables, targets, figures, parameters, scenarios, versions.

:func:`write_report` renders everything from the run records (the dicts of
:func:`hurex_mj.metrics.compute_metrics`) and the loaded scenarios; figure links are
relative to the report, so the output folder can be moved or published as is.
"""

from __future__ import annotations

import datetime as dt
import math
import platform
import shlex
import subprocess
from pathlib import Path
from typing import Any, Sequence

from hurex_mj.metrics import REVERSAL_DEADBAND
from hurex_mj.params import parameter_table
from hurex_mj.plots import controller_label as label


def _fmt(value: Any, digits: int = 4) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if isinstance(value, int):
        return str(value)
    return f"{value:.{digits}f}"


def _by(records: Sequence[dict[str, Any]]) -> dict[tuple[str, str], dict[str, Any]]:
    return {(r["scenario"], r["controller"]): r for r in records}


#: Columns of the two side-by-side tables: (record key, header, digits).
TRACKING_COLUMNS = (("rmse_deg", "RMSE (deg)", 4), ("max_abs_error_deg", "max error (deg)", 4),
                    ("phase_lag_s", "phase lag (s)", 4))
EFFORT_COLUMNS = (("air_used_g", "air (g)", 3), ("air_used_nl", "air (NL)", 2), ("valve_reversals", "valve reversals", 0),
                  ("peak_pressure_bar", "peak pressure (bar)", 2), ("tick_mean_us", "tick mean (us)", 1),
                  ("tick_median_us", "tick median (us)", 1))


def side_by_side(records: Sequence[dict[str, Any]], scenarios: Sequence[str], controllers: Sequence[str],
                 columns: Sequence[tuple[str, str, int]]) -> str:
    """Markdown table: one row per scenario, each column once per controller."""
    by = _by(records)
    header = ["scenario"] + [f"{title} {label(c)}" for _, title, _ in columns for c in controllers]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for s in scenarios:
        cells = [f"`{s}`"]
        for key, _, digits in columns:
            cells += [_fmt(by.get((s, c), {}).get(key), digits) for c in controllers]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def targets_table(results: Sequence[Any]) -> str:
    lines = ["| target | required | measured | result |", "|---|---|---|---|"]
    for r in results:
        verdict = "n/a" if r.passed is None else ("PASS" if r.passed else "FAIL")
        lines.append(f"| {r.target} | {r.required} | {r.measured} | {verdict} |")
    return "\n".join(lines)


def write_comparisons(out_dir: Path, scenarios: Sequence[Any], controllers: Sequence[str],
                      records: Sequence[dict[str, Any]]) -> list[Path]:
    """`<scenario>/comparison.png` for every scenario whose runs all finished."""
    from hurex_mj.plots import plot_comparison
    from hurex_mj.runner import RunLog

    by = _by(records)
    written = []
    for s in scenarios:
        if all((s.name, c) in by for c in controllers):
            logs = {c: RunLog.load_npz(out_dir / by[(s.name, c)]["folder"] / "log.npz") for c in controllers}
            title = f"{s.name}: " + " vs ".join(label(c) for c in controllers)
            written.append(plot_comparison(logs, out_dir / s.name / "comparison.png", title))
    return written


def _figures(out_dir: Path, scenarios: Sequence[Any], controllers: Sequence[str], by: dict) -> str:
    parts = []
    for s in scenarios:
        parts.append(f"### `{s.name}`" + (f": {s.figure}" if s.figure else ""))
        parts.append(s.description)
        if (out_dir / s.name / "comparison.png").exists():
            parts.append(f"![{s.name}: controllers compared]({s.name}/comparison.png)")
        links = []
        for c in controllers:
            record = by.get((s.name, c))
            if record is None:
                continue
            folder = record["folder"]
            pngs = [f"[{stem}]({folder}/{name})" for stem, name in record.get("files", {}).items() if name.endswith(".png")]
            data = f"[log.csv]({folder}/log.csv), [log.npz]({folder}/log.npz), [metrics.json]({folder}/metrics.json)"
            links.append(f"- {label(c)}: " + ", ".join(pngs + [data]))
        parts.append("\n".join(links))
    return "\n\n".join(p for p in parts if p)


def _plant_changes(scenarios: Sequence[Any]) -> str:
    lines = ["| scenario | plant (twin) differs from the controllers' nominal model | sensors | disturbances |",
             "|---|---|---|---|"]
    for s in scenarios:
        changes = ", ".join(f"`{k}` = {v:g}" for k, v in s.plant_changes.items()) or "none (plant = nominal)"
        sensors = ", ".join(f"`{k}` = {v}" for k, v in s.sensor_settings.items()) or "ideal"
        loads = "; ".join(repr(d) for d in s.disturbances) or "none"
        lines.append(f"| `{s.name}` | {changes} | {sensors} | {loads} |")
    return "\n".join(lines)


def _scenario_files(scenarios: Sequence[Any]) -> str:
    parts = []
    for s in scenarios:
        parts.append(f"<details><summary><code>{s.name}</code> ({s.source.name if s.source else 'inline'})</summary>\n\n"
                     f"```toml\n{s.text.rstrip()}\n```\n</details>")
    return "\n\n".join(parts)


def _versions() -> str:
    import mujoco
    import numpy

    from hurex_mj import __version__

    rows = [("hurex-mj", __version__), ("git commit", _git_commit()), ("python", platform.python_version()),
            ("mujoco", mujoco.__version__), ("numpy", numpy.__version__), ("platform", platform.platform()),
            ("cpu", platform.processor() or platform.machine())]
    return "\n".join(f"- {name}: {value}" for name, value in rows)


def _git_commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=Path(__file__).resolve().parent)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True,
                               timeout=5, cwd=Path(__file__).resolve().parent)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    if out.returncode != 0:
        return "unknown (not a git checkout)"
    return out.stdout.strip() + (" (with local changes)" if dirty.stdout.strip() else "")


def _failures(failures: Sequence[dict[str, Any]]) -> str:
    if not failures:
        return ""
    lines = ["## Failed runs", "", "These runs raised; they have no metrics and are absent from the tables.", "",
             "| scenario | controller | error | message |", "|---|---|---|---|"]
    for f in failures:
        message = f["message"].replace("|", "\\|").replace("\n", " ")
        lines.append(f"| `{f['scenario']}` | {f['controller']} | {f['type']} | {message} |")
    return "\n".join(lines)


def render_report(out_dir: Path, scenarios: Sequence[Any], controllers: Sequence[str], result: Any, *,
                  duration: float | None = None, command: str = "", started: float | None = None) -> str:
    """The REPORT.md text."""
    from hurex_mj.experiments import evaluate_targets

    names = [s.name for s in scenarios]
    by = _by(result.records)
    when = dt.datetime.fromtimestamp(started or 0.0, dt.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")
    targets = evaluate_targets(result.records, names)
    passed = sum(1 for t in targets if t.passed)
    decided = sum(1 for t in targets if t.passed is not None)
    horizon = (f"**Duration override: {duration:g} s per run** (the targets are meant for the full-length runs)."
               if duration is not None else "Full-length runs (each scenario's own duration).")
    sections = [
        "# hurex-mj: the paper's experiments on the MuJoCo twin",
        f"Command: `{command or 'hurex-mj paper'}`  \nStarted: {when}  \nWall time: {result.elapsed_s:.1f} s for "
        f"{len(result.records)} runs ({len(result.failures)} failed).  \n{horizon}",
        "Metrics (see `hurex_mj/metrics.py`): tracking error is the twin's **true** knee angle minus the reference "
        "(never the noisy measurement), over the **whole run**: every run starts at rest on the reference, so no "
        "transient is discarded. Air is what the supply delivered (net of back-flow), in grams and normal litres "
        f"(DIN 1343). Valve reversals count fill/exhaust sign changes of each duty outside a {REVERSAL_DEADBAND:g} "
        "dead band (summed over both valves). "
        "Phase lag is the least-squares time shift of the knee behind the reference. The controller tick is the "
        "wall time of `controller.step` in Python on this machine (the mean includes the rare ticks where the "
        "process was preempted, milliseconds each on a busy 2-core machine; the median does not).",
        "## Tracking: PID vs FF+PID", side_by_side(result.records, names, controllers, TRACKING_COLUMNS),
        "## Air, valves, pressure, compute", side_by_side(result.records, names, controllers, EFFORT_COLUMNS),
        f"## Targets ({passed}/{decided} met)", targets_table(targets),
        _failures(result.failures),
        "## Scenarios", _plant_changes(scenarios),
        "## Figures", "Reference vs actual knee angle for each controller (top) and the tracking errors (bottom), "
                      "in the style of the paper's Figs 6-11; per-run figures and logs are linked below each.",
        _figures(out_dir, scenarios, controllers, by),
        "## Parameters (nominal model; the controllers are built with it)", parameter_table(),
        "## Scenario files", _scenario_files(scenarios),
        "## Versions", _versions(),
    ]
    return "\n\n".join(s for s in sections if s) + "\n"


def write_report(out_dir: Path | str, scenarios: Sequence[Any], controllers: Sequence[str], result: Any, *,
                 duration: float | None = None, command: str = "", started: float | None = None) -> Path:
    """Write `out_dir`/REPORT.md atomically; returns its path."""
    from hurex_mj.experiments import write_text

    out_dir = Path(out_dir)
    text = render_report(out_dir, scenarios, controllers, result, duration=duration, command=command, started=started)
    return write_text(out_dir / "REPORT.md", text)


def command_line(argv: Sequence[str]) -> str:
    """The command as typed (for the report), with the program called hurex-mj."""
    return shlex.join(["hurex-mj", *argv])
