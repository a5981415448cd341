"""The device's side view with its dimensions (docs/geometry.png), drawn from the compiled model and TwinParams.

Every length is read from what the twin simulates: the bodies' and PMA mounts' positions
from the compiled MJCF (:func:`hurex_mj.plant.model.compile_model`), the rest from
:class:`hurex_mj.physics.params.TwinParams`. ``python -m hurex_mj.analysis.geometry_figure
FILE`` writes the PNG (``make docs`` does, for docs/architecture.md).
"""

from __future__ import annotations

import sys
from pathlib import Path

from matplotlib.figure import Figure
from matplotlib.patches import Circle, FancyBboxPatch

from hurex_mj.analysis.plots import save_figure
from hurex_mj.physics.params import TwinParams
from hurex_mj.plant.model import compile_model

#: The pulley is drawn this many times its size, so that r can be seen beside the legs.
PULLEY_SCALE = 2.0


def device_dimensions(params: TwinParams) -> dict[str, float]:
    """The drawn dimensions in m (side view, theta_k = theta_h = 0), from the compiled model."""
    model, _ = compile_model(params, scene=False)
    thigh, shank = model.body("thigh"), model.body("shank")
    flexor_end = model.site("flexor_pma_end").pos
    flexor_centre = model.geom("flexor_pma_visual").pos
    return {"hip_height": float(thigh.pos[2]), "thigh_length": float(-shank.pos[2]),
            "shank_length": params.shank_length, "shank_com": float(-shank.ipos[2]),
            "pulley_radius": params.pulley_radius, "pma_offset": float(abs(flexor_end[0])),
            "pma_bottom": float(-flexor_end[2]), "pma_length": float(2 * (flexor_centre[2] - flexor_end[2])),
            "initial_contraction": params.initial_contraction}


def _dimension(ax, start: tuple[float, float], end: tuple[float, float], text: str, offset: tuple[float, float]) -> None:
    """A dimension line with arrows at both ends and its text beside the middle."""
    ax.annotate("", xy=end, xytext=start, arrowprops={"arrowstyle": "<->", "lw": 0.8, "color": "0.2"})
    middle = ((start[0] + end[0]) / 2 + offset[0], (start[1] + end[1]) / 2 + offset[1])
    ax.text(*middle, text, fontsize=7, ha="center", va="center", color="0.1",
            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.8})


def draw_geometry(path: Path | str, params: TwinParams | None = None) -> Path:
    """The side view with every dimension labelled, written to `path` (PNG, atomically)."""
    d = device_dimensions(params or TwinParams())
    hip_z = d["hip_height"]
    knee_z = hip_z - d["thigh_length"]
    ankle_z = knee_z - d["shank_length"]
    figure = Figure(figsize=(5.2, 6.4), layout="constrained")
    ax = figure.add_subplot()
    ax.plot([0, 0], [hip_z, knee_z], color="0.35", lw=6, solid_capstyle="round", label="thigh")
    ax.plot([0, 0], [knee_z, ankle_z], color="0.6", lw=6, solid_capstyle="round", label="shank")
    ax.plot(0, knee_z - d["shank_com"], "o", color="C3", ms=5, label="shank centre of mass")
    ax.plot(0, hip_z, "o", color="k", ms=6)
    ax.text(0.02, hip_z + 0.012, "hip hinge (driven)", fontsize=7, va="bottom")
    ax.add_patch(Circle((0, knee_z), PULLEY_SCALE * d["pulley_radius"], fc="#e69a1a", ec="k", lw=0.6,
                        label=f"pulley (drawn x{PULLEY_SCALE:g})"))
    bottom = hip_z - d["pma_bottom"]
    for side, colour, name in ((-1, "C0", "flexor PMA (index 0)"), (1, "C2", "extensor PMA (index 1)")):
        x = side * d["pma_offset"]
        ax.add_patch(FancyBboxPatch((x - 0.012, bottom), 0.024, d["pma_length"], boxstyle="round,pad=0.004",
                                    fc=colour, ec="k", lw=0.5, alpha=0.8, label=name))
        ax.plot([x, side * PULLEY_SCALE * d["pulley_radius"]], [bottom, knee_z], color="k", lw=0.7, ls=":")
    _dimension(ax, (-0.16, hip_z), (-0.16, knee_z), f"thigh {d['thigh_length']:.3g} m", (-0.05, 0))
    _dimension(ax, (-0.16, knee_z), (-0.16, ankle_z), f"shank L = {d['shank_length']:.3g} m", (-0.05, 0))
    _dimension(ax, (0.06, knee_z), (0.06, knee_z - d["shank_com"]), f"centre of mass {d['shank_com']:.3g} m",
               (0.07, 0))
    _dimension(ax, (0.13, bottom), (0.13, bottom + d["pma_length"]), f"PMA {d['pma_length']:.3g} m at rest",
               (0.06, 0))
    top = bottom + d["pma_length"]
    _dimension(ax, (-d["pma_offset"], top + 0.02), (d["pma_offset"], top + 0.02),
               f"PMAs {2 * d['pma_offset']:.3g} m apart", (0, 0.018))
    ax.text(0.07, knee_z, f"knee hinge, pulley r = {d['pulley_radius']:.3g} m;\neq 14's contraction "
            f"offset x_i = {1e3 * d['initial_contraction']:.3g} mm", fontsize=7, va="center")
    ax.set_aspect("equal")
    ax.set_xlim(-0.3, 0.42)
    ax.set_ylim(ankle_z - 0.05, hip_z + 0.08)
    ax.set_xlabel("x, m (forward)")
    ax.set_ylabel("z, m (up)")
    ax.set_title("HuREx knee: side view at theta_k = theta_h = 0", fontsize=9)
    ax.legend(fontsize=6, loc="lower right")
    ax.grid(True, alpha=0.2)
    return save_figure(figure, path)


if __name__ == "__main__":  # python -m hurex_mj.analysis.geometry_figure FILE
    if len(sys.argv) != 2:
        sys.exit("usage: python -m hurex_mj.analysis.geometry_figure FILE.png")
    print(draw_geometry(sys.argv[1]))
