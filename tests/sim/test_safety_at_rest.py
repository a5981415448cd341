"""Issue 26 item 2: [safety] settings that trip at rest are refused when the scenario is loaded.

A ceiling at or below the rest pressure (plus the headroom in which no inlet opens) tripped
at 0 s, was never enforced, and the latched hold masked every later fault; soft limits that
exclude the rest angle trip at 0 s too. The rest state is the plant's, holding the
reference's first angle at the run's initial mean cable tension.
"""

from __future__ import annotations

import math
import re

import pytest

from hurex_mj.sim.scenario import ScenarioError, load_scenario


def _scenario(tmp_path, safety: str):
    path = tmp_path / "rest.toml"
    path.write_text('[reference]\nkind = "sine"\namplitude_deg = 10.0\nperiod_s = 2.0\ncycles = 1.0\n'
                    f"[safety]\n{safety}\n", encoding="utf-8")
    return path


@pytest.mark.parametrize("safety", ["pressure_ceiling_bar = 1e-6",
                                    "pressure_ceiling_bar = 0.5\nceiling_headroom_bar = 1.0"])
def test_a_ceiling_at_or_below_the_rest_pressure_is_refused_naming_the_key_and_range(tmp_path, safety):
    with pytest.raises(ScenarioError) as info:
        load_scenario(_scenario(tmp_path, safety))
    message = str(info.value)
    assert info.value.key == "safety.pressure_ceiling_bar" and message.count("\n") == 0
    low = float(re.search(r"allowed range \(([0-9.]+), 6\] bar", message).group(1))
    assert "rest state" in message and "flexor PMA" in message
    headroom = 1.0 if "headroom" in safety else 0.05
    assert low > headroom  # the rest pressure plus the headroom
    accepted = load_scenario(_scenario(tmp_path, safety.replace(safety.split("\n")[0],
                                                                f"pressure_ceiling_bar = {low + 1e-3}")))
    assert accepted.safety.pressure_ceiling == pytest.approx(low + 1e-3)


def test_soft_limits_that_exclude_the_rest_angle_are_refused(tmp_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(_scenario(tmp_path, "knee_max_deg = -5"))
    assert info.value.key == "safety.knee_max_deg" and "trip at 0 s" in str(info.value)
    assert math.isclose(load_scenario(_scenario(tmp_path, "knee_max_deg = 5")).safety.knee_max, math.radians(5.0))
