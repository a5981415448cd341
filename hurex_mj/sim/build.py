"""Build a scenario into the objects of one run (twin, controller, reference), and run it.

:func:`build` makes fresh objects for one scenario x controller; :func:`run_scenario`
runs them with :func:`hurex_mj.sim.runner.run`. The run's initial mean cable tension is
the scenario's to choose: ``[run] initial_mean_force_n``, else the controller's
``cocontraction_force`` option as the scenario sets it, else the default co-contraction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from hurex_mj.core.units import PA_PER_BAR
from hurex_mj.plant.faults import FaultSchedule
from hurex_mj.plant.twin import KneeTwin, PhysicallyImpossibleState
from hurex_mj.plant.valves import ProportionalValves
from hurex_mj.sim import runner
from hurex_mj.sim.runlog import RunLog
from hurex_mj.sim.scenario import (
    Scenario,
    check_buildable,
    initial_mean_force,
    make_controller,
    make_reference,
    run_duration,
)
from hurex_mj.sim.supervisor import Supervisor


@dataclass(frozen=True)
class Setup:
    """Everything one run needs: the objects are fresh and owned by this run."""

    scenario: Scenario
    controller_name: str
    twin: KneeTwin
    controller: Any
    reference: Any
    duration: float
    initial_mean_force: float
    supervisor: Supervisor | None = None
    faults: FaultSchedule | None = None


def build(scenario: Scenario, controller_name: str, *, duration: float | None = None,
          backend: str | None = None) -> Setup:
    """A fresh twin (the plant, sensors, valves, loads, hip of the reference), controller and reference.

    `backend` overrides the scenario's ``[run] backend``."""
    reference = make_reference(scenario)
    controller = make_controller(scenario, controller_name)
    valves = ProportionalValves(scenario.plant.valve_area_max, scenario.valve_area_scale, scenario.valve_leak_area)
    twin = KneeTwin(scenario.plant, hip=getattr(reference, "hip", None), valves=valves, sensors=scenario.sensors,
                    knee_loads=scenario.disturbances, seed=scenario.run.seed, backend=backend or scenario.run.backend,
                    muscle=scenario.muscle)
    return Setup(scenario, controller_name, twin, controller, reference,
                 run_duration(scenario, reference, duration), initial_mean_force(scenario, controller_name),
                 make_supervisor(scenario, controller.sample_time),
                 FaultSchedule(scenario.faults, scenario.plant.supply_pressure_bar * PA_PER_BAR) if scenario.faults else None)


def make_supervisor(scenario: Scenario, sample_time: float) -> Supervisor | None:
    """The scenario's supervisor (None with ``[safety] enabled = false``). It knows the
    nominal device only: the controllers' model and the nominal valves."""
    if not scenario.safety.enabled:
        return None
    nominal = scenario.nominal
    return Supervisor(scenario.safety, nominal, sample_time, (nominal.valve_area_max,) * 2,
                      knee_noise=scenario.sensors.knee.noise_std,
                      pressure_noise=scenario.sensors.pressures_bar.noise_std,
                      hip_noise=scenario.sensors.hip.noise_std, hip_delay=scenario.sensors.hip.delay,
                      force_noise=scenario.sensors.cable_forces.noise_std)


def run_scenario(scenario: Scenario, controller_name: str, *, duration: float | None = None,
                 progress: Callable[[float], None] | None = None) -> RunLog:
    """Build and run one scenario with one controller; returns the RunLog.

    A PhysicallyImpossibleState is re-raised with the scenario, the controller and the
    simulated time as attributes and in its message.
    """
    setup = build(scenario, controller_name, duration=duration)
    try:
        return runner.run(setup.twin, setup.controller, setup.reference, setup.duration,
                          initial_mean_force=setup.initial_mean_force, progress=progress,
                          supervisor=setup.supervisor, faults=setup.faults)
    except PhysicallyImpossibleState as exc:
        raise exc.during(scenario.name, controller_name, setup.twin.time) from exc


__all__ = ["Setup", "build", "run_scenario", "make_supervisor", "run_duration", "initial_mean_force", "make_reference",
           "make_controller", "check_buildable"]
