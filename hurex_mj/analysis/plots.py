"""PNG figures of runs, drawn with matplotlib's Agg canvas (headless, no pyplot state).

| function | file | content |
|---|---|---|
| :func:`plot_tracking` | `tracking.png` | reference vs actual knee angle, degree vs s (the paper's Figs 6-11), and the measured angle in grey when the sensor is noisy |
| :func:`plot_error` | `error.png` | tracking error (true knee - reference), degree |
| :func:`plot_pressures` | `pressures.png` | PMA pressures, bar gauge, with the supply pressure and the ticks a PMA sits at a pressure limit shaded |
| :func:`plot_forces` | `forces.png` | cable tensions, N |
| :func:`plot_duties` | `duties.png` | valve duties in [-1, 1], the ticks where a valve is saturated (abs(duty) >= 0.999) shaded |
| :func:`plot_comparison` | `comparison.png` | several controllers on one scenario: angles and errors |
| :func:`plot_saturation` | `saturation_<set>.png` | every scenario x controller of a set: % of ticks a valve is saturated, and the PMA pressure range against the supply |

Every time-series figure of a run (and the comparison) marks the safety supervisor's events
(:attr:`RunLog.events`) on the time axis: a vertical line per event, coloured by its cause,
the cause written beside it, one legend entry per cause.

Every file is written atomically (temporary file, then rename), so an interrupted run
never leaves a half-written PNG under the final name.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from hurex_mj.analysis.metrics import PRESSURE_LIMIT_MARGIN_BAR, SATURATION_DUTY, duty_saturation_fraction
from hurex_mj.analysis.records import controller_label, index_runs
from hurex_mj.core.files import atomic_write
from hurex_mj.sim.runlog import RunLog

DPI = 100
_SIZE = (8.0, 3.6)
_PMA_LABELS = ("flexor", "extensor")
#: Colours of the event lines, one per cause in order of appearance (none of the data's C0/C1).
_EVENT_COLOURS = ("darkred", "darkviolet", "saddlebrown", "darkgoldenrod", "teal", "deeppink", "dimgray", "olive")
#: Events closer than this fraction of the time axis share one text label (their lines stay apart).
_EVENT_CLUSTER = 0.03


def save_figure(figure: Figure, path: Path | str, dpi: int = DPI) -> Path:
    """Render `figure` to PNG at `path` atomically (temp file in the same folder + rename)."""
    FigureCanvasAgg(figure)
    return atomic_write(path, lambda tmp: figure.savefig(tmp, format="png", dpi=dpi))


def _axes(title: str, ylabel: str, size: tuple[float, float] = _SIZE) -> tuple[Figure, Axes]:
    figure = Figure(figsize=size, layout="constrained")
    ax = figure.add_subplot()
    ax.set_title(title)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    return figure, ax


def mark_events(ax: Axes, events: Sequence[Mapping[str, Any]], span: tuple[float, float],
                styles: Mapping[str, str] | None = None, labels: bool = True) -> None:
    """Mark supervisor `events` on `ax`: a vertical line at each event's time coloured by its
    cause and, with `labels`, one legend entry per cause (with the safe state it latched)
    and the causes written beside the lines, events within :data:`_EVENT_CLUSTER` of the
    axis `span` (s) sharing one text. An event may carry ``who`` (a controller, in a
    comparison): its line takes ``styles[who]``, explained by one legend entry per ``who``."""
    if not events:
        return
    styles = dict(styles or {})
    colours: dict[str, str] = {}
    reactions: dict[str, str] = {}
    for event in events:
        cause = str(event["cause"])
        colours.setdefault(cause, _EVENT_COLOURS[len(colours) % len(_EVENT_COLOURS)])
        reactions.setdefault(cause, _latched(str(event.get("reaction", ""))))
        ax.axvline(float(event["time_s"]), color=colours[cause], linestyle=styles.get(event.get("who", ""), "-."),
                   linewidth=1.1, alpha=0.9)
    if not labels:
        return
    for cause, colour in colours.items():  # proxies: one legend entry per cause, whatever its count
        ax.plot([], [], color=colour, linestyle="-.", label=f"event: {cause}{reactions[cause]}")
    whos = list(dict.fromkeys(str(e.get("who", "")) for e in events if e.get("who")))
    for who in whos:
        ax.plot([], [], color="0.35", linestyle=styles.get(who, "-."), label=f"{who} events")
    width = max(span[1] - span[0], 1e-9)
    for cluster in _clusters(events, _EVENT_CLUSTER * width):
        lines = []
        for cause in dict.fromkeys(str(e["cause"]) for e in cluster):
            who = list(dict.fromkeys(str(e["who"]) for e in cluster if e["cause"] == cause and e.get("who")))
            lines.append(cause + (f" ({', '.join(who)})" if who else ""))
        ax.text(float(cluster[0]["time_s"]) + 0.004 * width, 0.03, "\n".join(lines),
                transform=ax.get_xaxis_transform(), rotation=90, ha="left", va="bottom", fontsize="x-small",
                color=colours[str(cluster[0]["cause"])], linespacing=1.0,
                bbox={"facecolor": "white", "alpha": 0.7, "edgecolor": "none", "pad": 1.0})


def _latched(reaction: str) -> str:
    """" -> hold" for an event that latched safe state hold ("" for one that found it latched)."""
    return " -> " + reaction.split(" (")[0].removeprefix("safe state ") if reaction.startswith("safe state ") else ""


def _clusters(events: Sequence[Mapping[str, Any]], gap: float) -> list[list[Mapping[str, Any]]]:
    """The events in groups whose times are within `gap` s of their group's first."""
    groups: list[list[Mapping[str, Any]]] = []
    for event in sorted(events, key=lambda e: float(e["time_s"])):
        if groups and float(event["time_s"]) - float(groups[-1][0]["time_s"]) <= gap:
            groups[-1].append(event)
        else:
            groups.append([event])
    return groups


def _legend(ax: Axes, log_events: Sequence[Any]) -> None:
    """Upper right, or wherever it hides the least when events add entries."""
    ax.legend(loc="best" if log_events else "upper right", fontsize="small" if log_events else None)


def _span(log: RunLog) -> tuple[float, float]:
    return float(log.time[0]), float(log.time[-1])


def plot_tracking(log: RunLog, path: Path | str, title: str = "Trajectory tracking") -> Path:
    """Reference and actual (true) knee angle, degree vs s; the measurement too when it differs (noise)."""
    figure, ax = _axes(title, "knee angle (deg)")
    if np.max(np.abs(log.knee_measured - log.knee)) > 1e-9:
        ax.plot(log.time, np.degrees(log.knee_measured), color="0.75", linewidth=0.5, label="measured (sensor)")
    ax.plot(log.time, np.degrees(log.reference), "--", color="tab:red", label="reference")
    ax.plot(log.time, np.degrees(log.knee), color="tab:blue", label="actual", linewidth=1.2)
    mark_events(ax, log.events, _span(log))
    _legend(ax, log.events)
    return save_figure(figure, path)


def plot_error(log: RunLog, path: Path | str, title: str = "Tracking error") -> Path:
    """True knee angle minus reference, degree."""
    figure, ax = _axes(title, "error (deg)")
    ax.plot(log.time, np.degrees(log.knee - log.reference), color="tab:blue", linewidth=0.9)
    ax.axhline(0.0, color="k", linewidth=0.5)
    mark_events(ax, log.events, _span(log))
    if log.events:
        _legend(ax, log.events)
    return save_figure(figure, path)


def _two_channels(log: RunLog, log_values: np.ndarray, path: Path | str, title: str, ylabel: str) -> Path:
    figure, ax = _axes(title, ylabel)
    for k, label in enumerate(_PMA_LABELS):
        ax.plot(log.time, log_values[:, k], label=label, linewidth=0.9)
    mark_events(ax, log.events, _span(log))
    _legend(ax, log.events)
    return save_figure(figure, path)


def _shade(ax: Axes, time: np.ndarray, mask: np.ndarray, label: str, color: str = "tab:red") -> None:
    """Shade the intervals [t_k, t_k+1) where mask[k] holds (mask over the rows of `time`)."""
    mask = np.asarray(mask, bool)
    if len(time) < 2 or not np.any(mask[:-1]):
        return
    edges = np.diff(np.concatenate([[0], mask[:-1].astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    for k, (a, b) in enumerate(zip(starts, ends)):
        ax.axvspan(time[a], time[min(b, len(time) - 1)], color=color, alpha=0.15, linewidth=0,
                   label=label if k == 0 else None)


def plot_pressures(log: RunLog, path: Path | str, title: str = "PMA pressures",
                   supply_pressure_bar: float | None = None) -> Path:
    """PMA pressures; with `supply_pressure_bar`, the supply as a dashed line and the ticks
    where a PMA is within 0.05 bar of it shaded (filling can go no further)."""
    figure, ax = _axes(title, "pressure (bar gauge)")
    for k, label in enumerate(_PMA_LABELS):
        ax.plot(log.time, log.pressures_bar[:, k], label=label, linewidth=0.9)
    if supply_pressure_bar is not None and np.isfinite(supply_pressure_bar):
        ax.axhline(supply_pressure_bar, color="k", linestyle="--", linewidth=0.8,
                   label=f"supply {supply_pressure_bar:g} bar")
        at_supply = np.any(log.pressures_bar >= supply_pressure_bar - PRESSURE_LIMIT_MARGIN_BAR, axis=1)
        _shade(ax, log.time, at_supply, "a PMA at the supply")
    mark_events(ax, log.events, _span(log))
    _legend(ax, log.events)
    return save_figure(figure, path)


def plot_forces(log: RunLog, path: Path | str, title: str = "Cable forces") -> Path:
    return _two_channels(log, log.cable_forces, path, title, "tension (N)")


def plot_duties(log: RunLog, path: Path | str, title: str = "Valve duties") -> Path:
    """Valve duties; the ticks where either valve is saturated (abs(duty) >= 0.999) shaded."""
    figure, ax = _axes(title, "duty (+ fill, - exhaust)")
    for k, label in enumerate(_PMA_LABELS):
        ax.plot(log.time, log.duties[:, k], label=label, linewidth=0.9)
    saturated = np.any(np.abs(log.duties) >= SATURATION_DUTY, axis=1)
    fraction = duty_saturation_fraction(log)
    _shade(ax, log.time, saturated, f"saturated ({100.0 * fraction:.0f} % of ticks)")
    mark_events(ax, log.events, _span(log))
    ax.set_ylim(-1.1, 1.1)
    _legend(ax, log.events)
    return save_figure(figure, path)


#: The per-run figures: file stem -> (function, title suffix).
RUN_FIGURES: dict[str, tuple[Callable[..., Path], str]] = {
    "tracking": (plot_tracking, "reference vs actual"),
    "error": (plot_error, "tracking error"),
    "pressures": (plot_pressures, "PMA pressures"),
    "forces": (plot_forces, "cable forces"),
    "duties": (plot_duties, "valve duties"),
}


def plot_run(log: RunLog, out_dir: Path | str, title: str, supply_pressure_bar: float | None = None) -> dict[str, Path]:
    """Every per-run figure of :data:`RUN_FIGURES` into `out_dir` (stem.png), titled `title: ...`;
    `supply_pressure_bar` (the plant's) goes to :func:`plot_pressures`."""
    out_dir = Path(out_dir)
    written = {}
    for stem, (function, suffix) in RUN_FIGURES.items():
        extra = {"supply_pressure_bar": supply_pressure_bar} if function is plot_pressures else {}
        written[stem] = function(log, out_dir / f"{stem}.png", f"{title}: {suffix}", **extra)
    return written


def plot_comparison(logs: Mapping[str, RunLog], path: Path | str, title: str) -> Path:
    """Controllers side by side on one scenario: reference and knee angles (top), errors
    (bottom); each controller's supervisor events marked on both, in its own line style."""
    figure = Figure(figsize=(8.0, 6.0), layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True)
    first = next(iter(logs.values()))
    top.plot(first.time, np.degrees(first.reference), "--", color="k", label="reference", linewidth=1.0)
    for name, log in logs.items():
        top.plot(log.time, np.degrees(log.knee), label=controller_label(name), linewidth=1.1)
        bottom.plot(log.time, np.degrees(log.knee - log.reference), label=controller_label(name), linewidth=0.9)
    top.set_title(title)
    top.set_ylabel("knee angle (deg)")
    bottom.set_ylabel("error (deg)")
    bottom.set_xlabel("time (s)")
    bottom.axhline(0.0, color="k", linewidth=0.5)
    span = (min(float(log.time[0]) for log in logs.values()), max(float(log.time[-1]) for log in logs.values()))
    styles = dict(zip((controller_label(n) for n in logs), ("-.", ":", "--", "-")))
    events = [{**e, "who": controller_label(n)} for n, log in logs.items() for e in log.events]
    mark_events(top, events, span, styles)
    mark_events(bottom, events, span, styles, labels=False)
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
    _legend(top, events)
    bottom.legend(loc="upper right")
    return save_figure(figure, path)


def plot_saturation(records: Sequence[Mapping[str, Any]], scenarios: Sequence[str], controllers: Sequence[str],
                    path: Path | str, title: str) -> Path:
    """Grouped bars, one group per scenario, one bar per controller: the % of ticks a valve
    is saturated (top, with the 5 % line of the report's statements) and the range of the
    PMA pressures, lowest to highest, against the supply pressure (bottom): saturated
    valves with pressures far below the supply are limited by the valve area, not the
    supply. Missing runs are left empty."""
    by = index_runs(records)
    figure = Figure(figsize=(max(6.0, 1.1 * len(scenarios) + 2.0), 6.0), layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True)
    x = np.arange(len(scenarios))
    width = 0.8 / max(1, len(controllers))

    def values(key: str, controller: str, scale: float = 1.0) -> np.ndarray:
        out = []
        for s in scenarios:
            v = by.get((s, controller), {}).get(key)
            out.append(np.nan if v is None else scale * float(v))
        return np.array(out)

    supplies = set()
    for j, c in enumerate(controllers):
        offset = x + (j - (len(controllers) - 1) / 2.0) * width
        color = f"C{j}"
        saturated = values("duty_saturation_fraction", c, 100.0)
        top.bar(offset, saturated, width, color=color, label=controller_label(c))
        for xi, v in zip(offset, saturated):
            if np.isfinite(v) and v >= 0.5:
                top.text(xi, v + 1.0, f"{v:.0f}", ha="center", va="bottom", fontsize="x-small")
        low, high = values("min_pressure_bar", c), values("peak_pressure_bar", c)
        bottom.bar(offset, high - low, width, bottom=low, color=color, label=f"{controller_label(c)}: min to peak")
        supplies.update(v for v in values("supply_pressure_bar", c) if np.isfinite(v))
    for k, supply in enumerate(sorted(supplies)):
        bottom.axhline(supply, color="k", linestyle="--", linewidth=0.8, label="supply" if k == 0 else None)
    top.axhline(5.0, color="k", linestyle=":", linewidth=0.8, label="5 %")
    top.set_title(title)
    top.set_ylabel("valve saturated (% of ticks)")
    top.set_ylim(0.0, 110.0)
    top.set_yticks(np.arange(0.0, 101.0, 20.0))
    bottom.set_ylabel("PMA pressure (bar gauge)")
    bottom.set_ylim(0.0, max([6.0, *supplies]) * 1.1)
    bottom.set_xticks(x, list(scenarios), rotation=25, ha="right")
    for ax in (top, bottom):
        ax.grid(True, axis="y", alpha=0.3)
        ax.legend(loc="upper left", fontsize="small")
    return save_figure(figure, path)


def plot_open_loop(rows: Sequence[Sequence[float]], path: Path | str) -> Path:
    """Knee angle, pressures and duties of an open-loop run: rows of (time s, knee rad,
    pressure 0 bar, pressure 1 bar, duty 0, duty 1)."""
    data = np.array(rows)
    figure = Figure(figsize=(8.0, 7.0), layout="constrained")
    axes = figure.subplots(3, 1, sharex=True)
    axes[0].plot(data[:, 0], np.degrees(data[:, 1]))
    axes[0].set_ylabel("knee (deg)")
    axes[0].set_title("Open-loop demo: fixed valve sequence")
    axes[1].plot(data[:, 0], data[:, 2], label="flexor")
    axes[1].plot(data[:, 0], data[:, 3], label="extensor")
    axes[1].set_ylabel("pressure (bar gauge)")
    axes[2].plot(data[:, 0], data[:, 4], label="flexor")
    axes[2].plot(data[:, 0], data[:, 5], label="extensor")
    axes[2].set_ylabel("duty")
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[1].legend()
    axes[2].legend()
    return save_figure(figure, path)


def plot_gain_study(rows: Sequence[Mapping[str, Any]], path: Path | str, accurate_deg: float,
                    robust_deg: float) -> Path:
    """The noise claim's gain study: against the feedback-gain scaling, each controller's RMSE
    under noise and its noise-induced part (left), its worst RMSE under a +-50 % model error
    (middle) and its air on the noise run (right)."""
    scales = np.array([r["scale"] for r in rows])
    figure = Figure(figsize=(12.0, 3.8), layout="constrained")
    noise_ax, robust_ax, air_ax = figure.subplots(1, 3)
    for key, name, colour in (("pid", "PID", "C0"), ("ff", "FF+PID", "C1")):
        noise_ax.plot(scales, [r[f"{key}_noise_deg"] for r in rows], "o-", color=colour, label=f"{name}: RMSE")
        noise_ax.plot(scales, [r[f"{key}_noise_induced_deg"] for r in rows], "s--", color=colour,
                      label=f"{name}: noise-induced part")
        robust_ax.plot(scales, [r[f"{key}_robust_max_deg"] for r in rows], "o-", color=colour, label=name)
        air_ax.plot(scales, [r[f"{key}_noise_air_g"] for r in rows], "o-", color=colour, label=name)
    noise_ax.axhline(accurate_deg, color="k", linestyle=":", linewidth=0.8, label=f"accurate ({accurate_deg:g} deg)")
    robust_ax.axhline(robust_deg, color="k", linestyle=":", linewidth=0.8, label=f"target ({robust_deg:g} deg)")
    noise_ax.set_title("0.5 deg encoder noise")
    robust_ax.set_title("worst of +-50 % mass / friction")
    air_ax.set_title("air, noise run")
    noise_ax.set_ylabel("knee RMSE (deg)")
    robust_ax.set_ylabel("knee RMSE (deg)")
    air_ax.set_ylabel("air (g)")
    for ax in (noise_ax, robust_ax, air_ax):
        ax.set_xscale("log")
        ax.set_xlabel("feedback gains (x the defaults)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    return save_figure(figure, path)
