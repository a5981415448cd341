"""PNG figures of runs, drawn with matplotlib's Agg canvas (headless, no pyplot state).

| function | file | content |
|---|---|---|
| :func:`plot_tracking` | `tracking.png` | reference vs actual knee angle, degree vs s (the paper's Figs 6-11), and the measured angle in grey when the sensor is noisy |
| :func:`plot_error` | `error.png` | tracking error (true knee - reference), degree |
| :func:`plot_pressures` | `pressures.png` | PMA pressures, bar gauge |
| :func:`plot_forces` | `forces.png` | cable tensions, N |
| :func:`plot_duties` | `duties.png` | valve duties in [-1, 1] |
| :func:`plot_comparison` | `comparison.png` | several controllers on one scenario: angles and errors |

Every file is written atomically (temporary file, then rename), so an interrupted run
never leaves a half-written PNG under the final name.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Callable, Mapping

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from hurex_mj.runner import RunLog

DPI = 100
_SIZE = (8.0, 3.6)
_PMA_LABELS = ("flexor", "extensor")
_CONTROLLER_LABELS = {"pid": "PID", "ff_pid": "FF+PID"}


def controller_label(name: str) -> str:
    """Display name of a controller ("ff_pid" -> "FF+PID")."""
    return _CONTROLLER_LABELS.get(name, name)


def save_figure(figure: Figure, path: Path | str, dpi: int = DPI) -> Path:
    """Render `figure` to PNG at `path` atomically (temp file in the same folder + rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(figure)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".png", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            figure.savefig(handle, format="png", dpi=dpi)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _axes(title: str, ylabel: str, size: tuple[float, float] = _SIZE) -> tuple[Figure, Axes]:
    figure = Figure(figsize=size, layout="constrained")
    ax = figure.add_subplot()
    ax.set_title(title)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    return figure, ax


def plot_tracking(log: RunLog, path: Path | str, title: str = "Trajectory tracking") -> Path:
    """Reference and actual (true) knee angle, degree vs s; the measurement too when it differs (noise)."""
    figure, ax = _axes(title, "knee angle (deg)")
    if np.max(np.abs(log.knee_measured - log.knee)) > 1e-9:
        ax.plot(log.time, np.degrees(log.knee_measured), color="0.75", linewidth=0.5, label="measured (sensor)")
    ax.plot(log.time, np.degrees(log.reference), "--", color="tab:red", label="reference")
    ax.plot(log.time, np.degrees(log.knee), color="tab:blue", label="actual", linewidth=1.2)
    ax.legend(loc="upper right")
    return save_figure(figure, path)


def plot_error(log: RunLog, path: Path | str, title: str = "Tracking error") -> Path:
    """True knee angle minus reference, degree."""
    figure, ax = _axes(title, "error (deg)")
    ax.plot(log.time, np.degrees(log.knee - log.reference), color="tab:blue", linewidth=0.9)
    ax.axhline(0.0, color="k", linewidth=0.5)
    return save_figure(figure, path)


def _two_channels(log_values: np.ndarray, time: np.ndarray, path: Path | str, title: str, ylabel: str) -> Path:
    figure, ax = _axes(title, ylabel)
    for k, label in enumerate(_PMA_LABELS):
        ax.plot(time, log_values[:, k], label=label, linewidth=0.9)
    ax.legend(loc="upper right")
    return save_figure(figure, path)


def plot_pressures(log: RunLog, path: Path | str, title: str = "PMA pressures") -> Path:
    return _two_channels(log.pressures_bar, log.time, path, title, "pressure (bar gauge)")


def plot_forces(log: RunLog, path: Path | str, title: str = "Cable forces") -> Path:
    return _two_channels(log.cable_forces, log.time, path, title, "tension (N)")


def plot_duties(log: RunLog, path: Path | str, title: str = "Valve duties") -> Path:
    return _two_channels(log.duties, log.time, path, title, "duty (+ fill, - exhaust)")


#: The per-run figures: file stem -> (function, title suffix).
RUN_FIGURES: dict[str, tuple[Callable[..., Path], str]] = {
    "tracking": (plot_tracking, "reference vs actual"),
    "error": (plot_error, "tracking error"),
    "pressures": (plot_pressures, "PMA pressures"),
    "forces": (plot_forces, "cable forces"),
    "duties": (plot_duties, "valve duties"),
}


def plot_run(log: RunLog, out_dir: Path | str, title: str) -> dict[str, Path]:
    """Every per-run figure of :data:`RUN_FIGURES` into `out_dir` (stem.png), titled `title: ...`."""
    out_dir = Path(out_dir)
    return {stem: function(log, out_dir / f"{stem}.png", f"{title}: {suffix}")
            for stem, (function, suffix) in RUN_FIGURES.items()}


def plot_comparison(logs: Mapping[str, RunLog], path: Path | str, title: str) -> Path:
    """Controllers side by side on one scenario: reference and knee angles (top), errors (bottom)."""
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
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right")
    return save_figure(figure, path)
