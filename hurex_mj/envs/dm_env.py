"""A ``dm_env`` environment around the twin, for learning agents and external controllers.

``env = hurex_mj.envs.dm_env.load("nominal_sine")`` builds one from any scenario (by name or
path): the scenario's plant, sensors, valves, patient and disturbances, and its
reference as the task. The agent acts at the control rate (10 ms by default, zero-order
hold) through the twin's public ``step``, so the physical-state checks stay on.

Action: ``BoundedArray`` shape (2,), float64, in [-1, 1]: the signed valve duties of the
flexor (0) and extensor (1) PMA (u > 0 fills from the supply, u < 0 exhausts). Finite
values outside [-1, 1] are clipped, as the twin clips them; a non-finite value, another
shape or a non-real dtype raises :class:`~hurex_mj.core.fields.InputError` naming the
action spec (before anything is stepped).

Observation (an ``OrderedDict`` of float64 arrays, the sensor readings, never ground truth):

| key | shape | unit |
|---|---|---|
| `knee` | (1,) | rad, + = flexion |
| `knee_velocity` | (1,) | rad/s |
| `hip` | (1,) | rad, + = extension |
| `cable_forces` | (2,) | N |
| `pressures_bar` | (2,) | bar gauge |
| `reference` | (4,) | desired knee angle rad, velocity rad/s, acceleration rad/s^2, prescribed hip angle rad |
| `safety_tripped` | (1,) | 1 once the safety supervisor has latched a safe state, else 0 |
| `safety_cause` | (1,) | index in :data:`hurex_mj.envs.agent_safety.SAFETY_CAUSES` of the cause that latched it, -1 while none |

The readings include the scenario's sensor faults; its plant and valve faults act on the
twin; its controller faults do not apply (the agent is the controller). The env drives a
:class:`hurex_mj.sim.runner.ClosedLoop` in agent mode (:mod:`hurex_mj.envs.agent_safety`): a
tick in the order of a run of the scenario; ``env.loop.run_log()`` is the episode's RunLog.

Reward per step: ``1 / (1 + (e / 1 deg)^2)`` with e the TRUE knee tracking error after
the step (1 on the reference, 0.5 at 1 deg off). Discount 1. The episode lasts the
scenario's run duration and starts, like every run of the scenario, at rest at the
reference's initial angle with the pressures that hold it at the scenario's initial mean
cable tension (:func:`hurex_mj.sim.build.initial_mean_force`).

Safety supervisor: on by default, configured by the scenario's ``[safety]`` table
(``safety=False`` or ``[safety] enabled = false`` runs the bare agent). It stands between
the action and the valves, and checks each reading as it is taken. The step whose reading
trips it (it latches a safe state; a run of the scenario refuses the answer to that reading)
is the last of the episode: ``dm_env.termination`` (discount 0), with that step's reward
and ``safety_tripped`` = 1 in its observation; ``events`` lists what was logged. A
termination rather than a truncation: once latched the supervisor owns the valves until
an operator resets it, so nothing the agent does changes what follows, and the value of
that state to the agent is zero, not a bootstrap from a future it controls (a truncation,
discount 1, would teach that tripping costs nothing). Since every reward is >= 0, ending
early forfeits the rest of the episode's reward: tripping is penalised by itself.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from pathlib import Path

import dm_env
import numpy as np
from dm_env import specs

from hurex_mj.core.fields import InputError
from hurex_mj.envs.agent_safety import SafetyView, agent_loop, check_control_timestep, check_safety_flag
from hurex_mj.sim import scenario as scenarios
from hurex_mj.sim.build import build

#: Tracking error at which the reward halves, rad (1 degree).
REWARD_SCALE_RAD = math.radians(1.0)


class KneeEnv(dm_env.Environment):
    """The twin as a ``dm_env.Environment`` tracking a scenario's reference (see module doc)."""

    def __init__(self, scenario: scenarios.Scenario, *, control_timestep: float = 0.01,
                 duration: float | None = None, safety: bool = True) -> None:
        check_safety_flag(safety)
        control_timestep = check_control_timestep(control_timestep)
        setup = build(scenario, scenario.run.controllers[0], duration=duration)
        self.scenario = scenario
        self.twin = setup.twin
        self.reference = setup.reference
        self.duration = setup.duration
        dt = self.twin.params.timestep
        steps = round(control_timestep / dt)
        if steps < 1 or abs(steps * dt - control_timestep) > 1e-9:
            raise InputError(f"control_timestep = {control_timestep!r} s must be a whole number (>= 1) of "
                             f"timesteps of {dt:g} s")
        self.control_timestep = control_timestep
        self._n_steps = int(round(self.duration / control_timestep))
        if self._n_steps < 1:
            raise InputError(f"duration = {self.duration!r} s is shorter than one control_timestep "
                             f"of {control_timestep:g} s")
        #: The closed loop the env drives (agent mode); ``loop.run_log()`` is the episode's log so far.
        self.loop = agent_loop(setup, control_timestep, safety)
        self.safety = SafetyView(self.loop.supervisor)
        self._needs_reset = True

    @property
    def measurement(self):
        """The last sensor reading (sensor faults applied): what the observation shows."""
        return self.loop.measurement

    def reset(self) -> dm_env.TimeStep:
        self.loop.reset()
        self._needs_reset = False
        return dm_env.restart(self._observation())

    def step(self, action) -> dm_env.TimeStep:
        if self._needs_reset:
            return self.reset()
        duties = _duties(action)
        loop = self.loop
        self.twin.step(loop.act((float(duties[0]), float(duties[1]))), self.control_timestep)
        loop.observe()
        error = self.twin.knee - loop.reference_sample.angle
        reward = 1.0 / (1.0 + (error / REWARD_SCALE_RAD) ** 2)
        if loop.tick >= self._n_steps or self.safety.tripped:
            self._needs_reset = True
            loop.finish()
            return dm_env.termination(reward, self._observation())
        return dm_env.transition(reward, self._observation())

    def _observation(self) -> OrderedDict:
        measurement, ref = self.loop.measurement, self.loop.reference_sample  # the reference at the reading's time
        tripped, cause = self.safety.observation()
        return OrderedDict(
            knee=np.array([measurement.knee]), knee_velocity=np.array([measurement.knee_velocity]),
            hip=np.array([measurement.hip]), cable_forces=np.asarray(measurement.cable_forces, float).copy(),
            pressures_bar=np.asarray(measurement.pressures_bar, float).copy(),
            reference=np.array([ref.angle, ref.velocity, ref.acceleration, ref.hip_angle]),
            safety_tripped=np.array([tripped]), safety_cause=np.array([cause]))

    @property
    def events(self) -> list[dict]:
        """The supervisor's events of this episode (time_s, cause, values, reaction)."""
        return self.safety.events

    def action_spec(self) -> specs.BoundedArray:
        return specs.BoundedArray((2,), np.float64, minimum=-1.0, maximum=1.0, name="valve_duties")

    def observation_spec(self) -> OrderedDict:
        shapes = {"knee": 1, "knee_velocity": 1, "hip": 1, "cable_forces": 2, "pressures_bar": 2, "reference": 4,
                  "safety_tripped": 1, "safety_cause": 1}
        return OrderedDict((k, specs.Array((n,), np.float64, name=k)) for k, n in shapes.items())

    def reward_spec(self) -> specs.BoundedArray:
        return specs.BoundedArray((), np.float64, minimum=0.0, maximum=1.0, name="reward")


def _duties(action) -> np.ndarray:
    """The action as two real duties; InputError naming the action spec otherwise."""
    try:
        values = np.asarray(action)
    except (ValueError, TypeError):  # a ragged list
        values = np.asarray(None)
    if (values.shape != (2,) or values.dtype == np.bool_
            or not (np.issubdtype(values.dtype, np.floating) or np.issubdtype(values.dtype, np.integer))
            or not np.all(np.isfinite(values))):
        raise InputError(f"action = {action!r} must be two finite valve duties, shape (2,) in [-1, 1] "
                         "(action_spec(): BoundedArray (2,) float64; finite values outside are clipped)")
    return values.astype(float)


def load(scenario: str | Path | scenarios.Scenario, **options) -> KneeEnv:
    """A KneeEnv for a shipped scenario name, a scenario file path or a loaded Scenario."""
    if not isinstance(scenario, (str, Path, scenarios.Scenario)):
        raise InputError(f"scenario = {scenario!r} must be a shipped scenario name, a .toml path or a Scenario")
    if not isinstance(scenario, scenarios.Scenario):
        scenario = scenarios.load_scenario(scenario)
    return KneeEnv(scenario, **options)


def shipped_tasks() -> list[str]:
    """The names of every shipped scenario, each usable as a task with :func:`load`."""
    return sorted(path.stem for path in scenarios.shipped_scenarios())
