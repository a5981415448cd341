"""REPORT.md of a paper run: side-by-side tables, targets, the extended set ("beyond the
paper") with its saturation statements, the fault set's table, figures, videos, parameters,
scenarios, versions.

:func:`write_report` renders everything from the run records (the dicts of
:func:`hurex_mj.analysis.metrics.compute_metrics`, plus `set` and the video fields of
:func:`hurex_mj.experiments.runs.execute`) and the loaded scenarios; figure and video links
are relative to the report, so the output folder can be moved or published as is.
"""

from __future__ import annotations

import datetime as dt
import platform
import shlex
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any, Sequence

from hurex_mj import __version__
from hurex_mj.analysis.claims import audit, claims_table, figure_caption, gain_study_sentence
from hurex_mj.analysis.fault_table import fault_section
from hurex_mj.analysis.metrics import PRESSURE_LIMIT_MARGIN_BAR, REVERSAL_DEADBAND, SATURATION_DUTY
from hurex_mj.analysis.plots import plot_comparison, plot_saturation
from hurex_mj.analysis.records import controller_label as label
from hurex_mj.analysis.records import index_runs
from hurex_mj.analysis.report_tables import (
    EFFORT_COLUMNS,
    EXTENDED_COLUMNS,
    EXTENDED_EFFORT_COLUMNS,
    LIMIT_COLUMNS,
    SATURATION_STATEMENT,
    TRACKING_COLUMNS,
    saturation_statement,
    side_by_side,
    spasticity_line,
    targets_table,
    video_link,
    videos_table,
)
from hurex_mj.analysis.targets import evaluate_targets
from hurex_mj.core.files import write_text
from hurex_mj.physics.params import parameter_table
from hurex_mj.plant.faults import describe
from hurex_mj.sim.runlog import RunLog


def write_comparisons(out_dir: Path, scenarios: Sequence[Any], controllers: Sequence[str],
                      records: Sequence[dict[str, Any]]) -> list[Path]:
    """`<scenario>/comparison.png` for every scenario whose runs all finished."""
    by = index_runs(records)
    written = []
    for s in scenarios:
        if all((s.name, c) in by for c in controllers):
            logs = {c: RunLog.load_npz(out_dir / by[(s.name, c)]["folder"] / "log.npz") for c in controllers}
            title = f"{s.name}: " + " vs ".join(label(c) for c in controllers)
            written.append(plot_comparison(logs, out_dir / s.name / "comparison.png", title))
    return written


def write_saturation_figures(out_dir: Path, scenarios: Sequence[Any], controllers: Sequence[str],
                             records: Sequence[dict[str, Any]], sets: dict[str, str]) -> list[Path]:
    """`saturation_<set>.png` for each set with at least one finished run."""
    done = {r["scenario"] for r in records}
    written = []
    for set_name, title in (("paper", "Paper set"), ("extended", "Beyond the paper")):
        names = [s.name for s in scenarios if sets.get(s.name) == set_name]
        if any(n in done for n in names):
            written.append(plot_saturation(records, names, controllers, out_dir / f"saturation_{set_name}.png",
                                           f"{title}: valve saturation and PMA pressures"))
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
            video = [f"video {video_link(record)}"] if "video_file" in record else []
            links.append(f"- {label(c)}: " + ", ".join(video + pngs + [data]))
        parts.append("\n".join(links))
    return "\n\n".join(p for p in parts if p)


def _plant_changes(scenarios: Sequence[Any]) -> str:
    """The scenarios table; a faults column when any scenario has faults."""
    with_faults = any(getattr(s, "faults", ()) for s in scenarios)
    lines = ["| scenario | plant (twin) differs from the controllers' nominal model | sensors | disturbances |"
             + (" faults |" if with_faults else ""), "|---|---|---|---|" + ("---|" if with_faults else "")]
    for s in scenarios:
        changes = ", ".join(f"`{k}` = {v:g}" for k, v in s.plant_changes.items()) or "none (plant = nominal)"
        sensors = ", ".join(f"`{k}` = {v}" for k, v in s.sensor_settings.items()) or "ideal"
        loads = "; ".join(repr(d) for d in s.disturbances) or "none"
        faults = f" {'; '.join(describe(f) for f in s.faults) or 'none'} |" if with_faults else ""
        lines.append(f"| `{s.name}` | {changes} | {sensors} | {loads} |{faults}")
    return "\n".join(lines)


def _scenario_files(scenarios: Sequence[Any]) -> str:
    parts = []
    for s in scenarios:
        parts.append(f"<details><summary><code>{s.name}</code> ({s.source.name if s.source else 'inline'})</summary>\n\n"
                     f"```toml\n{s.text.rstrip()}\n```\n</details>")
    return "\n\n".join(parts)


def _versions() -> str:
    rows = [("hurex-mj", __version__), ("git commit", _git_commit()), ("python", platform.python_version()),
            ("mujoco", metadata.version("mujoco")), ("numpy", metadata.version("numpy")),
            ("platform", platform.platform()),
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
    """The REPORT.md text: the paper set (tables, targets) and the extended set ("beyond
    the paper": table, saturation statements, spasticity), then figures, videos, etc.

    A scenario's set comes from ``result.sets`` (name -> "paper" / "extended" / "faults"),
    else from its tags (``scenario.set_name``); one with faults outside the paper set is
    reported in the fault table.
    """
    sets = dict(getattr(result, "sets", None) or {})
    set_name = {s.name: sets.get(s.name, s.set_name) for s in scenarios}
    paper = [s for s in scenarios if set_name[s.name] == "paper"]
    # a scenario with faults outside the paper set (a user's file too) belongs in the fault table
    faults = [s for s in scenarios if set_name[s.name] == "faults" or (set_name[s.name] != "paper" and getattr(s, "faults", ()))]
    grouped = {s.name for s in paper + faults}
    extended = [s for s in scenarios if s.name not in grouped]
    by = index_runs(result.records)
    when = dt.datetime.fromtimestamp(started or 0.0, dt.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")
    horizon = (f"**Duration override: {duration:g} s per run** (the targets are meant for the full-length runs)."
               if duration is not None else "Full-length runs (each scenario's own duration).")
    kept = int(getattr(result, "kept_earlier", 0) or 0)
    if kept:
        horizon += (f"  \nThis report covers the runs of this command only; `metrics.json` also keeps {kept} "
                    "earlier record(s) of runs it did not redo or that failed this time (each record has its own "
                    "`duration_s`).")
    video = getattr(result, "video", None)
    video_line = (f"  \nVideos: {video.size[0]}x{video.size[1]} at {video.fps:g} fps, camera `{video.camera}`; each "
                  "run was simulated once, while rendering, and its metrics and figures come from that run."
                  if video is not None else "")
    sections = [
        "# hurex-mj: the paper's experiments on the MuJoCo twin" if paper or extended else
        "# hurex-mj: the fault set on the MuJoCo twin",
        f"Command: `{command or 'hurex-mj paper'}`  \nStarted: {when}  \nWall time: {result.elapsed_s:.1f} s for "
        f"{len(result.records)} runs ({len(result.failures)} failed): {len(paper)} paper-set"
        + (f", {len(extended)} extended-set and {len(faults)} fault-set" if faults else f" and {len(extended)} extended-set")
        + f" scenarios x {len(controllers)} controllers.  \n{horizon}{video_line}",
        "Metrics (see `hurex_mj/analysis/metrics.py`): tracking error is the twin's **true** knee angle minus the reference "
        "(never the noisy measurement), over the **whole run**: every run starts at rest at the reference's "
        "initial angle, and the start-up transient (the sine starts moving at 0.055 rad/s) is included, not "
        "discarded; *RMSE 2nd half* is the same error over the second half of the run, after it. Air is what the supply delivered (net of back-flow), in grams and normal litres "
        f"(DIN 1343). Valve reversals count fill/exhaust sign changes of each duty outside a {REVERSAL_DEADBAND:g} "
        "dead band (summed over both valves). "
        "Phase lag is the least-squares time shift of the knee behind the reference. The controller tick is the "
        "wall time of `controller.step` in Python on this machine (the mean includes the rare ticks where the "
        "process was preempted, milliseconds each on a busy 2-core machine; the median does not). "
        f"Pneumatic limits: *valve saturated* is the % of controller ticks where either valve's duty is at "
        f"|u| >= {SATURATION_DUTY:g} (fully open: more flow cannot be had); *at supply* / *at 0 bar* the % of ticks "
        f"where either PMA is within {PRESSURE_LIMIT_MARGIN_BAR:g} bar of the plant's supply pressure / of "
        "atmospheric pressure.",
    ]
    if paper:
        roles = {s.name: s.role for s in paper}
        records = [r for r in result.records if r["scenario"] in roles]
        sections += _claims_sections(out_dir, roles, result.records, getattr(result, "gain_study", None) or [],
                                     {s.name: s.figure for s in paper})
        sections += _paper_sections(out_dir, roles, controllers, records)
    else:
        ran = [n for n, group in (("extended", extended), ("faults", faults)) if group]
        which = f"`--set {ran[0]}`" if len(ran) == 1 else "this command ran the extended and fault sets"
        sections.append(f"## The paper set\n\nNot run ({which}): none of the paper's claims or targets was checked.")
    if extended:
        sections += _extended_sections(out_dir, extended, controllers, result.records)
        sections += _mismatch_section(scenarios, controllers, result.records)
    if faults:
        sections += fault_section(out_dir, [s.name for s in faults], controllers, result.records, result.failures)
    sections += [
        _failures(result.failures),
        "## Scenarios", _plant_changes(scenarios),
    ]
    if any("video_file" in r for r in result.records):
        sections += ["## Videos", "Each run rendered offscreen (`hurex_mj.video`: leg and device, PMAs coloured by "
                                  "pressure, cables, the reference as a green ghost, an overlay with the numbers and "
                                  "a chart); the links are relative to this file.", videos_table(result.records)]
    sections += [
        "## Figures", "Reference vs actual knee angle for each controller (top) and the tracking errors (bottom), "
                      "in the style of the paper's Figs 6-11; per-run figures, videos and logs are linked below each. "
                      "In `duties.png` the ticks where a valve is saturated are shaded; `pressures.png` shows the "
                      "supply pressure. The safety supervisor's events are marked on every time axis (a vertical line "
                      "per event, coloured by cause; `metrics.json` lists them with the values that tripped them).",
        _figures(out_dir, scenarios, controllers, by),
        "## Parameters (nominal model; the controllers are built with it)", parameter_table(),
        "## Scenario files", _scenario_files(scenarios),
        "## Versions", _versions(),
    ]
    return "\n\n".join(s for s in sections if s) + "\n"


def _claims_sections(out_dir: Path, roles: dict[str, str | None], records: Sequence[dict[str, Any]],
                     study: Sequence[dict[str, Any]], paper_figures: dict[str, str] | None = None) -> list[str]:
    """The paper's claims with the twin's measurements and verdicts, and the gain study."""
    sections = ["## Claims", "Each claim of the paper's sections 5 and 6, the twin's measurement, the comparison the "
                "claim implies and a verdict computed from this report's records (thresholds in "
                "`hurex_mj/analysis/claims.py`).", claims_table(audit(records, roles, study))]
    figures = []
    for scenario, figure in (paper_figures or {}).items():
        caption = figure_caption(figure, scenario, records)
        if caption and (out_dir / scenario / "comparison.png").exists():
            figures.append(f"{caption}\n\n![{figure}, twin]({scenario}/comparison.png)")
    if figures:
        sections += ["### The paper's figures on the twin", "\n\n".join(figures)]
    if study:
        lines = ["| gains (x default) | PID RMSE noise (deg) | FF+PID RMSE noise (deg) | PID noise-induced (deg) | "
                 "FF+PID noise-induced (deg) | PID worst +-50 % (deg) | FF+PID worst +-50 % (deg) | PID air (g) | "
                 "FF+PID air (g) |", "|" + "---|" * 9]
        for r in study:
            lines.append(f"| {r['scale']:g} | {r['pid_noise_deg']:.3f} | {r['ff_noise_deg']:.3f} | "
                         f"{r['pid_noise_induced_deg']:.3f} | {r['ff_noise_induced_deg']:.3f} | "
                         f"{r['pid_robust_max_deg']:.3f} | {r['ff_robust_max_deg']:.3f} | {r['pid_noise_air_g']:.3f} | "
                         f"{r['ff_noise_air_g']:.3f} |")
        figure = "![gain study](gain_study.png)" if (out_dir / "gain_study.png").exists() else ""
        sections += ["### Gain study of the noise claim", "Both controllers with their impedance gains (stiffness, "
                     "damping, integral gain) scaled, on the nominal, noise and +-50 % runs (`gain_study.json`). "
                     + gain_study_sentence(study), "\n".join(lines), figure]
    return sections


def _paper_sections(out_dir: Path, roles: dict[str, str | None], controllers: Sequence[str],
                    records: Sequence[dict[str, Any]]) -> list[str]:
    names = list(roles)
    evaluated = evaluate_targets(records, roles)
    # The count is of the physics only: the same code gives the same count on any machine.
    targets = [t for t in evaluated if not t.benchmark]
    timing = [t for t in evaluated if t.benchmark]
    passed = sum(1 for t in targets if t.passed)
    decided = sum(1 for t in targets if t.passed is not None)
    by = index_runs(records)
    statements = [saturation_statement(s, {c: by[(s, c)] for c in controllers if (s, c) in by}, controllers)
                  for s in names]
    statements = [f"- {t}" for t in statements if t]
    figure = ("![paper set: saturation](saturation_paper.png)" if (out_dir / "saturation_paper.png").exists() else "")
    return [
        "## Paper set: tracking, PID vs FF+PID", side_by_side(records, names, controllers, TRACKING_COLUMNS),
        "## Paper set: air, valves, pressure, compute", side_by_side(records, names, controllers, EFFORT_COLUMNS),
        "## Paper set: pneumatic limits", side_by_side(records, names, controllers, LIMIT_COLUMNS),
        "\n".join(statements) if statements else
        f"No paper-set run has its valves saturated more than {100 * SATURATION_STATEMENT:g} % of the ticks.",
        figure,
        f"## Targets (paper set: {passed}/{decided} met)",
        "The issue's targets concern the paper set only.", targets_table(targets),
        "### Compute time (a benchmark figure, not counted above)",
        "The controller's compute time per tick depends on the machine and its load, not on the twin: the same "
        "code gives different figures on a busy machine. `hurex-mj bench` is where speed is measured.",
        targets_table(timing),
    ]


def _extended_sections(out_dir: Path, scenarios: Sequence[Any], controllers: Sequence[str],
                       all_records: Sequence[dict[str, Any]]) -> list[str]:
    names = [s.name for s in scenarios]
    records = [r for r in all_records if r["scenario"] in names]
    by = index_runs(records)
    statements = []
    for s in scenarios:
        runs = {c: by[(s.name, c)] for c in controllers if (s.name, c) in by}
        text = saturation_statement(s.name, runs, controllers, always=s.reference_kind == "gait")
        if text:
            statements.append(f"- {text}")
    spasticity = spasticity_line(records, controllers)
    figure = ("![beyond the paper: saturation](saturation_extended.png)"
              if (out_dir / "saturation_extended.png").exists() else "")
    return [
        "## Beyond the paper: gait trainer and patient",
        "Not in the paper, and no targets apply: a step and a chirp, the measured mean gait (Olshen 1989) at a "
        "walking stride of 1.1 s and at the trainer's slower strides of 4 s and 16 s (hip driven), and the 16 s "
        "gait with a passive patient knee, with and without spasticity (unknown to the controllers). Walking is "
        "much faster than the paper's 20 s sine: where the pneumatics saturate (valve area, supply pressure, "
        "pressure limits) the statements below say so.",
        side_by_side(records, names, controllers, EXTENDED_COLUMNS),
        "\n".join(statements),
        spasticity or "",
        "### Pneumatic limits (extended set)", side_by_side(records, names, controllers, LIMIT_COLUMNS),
        figure,
        "### Air, valves, compute (extended set)", side_by_side(records, names, controllers, EXTENDED_EFFORT_COLUMNS),
    ]


def _mismatch_section(scenarios: Sequence[Any], controllers: Sequence[str],
                      records: Sequence[dict[str, Any]]) -> list[str]:
    """Each physical-muscle run beside the run of the same case on the eq 10 plant (the one
    the controllers' model equals), when both were run."""
    ran = {r["scenario"] for r in records}
    physical = [s for s in scenarios if getattr(s, "muscle", "eq10") == "physical" and s.name in ran]
    if not physical:
        return []
    known = {s.name: s for s in scenarios}
    rows: list[str] = []
    for s in physical:
        twin = next((o for o in known.values() if getattr(o, "muscle", "eq10") == "eq10" and o.name in ran
                     and o.reference_kind == s.reference_kind and o.reference_options == s.reference_options
                     and o.plant_changes == s.plant_changes and o.sensors == s.sensors), None)
        rows += [n for n in ((twin.name,) if twin is not None else ()) + (s.name,) if n not in rows]
    columns = (("rmse_deg", "RMSE (deg)", 4), ("max_abs_error_deg", "max error (deg)", 4),
               ("air_used_g", "air (g)", 3))
    return ["## Model mismatch: the physical muscle",
            "The plant's PMAs follow the physical McKibben law with Maxwell-slip hysteresis "
            "(`[plant] muscle = \"physical\"`, `hurex_mj.physics.mckibben`, calibrated to eq 10 and the Festo "
            "datasheet) while the controllers invert eq 10, as on the real device; `muscle_physical_identified` "
            "gives the feed-forward the surface `hurex-mj identify pma` fitted on that muscle's bench instead. Each "
            "physical-muscle run follows the same case on the eq 10 plant.",
            side_by_side(records, rows, controllers, columns)]



def write_report(out_dir: Path | str, scenarios: Sequence[Any], controllers: Sequence[str], result: Any, *,
                 duration: float | None = None, command: str = "", started: float | None = None) -> Path:
    """Write `out_dir`/REPORT.md atomically; returns its path."""
    out_dir = Path(out_dir)
    text = render_report(out_dir, scenarios, controllers, result, duration=duration, command=command, started=started)
    return write_text(out_dir / "REPORT.md", text)


def command_line(argv: Sequence[str]) -> str:
    """The command as typed (for the report), with the program called hurex-mj."""
    return shlex.join(["hurex-mj", *argv])
