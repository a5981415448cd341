"""The geometry drawing (docs/geometry.png) shows the dimensions the twin simulates (issue 24)."""

from __future__ import annotations

import dataclasses

import pytest

from hurex_mj.analysis import geometry_figure
from hurex_mj.physics.params import TwinParams


def test_the_drawn_dimensions_are_the_simulated_ones() -> None:
    params = dataclasses.replace(TwinParams(), shank_length=0.5, thigh_length=0.4, pulley_radius=0.018)
    d = geometry_figure.device_dimensions(params)
    assert d["thigh_length"] == pytest.approx(0.4) and d["shank_length"] == 0.5
    assert d["shank_com"] == pytest.approx(0.25)  # a rod's centre, as the model's inertial says
    assert d["pulley_radius"] == 0.018 and d["pma_length"] == pytest.approx(0.3)  # DMSP-40-300N


def test_the_drawing_labels_each_dimension(tmp_path, monkeypatch) -> None:
    drawn = {}
    monkeypatch.setattr(geometry_figure, "save_figure", lambda figure, path: drawn.setdefault("figure", figure))
    geometry_figure.draw_geometry(tmp_path / "geometry.png")
    texts = " ".join(t.get_text() for t in drawn["figure"].axes[0].texts)
    for label in ("thigh 0.42 m", "shank L = 0.45 m", "centre of mass 0.225 m", "PMA 0.3 m", "r = 0.02 m",
                  "x_i = 15 mm"):
        assert label in texts, (label, texts)
