"""The safety supervisor stays silent on every shipped scenario without a fault.

Fast: each fault-free scenario with its own sensors, both its controllers, the first
seconds. Slow (CI): every fault-free scenario with realistic sensors over 20 noise seeds,
in lockstep (:func:`hurex_mj.experiments.fault_checks.false_alarms`). Any event is a false
alarm: the test prints them all.
"""

from __future__ import annotations

import pytest

from hurex_mj.experiments.fault_checks import false_alarms
from hurex_mj.sim.build import build
from hurex_mj.sim.lockstep import LoopSpec, run_lockstep
from hurex_mj.sim.scenario import load_scenario, shipped_scenarios


def _fault_free() -> list[str]:
    return sorted(p.stem for p in shipped_scenarios() if not load_scenario(p.stem).faults)


def test_there_are_fault_free_scenarios_to_check():
    names = _fault_free()
    assert "nominal_sine" in names and "muscle_physical" in names and len(names) >= 15


def test_no_event_in_the_first_seconds_of_any_fault_free_scenario():
    specs, labels = [], []
    for name in _fault_free():
        scenario = load_scenario(name)
        for controller in scenario.run.controllers:
            setup = build(scenario, controller, duration=3.0)
            assert setup.supervisor is not None  # on by default
            specs.append(LoopSpec.of(setup))
            labels.append((name, controller))
    logs = run_lockstep(specs, threads=2)
    events = [(label, event) for label, log in zip(labels, logs) for event in log.events]
    assert not events, events


@pytest.mark.slow
def test_no_false_alarm_with_realistic_sensors_over_20_seeds():
    found = false_alarms(_fault_free(), range(20), duration=20.0, threads=2)
    assert not found, found[:10]
