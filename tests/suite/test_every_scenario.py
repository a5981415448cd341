"""Every shipped scenario with every controller runs a short closed loop from rest on its reference."""

import numpy as np
import pytest

from hurex_mj.sim.build import run_scenario
from hurex_mj.sim.scenario import load_scenario, shipped_scenarios

SHIPPED = [p.stem for p in shipped_scenarios()]
#: Simulated seconds per run: long enough for a few controller ticks.
SHORT = 0.3


@pytest.mark.parametrize("name", SHIPPED)
@pytest.mark.parametrize("controller", ["pid", "ff_pid"])
def test_every_shipped_scenario_runs_on_a_short_horizon(name, controller):
    log = run_scenario(load_scenario(name), controller, duration=SHORT)
    ticks = int(round(SHORT / 0.01))
    assert log.time.shape == (ticks + 1,)
    assert log.time[-1] == pytest.approx(SHORT)
    assert np.all(np.isfinite(log.knee)) and np.all(np.isfinite(log.pressures_bar))
    assert log.knee[0] == pytest.approx(log.reference[0])  # starts at rest on the reference
