"""The feed-forward's pressure surface: eq 10 by default, or coefficients identified in its layout."""

from __future__ import annotations

import pytest

from hurex_mj.controllers import make_controller
from hurex_mj.core.fields import FieldError
from hurex_mj.physics import pneumatic_kernel as kernel
from hurex_mj.plant.twin import KneeTwin
from hurex_mj.sim.scenario import ScenarioError, load_scenario
from hurex_mj.tasks.references import make_reference


def _duties(controller, ticks=300):
    reference = make_reference("sine")
    controller.reset()
    out = []
    measurement = KneeTwin().reset()
    for k in range(ticks):
        out.append(controller.step(0.01 * k, measurement, reference.sample(0.01 * k)))
    return out


def test_the_paper_coefficients_give_exactly_the_default():
    default = make_controller("ff_pid")
    explicit = make_controller("ff_pid", eq10_coefficients=kernel.EQ10)
    assert _duties(default) == _duties(explicit)


def test_another_surface_changes_the_model_pressures():
    shifted = list(kernel.EQ10)
    shifted[0] += 0.3  # p00: 0.3 bar more at every point of the surface
    default, other = make_controller("ff_pid"), make_controller("ff_pid", eq10_coefficients=shifted)
    for controller in (default, other):
        controller.pma_flow(0.03, 0.0, 300.0, 0.0)
    p_default = default.pma_flow(0.03, 0.0, 300.0, 0.0)[0]
    p_other = other.pma_flow(0.03, 0.0, 300.0, 0.0)[0]
    assert p_other - p_default == pytest.approx(0.3e5, rel=1e-9)


@pytest.mark.parametrize("value, match", [([1.0, 2.0], "must be 7 numbers"), ([0.0] * 6 + [5e3], r"\[6\] \(p21\)"),
                                          ("eq10", "must be 7 numbers")])
def test_a_bad_surface_names_the_key_and_the_layout(value, match):
    with pytest.raises(FieldError, match=match):
        make_controller("ff_pid", eq10_coefficients=value)


def test_the_shipped_identified_scenario_carries_a_surface():
    scenario = load_scenario("muscle_physical_identified")
    assert scenario.muscle == "physical"
    surface = scenario.options_for("ff_pid")["eq10_coefficients"]
    assert len(surface) == 7 and tuple(surface) != kernel.EQ10


def test_a_scenario_rejects_a_bad_surface_naming_the_key(tmp_path):
    path = tmp_path / "bad_surface.toml"
    path.write_text('[reference]\nkind = "sine"\n[controller.ff_pid]\neq10_coefficients = [1.0, 2.0, 3.0]\n')
    with pytest.raises(ScenarioError, match="eq10_coefficients"):
        load_scenario(path)
