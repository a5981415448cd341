"""What the environments show an agent of the safety supervisor, and the agent-mode closed loop they drive.

The ``dm_env`` environment (:mod:`hurex_mj.envs.dm_env`) and the Gymnasium ones
(:mod:`hurex_mj.envs.gym_env`, :mod:`hurex_mj.envs.vector_env`) drive a
:class:`hurex_mj.sim.runner.ClosedLoop` in agent mode (:func:`agent_loop`): the agent's
action is the controller's answer for that tick (latency 0 s), and everything else is the
tick of a run of the scenario, in its order, so an agent that acts as a controller does
gives, tick for tick, the log and the events a run of the scenario gives. The observation
is the tick's reading with the sensor faults applied; the supervisor turns the action into
the duties the valves get (the safe state's once it has latched); the valve faults act on
them and the plant faults are written; the twin is stepped one ``control_timestep``.

The scenario's controller faults (missed, late, raising ticks, non-finite duties) are not
applied: the agent is the controller. A non-finite or malformed action is the agent's
input error (the envs raise :class:`~hurex_mj.core.fields.InputError`), not a watchdog event.

How an agent sees the supervisor (:class:`SafetyView`): two observation entries,
``safety_tripped`` (0 or 1: the supervisor has latched a safe state) and ``safety_cause``
(the index in :data:`SAFETY_CAUSES` of the cause that latched it, -1 while none has), and
the end of the episode at the step whose reading latched it: the loop hands each reading to
the supervisor as it is taken (:meth:`hurex_mj.sim.supervisor.Supervisor.inspect`), so a
reading that trips it, a NaN included, is shown with the trip, never acted on, as in a run
(see the environments' module docs for why it is a termination).
"""

from __future__ import annotations

from typing import Any

from hurex_mj.core.fields import Field, InputError
from hurex_mj.sim.build import Setup, make_supervisor
from hurex_mj.sim.runner import ClosedLoop
from hurex_mj.sim.supervisor import CAUSES, Supervisor

#: The supervisor's causes, in the order ``safety_cause`` indexes (-1: none).
SAFETY_CAUSES: tuple[str, ...] = tuple(CAUSES)
#: ``safety_cause`` while the supervisor has not tripped (or is disabled).
NO_CAUSE = -1


#: An environment's action period, declared once for the dm_env and Gymnasium envs (the
#: twin must also hold it in whole timesteps: checked against the scenario's timestep).
CONTROL_TIMESTEP = Field("s", 0.0, 1.0, "chosen: at most a second per action; the twin steps whole timesteps",
                         low_open=True)


def check_control_timestep(value: Any) -> float:
    """`value` as the env's action period, s, or an InputError naming ``control_timestep`` and its range."""
    return float(CONTROL_TIMESTEP.check("control_timestep", value))


def check_safety_flag(safety: Any) -> bool:
    """An environment's ``safety`` argument: True (the scenario's [safety] supervisor) or False (none)."""
    if not isinstance(safety, bool):
        raise InputError(f"safety = {safety!r} must be True (the scenario's [safety] supervisor) or False (none)")
    return safety


def agent_loop(setup: Setup, control_timestep: float, safety: bool = True) -> ClosedLoop:
    """The closed loop of `setup`'s scenario with an agent acting every `control_timestep` s:
    its supervisor (at that period; none when `safety` is False) and its fault schedule."""
    supervisor = make_supervisor(setup.scenario, control_timestep) if safety else None
    return ClosedLoop(setup.twin, None, setup.reference, setup.duration, initial_mean_force=setup.initial_mean_force,
                      supervisor=supervisor, faults=setup.faults, sample_time=control_timestep)


class SafetyView:
    """An environment's supervisor (None when disabled) as the agent sees it; it decides nothing."""

    def __init__(self, supervisor: Supervisor | None) -> None:
        self.supervisor = supervisor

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


__all__ = ["check_safety_flag", "agent_loop", "SafetyView", "SAFETY_CAUSES", "NO_CAUSE"]
