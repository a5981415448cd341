"""Sweep figures a researcher can read (issue 24): units users speak, legends by value, shared y, no seed axis, the target."""

from __future__ import annotations

import itertools

import pytest

from hurex_mj.analysis import sweep_plots
from hurex_mj.analysis.sweep_plots import axis_label, plot_sweep

STRIDES = [1.1, 1.5, 2.0, 16.0]
AREAS = [1e-6, 2e-6, 5e-6]


@pytest.fixture
def figures(monkeypatch):
    """The figures plot_sweep makes, by file name, instead of PNG files."""
    made = {}

    def keep(figure, path):
        made[path.name] = figure
        return path
    monkeypatch.setattr(sweep_plots, "save_figure", keep)
    return made


def grid_rows() -> list[dict]:
    rows = []
    for area, stride, controller in itertools.product(AREAS, STRIDES, ("pid", "ff_pid")):
        rmse = (0.5 if controller == "pid" else 5.0) * stride * 1e-6 / area
        rows.append({"status": "ok", "controller": controller, "nominal.valve_area_max_m2": area,
                     "reference.stride_period_s": stride, "rmse_deg": rmse, "air_used_g": 1.0})
    return rows


def test_axis_labels_name_the_quantity_in_the_unit_users_speak() -> None:
    assert axis_label("nominal.valve_area_max_m2") == ("valve area max, mm$^2$", 1e6)
    assert axis_label("reference.stride_period_s") == ("stride period, s", 1.0)
    assert axis_label("plant.shank_mass_scale") == ("shank mass, x nominal", 1.0)
    assert axis_label("sensors.knee_noise_deg") == ("knee noise, deg", 1.0)


def test_a_grid_plot_sorts_its_legend_by_value_shares_y_and_draws_the_target(figures, tmp_path) -> None:
    keys = ("nominal.valve_area_max_m2", "reference.stride_period_s")
    plot_sweep(grid_rows(), keys, "grid", ("ff_pid", "pid"), tmp_path, targets={"rmse_deg": 2.0},
               target_controllers=("ff_pid",))
    figure = figures["rmse_deg_vs_nominal_valve_area_max_m2.png"]
    left, right = figure.axes[:2]
    labels = [line.get_label() for line in left.get_lines()]
    assert labels == [f"stride period = {s:g} s" for s in STRIDES] + ["target 2"]
    assert left.get_xlabel() == "valve area max, mm$^2$" and left.get_ylabel() == "RMSE, deg"
    assert [t.get_text() for t in left.get_legend().get_texts()][-1] == "target 2"  # in the legend too
    assert not [line for line in right.get_lines() if line.get_label().startswith("target")]  # FF+PID's only
    assert left.get_ylim() == right.get_ylim()  # one y scale for both controllers
    assert min(left.get_lines()[0].get_xdata()) == pytest.approx(1.0)  # mm^2, not m^2


def test_no_figure_is_drawn_against_the_random_seed(figures, tmp_path) -> None:
    rows = [{"status": "ok", "controller": c, "plant.shank_mass_scale": 0.5 + k / 50, "run.seed": 1000 + k,
             "rmse_deg": 0.1 + k / 500, "air_used_g": 1.0} for k in range(40) for c in ("pid", "ff_pid")]
    plot_sweep(rows, ("plant.shank_mass_scale", "run.seed"), "latin_hypercube", ("pid", "ff_pid"), tmp_path,
               targets={"rmse_deg": 0.3})
    assert "rmse_deg_vs_plant_shank_mass_scale.png" in figures
    assert not [name for name in figures if "seed" in name]
    distribution = figures["distribution_rmse_deg.png"]
    assert any(line.get_label() == "target 0.3" for line in distribution.axes[0].get_lines())
