"""Reports of the identification: Table 1 and eq 10 beside the paper, J/B/G beside the truth, the [nominal] TOML, plots."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from hurex_mj.identification.device import Estimate
from hurex_mj.identification.pma_bench import BenchData
from hurex_mj.identification.polyfit import ORDERS, SurfaceFit
from hurex_mj.physics import pneumatic_kernel as eq10

#: Table 1 of the paper: R^2, row = force order 1-5, column = contraction order 1-5.
PAPER_TABLE1 = np.array([[0.9202, 0.9756, 0.9978, 0.998, 0.9988], [0.9398, 0.9758, 0.9981, 0.9985, 0.9993],
                         [0.9401, 0.9766, 0.9981, 0.9985, 0.9994], [0.9404, 0.9768, 0.9985, 0.9985, 0.9994],
                         [0.9404, 0.9769, 0.9985, 0.9985, 0.9994]])
#: Eq 10 with its 95 % bounds: name -> (value, low, high).
PAPER_EQ10 = {"p00": (eq10.P00, -0.01198, 0.06198), "p10": (eq10.P10, 0.2071, 0.229),
              "p01": (eq10.P01, 0.0009157, 0.001116), "p20": (eq10.P20, -0.01835, -0.0166),
              "p11": (eq10.P11, -6.867e-05, -2.726e-05), "p30": (eq10.P30, 0.0005117, 0.0005542),
              "p21": (eq10.P21, 6.641e-06, 8.306e-06)}


def r2_markdown(table: np.ndarray) -> str:
    """Table 1's layout: ours / paper / difference per cell."""
    head = "| force order \\ contraction order | " + " | ".join(str(m) for m in ORDERS) + " |"
    rows = [head, "|---" * (len(ORDERS) + 1) + "|"]
    for n in ORDERS:
        cells = [f"{table[n - 1, m - 1]:.4f} / {PAPER_TABLE1[n - 1, m - 1]:.4f} / "
                 f"{table[n - 1, m - 1] - PAPER_TABLE1[n - 1, m - 1]:+.4f}" for m in ORDERS]
        rows.append(f"| {n} | " + " | ".join(cells) + " |")
    return "cells: ours / paper / difference\n\n" + "\n".join(rows)


def coefficients_markdown(surface: SurfaceFit) -> str:
    """The chosen order's coefficients with 95 % bounds, beside eq 10's (poly31 only has them)."""
    rows = ["| coefficient | fitted (95 % bounds) | paper (95 % bounds) | fitted within paper's bounds |",
            "|---|---|---|---|"]
    for name, c, lo, hi in zip(surface.names, surface.coefficients, surface.lower, surface.upper):
        paper = PAPER_EQ10.get(name)
        ref = f"{paper[0]:.4g} ({paper[1]:.4g}, {paper[2]:.4g})" if paper else "-"
        inside = ("yes" if paper[1] <= c <= paper[2] else "no") if paper else "-"
        rows.append(f"| {name} | {c:.4g} ({lo:.4g}, {hi:.4g}) | {ref} | {inside} |")
    return f"P = poly{surface.m}{surface.n}(contraction %, F N), bar; R^2 = {surface.r2:.4f}, " \
           f"RMSE {surface.rmse:.4f} bar, {surface.points} points\n\n" + "\n".join(rows)


def device_markdown(runs: list[list[Estimate]]) -> str:
    rows = ["| seed | quantity | estimate (95 % CI) | truth | error |", "|---|---|---|---|---|"]
    for seed, estimates in enumerate(runs):
        for e in estimates:
            rows.append(f"| {seed} | {e.name} ({e.unit}) | {e.value:.4f} ({e.low:.4f}, {e.high:.4f}) | "
                        f"{e.truth:.4f} | {100 * e.error:+.2f} % |")
    worst = {e.name: max(abs(r[i].error) for r in runs) for i, e in enumerate(runs[0])}
    return "\n".join(rows) + "\n\nlargest |error| over seeds: " + \
        ", ".join(f"{k} {100 * v:.2f} %" for k, v in worst.items())


def toml_fragment(nominal: dict[str, float], comment: str) -> str:
    lines = [f"# {line}" for line in comment.splitlines()] + ["[nominal]"]
    lines += [f"{key} = {value:.6g}" for key, value in nominal.items()]
    return "\n".join(lines) + "\n"


def plot_surface(path: Path, data: BenchData, surface: SurfaceFit) -> None:
    """Fig 3-like: the fitted pressure surface over (contraction, force) with the readings."""
    c, f = np.meshgrid(np.linspace(data.contraction_pct.min(), data.contraction_pct.max(), 30),
                       np.linspace(data.force_n.min(), data.force_n.max(), 30))
    fig = Figure(figsize=(7, 5.5))
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(c, f, surface.evaluate(c, f).reshape(c.shape), alpha=0.5, cmap="viridis")
    ax.scatter(data.contraction_pct, data.force_n, data.pressure_bar, s=4, c="k")
    ax.set_xlabel("contraction (%)")
    ax.set_ylabel("force (N)")
    ax.set_zlabel("pressure (bar)")
    ax.set_title(f"poly{surface.m}{surface.n} fit, R^2 = {surface.r2:.4f}")
    fig.savefig(path, dpi=120)


def plot_loops(path: Path, data: BenchData) -> None:
    """Hysteresis loops: contraction against pressure, rising and falling, per set point."""
    fig = Figure(figsize=(7, 5))
    ax = fig.subplots()
    for n, point in enumerate(np.unique(data.set_point)[::3]):
        sel = data.set_point == point
        colour = f"C{n % 10}"  # one colour per set point: its rising and falling sweeps are one loop
        for rising, style in ((True, "-"), (False, "--")):
            s = sel & (data.rising == rising)
            ax.plot(data.pressure_bar[s], data.contraction_pct[s], style, lw=1, color=colour,
                    label=f"{point:g}" if rising else None)
    ax.set_xlabel("pressure (bar gauge)")
    ax.set_ylabel("contraction (%)")
    ax.set_title("bench sweeps (solid rising, dashed falling)")
    ax.legend(fontsize=6, ncol=2, title="set load (N) or clamp (%)", title_fontsize=6)
    fig.savefig(path, dpi=120)
