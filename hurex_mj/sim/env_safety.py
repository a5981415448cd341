"""The safety supervisor and the scenario's faults between an environment's agent and the valves.

Shared by the ``dm_env`` environment (:mod:`hurex_mj.sim.env`) and the Gymnasium ones
(:mod:`hurex_mj.sim.gym_env`, :mod:`hurex_mj.sim.vector_env`), in the order
:class:`hurex_mj.sim.runner.ClosedLoop` uses, so an agent that acts as a controller does
gives, tick for tick, the events a run of the scenario gives:

1. the sensors are read and the scenario's sensor faults applied: that is the observation;
2. the agent's action goes to the supervisor as the controller's answer (latency 0 s),
   which returns the duties the valves get (the safe state's once it has latched);
3. the valve faults (lag) act on those duties and the plant faults are written;
4. the twin is stepped one ``control_timestep``.

The scenario's controller faults (missed, late, raising ticks, non-finite duties) are not
applied: the agent is the controller. A non-finite or malformed action is the agent's
input error (the envs raise :class:`~hurex_mj.core.fields.InputError`), not a watchdog event.

How an agent sees the supervisor: two observation entries, ``safety_tripped`` (0 or 1:
the supervisor has latched a safe state) and ``safety_cause`` (the index in
:data:`SAFETY_CAUSES` of the cause that latched it, -1 while none has), and the end of
the episode at the step that latched it (see the environments' module docs for why it is
a termination).
"""

from __future__ import annotations

from typing import Any

from hurex_mj.core.fields import InputError
from hurex_mj.sim.build import Setup, make_supervisor
from hurex_mj.sim.supervisor import CAUSES

#: The supervisor's causes, in the order ``safety_cause`` indexes (-1: none).
SAFETY_CAUSES: tuple[str, ...] = tuple(CAUSES)
#: ``safety_cause`` while the supervisor has not tripped (or is disabled).
NO_CAUSE = -1


def check_safety_flag(safety: Any) -> bool:
    """An environment's ``safety`` argument: True (the scenario's [safety] supervisor) or False (none)."""
    if not isinstance(safety, bool):
        raise InputError(f"safety = {safety!r} must be True (the scenario's [safety] supervisor) or False (none)")
    return safety


class SafetyLayer:
    """One environment's supervisor (None when disabled) and fault schedule (mutable run state)."""

    def __init__(self, setup: Setup, control_timestep: float, enabled: bool = True) -> None:
        self.twin = setup.twin
        self.supervisor = make_supervisor(setup.scenario, control_timestep) if enabled else None
        self.faults = setup.faults
        self.control_timestep = float(control_timestep)

    def reset(self, measurement: Any) -> Any:
        """A new episode: clear the latch, the events and the faults' state; returns the
        first measurement with the sensor faults applied."""
        if self.supervisor is not None:
            self.supervisor.reset()
        if self.faults is not None:
            self.faults.reset()
        return self.sense(measurement)

    def sense(self, measurement: Any) -> Any:
        """`measurement` as the agent and the supervisor read it (the sensor faults applied)."""
        faults = self.faults
        return measurement if faults is None or not faults.sensors else faults.measure(measurement)

    def duties(self, t: float, measurement: Any, action: tuple[float, float]) -> tuple[float, float]:
        """The duties the valves follow for the tick from `t` s, given the measurement the
        agent acted on and its `action`; writes the plant faults of time `t` into the twin."""
        duties = action
        if self.supervisor is not None:
            duties = self.supervisor.filter(t, measurement, action, 0.0)
        faults = self.faults
        if faults is not None:
            duties = faults.valve_duties(duties, t, self.control_timestep)
            faults.apply_plant(self.twin, t)
        return float(duties[0]), float(duties[1])

    @property
    def tripped(self) -> bool:
        """True once the supervisor has latched a safe state (False when it is disabled)."""
        return self.supervisor is not None and self.supervisor.tripped

    @property
    def cause_index(self) -> int:
        """Index in :data:`SAFETY_CAUSES` of the cause that latched the safe state, or -1."""
        if not self.tripped or not self.supervisor.events:
            return NO_CAUSE
        return SAFETY_CAUSES.index(self.supervisor.events[0].cause)

    @property
    def events(self) -> list[dict[str, Any]]:
        """The supervisor's events of this episode, as dicts (time_s, cause, values, reaction)."""
        return [] if self.supervisor is None else [e.as_dict() for e in self.supervisor.events]

    def observation(self) -> tuple[float, float]:
        """(safety_tripped, safety_cause) as floats, the observation entries."""
        return (1.0 if self.tripped else 0.0), float(self.cause_index)


__all__ = ["check_safety_flag", "SafetyLayer", "SAFETY_CAUSES", "NO_CAUSE"]
