"""The force PID's gains are per unit of valve area: a bigger nominal valve keeps the force loop's gain."""

from __future__ import annotations

import pytest

from hurex_mj.controllers import make_controller
from hurex_mj.controllers.gains import REFERENCE_VALVE_AREA_M2, FeedbackGains, valve_gain_factor
from hurex_mj.physics.params import TwinParams


@pytest.mark.parametrize("name", ["pid", "ff_pid"])
def test_the_default_valve_uses_the_declared_gains_unchanged(name: str) -> None:
    controller = make_controller(name)
    gains = FeedbackGains()
    assert TwinParams().valve_area_max == REFERENCE_VALVE_AREA_M2
    assert valve_gain_factor(TwinParams()) == 1.0
    for pid in controller.force_pids:
        assert (pid.kp, pid.ki, pid.kd) == (gains.force_kp, gains.force_ki, gains.force_kd)


@pytest.mark.parametrize("name", ["pid", "ff_pid"])
@pytest.mark.parametrize("area", [1.0e-6, 8.0e-6, 5.0e-5])
def test_gain_times_valve_area_is_the_same_for_every_valve(name: str, area: float) -> None:
    """Loop gain ~ kp A_max (the force rate per unit duty is proportional to the open area)."""
    reference = make_controller(name, force_kd=0.002)
    bigger = make_controller(name, nominal=TwinParams(valve_area_max=area), force_kd=0.002)
    for a, b in zip(reference.force_pids, bigger.force_pids):
        assert b.kp * area == pytest.approx(a.kp * REFERENCE_VALVE_AREA_M2, rel=1e-12)
        assert b.ki * area == pytest.approx(a.ki * REFERENCE_VALVE_AREA_M2, rel=1e-12)
        assert b.kd * area == pytest.approx(a.kd * REFERENCE_VALVE_AREA_M2, rel=1e-12)
        # the anti-windup tracking time depends on gain ratios only: unchanged
        assert b.tracking_time == pytest.approx(a.tracking_time, rel=1e-12)
