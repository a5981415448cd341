"""Figures of a sweep: metric vs each axis per controller, heat maps of two-axis grids, distributions of Monte Carlo runs.

| file (under `plots/`) | when | content |
|---|---|---|
| `<metric>_vs_<axis>.png` | every numeric axis but the seed | per controller: lines for a grid (one per value of the other axis of a two-axis grid, else the median over the other axes), scatter with a binned-median trend for a random design |
| `heatmap_<metric>.png` | two-axis grids | per controller, the metric over the grid (log colour scale), each cell labelled |
| `distribution_<metric>.png` | random designs | histogram and empirical CDF per controller |

Metrics drawn: `rmse_deg` and `air_used_g` (:data:`METRICS`); failed runs are left out
(SWEEP.md counts them). Axes are labelled with the quantity and the unit users speak
(:func:`axis_label`: valve area in mm^2, not m^2), legends are sorted by value, the
controllers' panels share their y scale, and a study's target is drawn where it has one. Every file is written atomically (:func:`hurex_mj.analysis.plots.save_figure`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from hurex_mj.analysis.plots import save_figure
from hurex_mj.analysis.records import controller_label

METRICS = {"rmse_deg": "RMSE, deg", "air_used_g": "air used, g"}
#: Bins of the trend line through a random design's scatter.
TREND_BINS = 10
#: An axis key's unit suffix -> (the unit users speak, factor from the key's SI unit to it).
DISPLAY_UNITS: dict[str, tuple[str, float]] = {
    "m2": ("mm$^2$", 1e6), "m": ("mm", 1e3), "s": ("s", 1.0), "deg": ("deg", 1.0), "deg_s": ("deg/s", 1.0),
    "bar": ("bar", 1.0), "pa": ("bar", 1e-5), "n": ("N", 1.0), "nm": ("N m", 1.0), "kg": ("kg", 1.0),
    "scale": ("x nominal", 1.0),
}
#: Axes that are no quantity: the random seed (a plot against it shows noise, nothing else).
NOT_PLOTTED = ("seed",)


def quantity_unit(key: str) -> tuple[str, str, float]:
    """("valve area max", "mm^2", 1e6) for "nominal.valve_area_max_m2": the quantity in
    words, the unit users speak, and the factor from the key's SI value to that unit."""
    name = key.rsplit(".", 1)[-1]
    for suffix in sorted(DISPLAY_UNITS, key=len, reverse=True):
        if name.endswith("_" + suffix):
            unit, factor = DISPLAY_UNITS[suffix]
            return name[: -len(suffix) - 1].replace("_", " "), unit, factor
    return name.replace("_", " "), "", 1.0


def axis_label(key: str) -> tuple[str, float]:
    """("valve area max, mm^2", 1e6): an axis label and the factor to its unit."""
    quantity, unit, factor = quantity_unit(key)
    return (f"{quantity}, {unit}" if unit else quantity), factor


def _order(value: Any) -> tuple:
    """Numbers by value, then anything else by its text (a legend reads 1.1, 1.5, 2, 16)."""
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    return (0, float(value), "") if number else (1, 0.0, str(value))


def slug(key: str) -> str:
    """A file-name part for an axis key (keys are checked: lower case letters, digits, '_', '.')."""
    return key.replace(".", "_")


def _numeric(values: Sequence[Any]) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def _log_axis(values: Sequence[float]) -> bool:
    positive = [v for v in values if v > 0]
    return len(positive) == len(values) and len(values) > 1 and max(positive) / min(positive) > 20.0


def _finite(rows: Sequence[dict[str, Any]], metric: str) -> list[dict[str, Any]]:
    return [r for r in rows if r["status"] == "ok" and isinstance(r.get(metric), (int, float))
            and math.isfinite(r[metric])]


def _vs_axis(rows: Sequence[dict[str, Any]], keys: Sequence[str], key: str, metric: str, design: str,
             controllers: Sequence[str], path: Path, target: float | None = None,
             target_controllers: Sequence[str] = ()) -> Path:
    figure = Figure(figsize=(4.2 * len(controllers), 3.6), layout="constrained")
    # One y scale for the controllers' panels: they are compared side by side.
    axes = figure.subplots(1, len(controllers), squeeze=False, sharey=True)[0]
    others = [k for k in keys if k != key]
    xlabel, xfactor = axis_label(key)
    for ax, name in zip(axes, controllers):
        mine = _finite([r for r in rows if r["controller"] == name], metric)
        x = np.array([xfactor * float(r[key]) for r in mine])
        y = np.array([float(r[metric]) for r in mine])
        if design == "grid" and len(others) == 1:
            other = others[0]
            quantity, unit, ofactor = quantity_unit(other)
            for value in sorted({r[other] for r in mine}, key=_order):
                line = sorted((xfactor * float(r[key]), float(r[metric])) for r in mine if r[other] == value)
                shown = f"{ofactor * value:g} {unit}".strip() if _order(value)[0] == 0 else str(value)
                ax.plot(*zip(*line), marker="o", ms=3, label=f"{quantity} = {shown}")
            if mine:
                ax.legend(fontsize=6)
        elif design == "grid":
            for value in sorted(set(x)):
                ax.plot([value] * int(np.sum(x == value)), y[x == value], ".", color="0.7", ms=3)
            if len(x):
                levels = sorted(set(x))
                ax.plot(levels, [float(np.median(y[x == v])) for v in levels], "o-", label="median")
                ax.legend(fontsize=7)
        else:
            ax.plot(x, y, ".", ms=2, alpha=0.5)
            if len(x) >= 2 * TREND_BINS:
                edges = np.quantile(x, np.linspace(0.0, 1.0, TREND_BINS + 1))
                index = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, TREND_BINS - 1)
                centres = [float(np.median(x[index == b])) for b in range(TREND_BINS) if np.any(index == b)]
                medians = [float(np.median(y[index == b])) for b in range(TREND_BINS) if np.any(index == b)]
                ax.plot(centres, medians, "-", color="C3", lw=2, label="binned median")
                ax.legend(fontsize=7)
        if len(x) and _log_axis(list(x)):
            ax.set_xscale("log")
        if len(y) and np.all(y > 0) and y.max() / max(y.min(), 1e-300) > 50.0:
            ax.set_yscale("log")
        if target is not None and name in target_controllers:
            ax.axhline(target, color="C3", ls="--", lw=1, label=f"target {target:g}")
            ax.legend(fontsize=6)
        ax.set_title(controller_label(name))
        ax.set_xlabel(xlabel)
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel(METRICS[metric])
    return save_figure(figure, path)


def _heatmap(rows: Sequence[dict[str, Any]], keys: Sequence[str], metric: str, controllers: Sequence[str],
             path: Path) -> Path:
    first, second = keys
    xs = sorted({r[first] for r in rows}, key=_order)
    ys = sorted({r[second] for r in rows}, key=_order)
    (_, xfactor), (_, yfactor) = axis_label(first), axis_label(second)
    figure = Figure(figsize=(5.0 * len(controllers), 4.2), layout="constrained")
    axes = figure.subplots(1, len(controllers), squeeze=False)[0]
    values = [float(r[metric]) for r in _finite(rows, metric)]
    positive = [v for v in values if v > 0]
    norm = LogNorm(min(positive), max(positive)) if positive and max(positive) > min(positive) else None
    for ax, name in zip(axes, controllers):
        grid = np.full((len(ys), len(xs)), np.nan)
        for r in _finite([r for r in rows if r["controller"] == name], metric):
            grid[ys.index(r[second]), xs.index(r[first])] = float(r[metric])
        image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis", norm=norm)
        for (j, i), value in np.ndenumerate(grid):
            if math.isfinite(value):
                ax.text(i, j, f"{value:.2g}", ha="center", va="center", fontsize=6, color="w")
        ax.set_xticks(range(len(xs)), [f"{xfactor * v:.3g}" if _order(v)[0] == 0 else str(v) for v in xs],
                      rotation=45, fontsize=7)
        ax.set_yticks(range(len(ys)), [f"{yfactor * v:.3g}" if _order(v)[0] == 0 else str(v) for v in ys],
                      fontsize=7)
        ax.set_xlabel(axis_label(first)[0])
        ax.set_ylabel(axis_label(second)[0])
        ax.set_title(f"{controller_label(name)}: {METRICS[metric]}")
        figure.colorbar(image, ax=ax)
    return save_figure(figure, path)


def _distribution(rows: Sequence[dict[str, Any]], metric: str, controllers: Sequence[str], path: Path,
                  target: float | None = None) -> Path:
    figure = Figure(figsize=(9.0, 3.6), layout="constrained")
    hist, ecdf = figure.subplots(1, 2)
    for name in controllers:
        y = np.sort([float(r[metric]) for r in _finite([r for r in rows if r["controller"] == name], metric)])
        if not len(y):
            continue
        hist.hist(y, bins=min(50, max(5, len(y) // 10)), alpha=0.5, label=controller_label(name))
        ecdf.step(y, np.arange(1, len(y) + 1) / len(y), where="post", label=controller_label(name))
    hist.set_xlabel(METRICS[metric])
    hist.set_ylabel("runs")
    ecdf.set_xlabel(METRICS[metric])
    ecdf.set_ylabel("fraction of runs <= x")
    if target is not None:
        for ax in (hist, ecdf):
            ax.axvline(target, color="C3", ls="--", lw=1, label=f"target {target:g}")
    for ax in (hist, ecdf):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    return save_figure(figure, path)


def plot_sweep(rows: Sequence[dict[str, Any]], keys: Sequence[str], design: str, controllers: Sequence[str],
               folder: Path, targets: Mapping[str, float] | None = None,
               target_controllers: Sequence[str] | None = None) -> dict[str, Path]:
    """Every figure of the module's table that the rows allow; returns name -> path.
    `targets` (metric -> threshold, e.g. the study's 0.3 deg) are drawn as dashed lines on
    the panels of `target_controllers` (default: every controller's)."""
    files: dict[str, Path] = {}
    targets = dict(targets or {})
    on = tuple(controllers if target_controllers is None else target_controllers)
    ok = [r for r in rows if r["status"] == "ok"]
    if not ok:
        return files
    for metric in METRICS:
        target = targets.get(metric)
        for key in keys:
            if _numeric([r[key] for r in ok]) and key.rsplit(".", 1)[-1] not in NOT_PLOTTED:
                name = f"{metric}_vs_{slug(key)}"
                files[name] = _vs_axis(ok, keys, key, metric, design, controllers, folder / f"{name}.png", target,
                                       on)
        if design == "grid" and len(keys) == 2:
            files[f"heatmap_{metric}"] = _heatmap(ok, keys, metric, controllers, folder / f"heatmap_{metric}.png")
        if design != "grid":
            files[f"distribution_{metric}"] = _distribution(ok, metric, controllers,
                                                            folder / f"distribution_{metric}.png", target)
    return files


__all__ = ["plot_sweep", "slug", "axis_label", "quantity_unit", "METRICS"]
