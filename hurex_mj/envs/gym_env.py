"""A Gymnasium environment around the twin (``KneeGymEnv``), for learning agents; optional extra ``[gym]``.

``KneeGymEnv("nominal_sine")`` wraps one scenario (a shipped name, a ``.toml`` path or a
loaded :class:`~hurex_mj.sim.scenario.Scenario`) with the semantics of the ``dm_env``
environment :class:`hurex_mj.envs.dm_env.KneeEnv`: the scenario's plant, sensors, valves,
patient and disturbances, its reference as the task, the agent acting every
``control_timestep`` s (zero-order hold) through the twin's public ``step`` (every
physical-state check stays on). :func:`register_envs` registers it as
``hurex_mj/Knee-v0`` (``gymnasium.make("hurex_mj/Knee-v0", scenario="gait_patient")``);
``gymnasium.make_vec`` on that id gives :class:`hurex_mj.envs.vector_env.KneeVectorEnv`.

## Action space

``Box(-1, 1, (2,), float64)``: the signed valve duties, held for one ``control_timestep``.

| index | action | range |
|---|---|---|
| 0 | flexor PMA valve duty (u > 0 fills from the supply, u < 0 exhausts) | [-1, 1] |
| 1 | extensor PMA valve duty | [-1, 1] |

Finite values outside [-1, 1] are clipped, as the twin clips them. A non-finite value,
another shape or a non-real dtype raises :class:`~hurex_mj.core.fields.InputError`
naming the action space.

## Observation space

``Box((13,), float64)``, the sensor readings (noise, quantisation, delay of the
scenario's ``[sensors]``; never ground truth) and the reference sample at that time:

| index | observation | unit | bounds |
|---|---|---|---|
| 0 | knee angle, + = flexion | rad | -inf, inf |
| 1 | knee velocity | rad/s | -inf, inf |
| 2 | hip angle, + = extension | rad | -inf, inf |
| 3, 4 | cable force, flexor / extensor | N | 0, inf (-inf, inf with load-cell noise) |
| 5, 6 | PMA pressure, flexor / extensor | bar gauge | vacuum, supply + ``overpressure_margin_bar`` (-inf, inf with pressure noise) |
| 7 | desired knee angle | rad | -inf, inf |
| 8 | desired knee velocity | rad/s | -inf, inf |
| 9 | desired knee acceleration | rad/s^2 | -inf, inf |
| 10 | prescribed hip angle | rad | -inf, inf |
| 11 | `safety_tripped`: 1 once the safety supervisor has latched a safe state | - | 0, 1 |
| 12 | `safety_cause`: index in :data:`hurex_mj.envs.agent_safety.SAFETY_CAUSES` of the cause that latched it, -1 while none | - | -1, len(SAFETY_CAUSES) - 1 |

The finite bounds are the twin's physical-state checks (a cable cannot push; an absolute
pressure in (0, supply + margin]), widened by one quantisation step of the channel;
Gaussian noise is unbounded. The angles have no bound of their own in the checks. The
readings include the scenario's sensor faults; its plant and valve faults act on the twin;
its controller faults do not apply (the agent is the controller). A failed sensor can read
NaN (an encoder dropout): the supervisor checks each reading as it is taken, so the step
whose reading is NaN is the one that terminates (``safety_cause`` ``sensor_nan``, as a run
trips on that tick), and its observation shows each NaN channel at its last reading, so it
stays in the space (``env.measurement`` is the raw reading). Without the supervisor
(``safety=False``) the NaN is shown as read, outside the space.

## Reward, episode end

Reward per step: ``1 / (1 + (e / 1 deg)^2)``, e the TRUE knee tracking error after the
step (1 on the reference, 0.5 at 1 deg off), as :class:`~hurex_mj.envs.dm_env.KneeEnv`.
Every episode starts at rest on the reference's initial angle with the pressures that hold
it at the scenario's initial mean cable tension, and lasts the scenario's run duration
(or ``duration`` s): the step that reaches it returns ``truncated=True`` (a time limit,
not a terminal state of the task). The info dict holds ``tracking_error_rad`` (the true
error e) and ``physically_impossible`` (False).

**Physically impossible state.** A step that leaves what the device can do (the twin's
:class:`~hurex_mj.plant.twin.PhysicallyImpossibleState`: a PMA at vacuum or over the
supply margin, a contraction outside 0-25 %, a pushing cable, NaN, a MuJoCo warning)
does not raise: it returns ``terminated=True``, reward 0, the observation of the last
valid state (the one the failed action was taken in) and info ``physically_impossible``
True with ``error`` (the exception's message) and ``time`` (s). A further ``step`` before
``reset`` raises RuntimeError, as after any episode end.

**Safety supervisor.** On by default, configured by the scenario's ``[safety]`` table
(``safety=False``, or ``[safety] enabled = false``, for a bare agent); it stands between
the action and the valves (:mod:`hurex_mj.envs.agent_safety`: the env drives the tick of
:class:`hurex_mj.sim.runner.ClosedLoop` in agent mode; ``env.loop.run_log()`` is the
episode's RunLog, every tick with the final state once the episode has ended). It checks each reading
as it is taken: the step whose reading trips it (the agent never acts on that reading)
returns ``terminated=True`` with that step's reward, ``safety_tripped`` = 1
in the observation, and info ``safety_tripped`` True, ``safety_cause`` (the cause's name)
and ``safety_events`` (every event logged: time_s, cause, values, reaction). Terminated,
not truncated: once latched the supervisor owns the valves until an operator reset, so the
state has no future the agent controls (its value is 0, nothing to bootstrap from), and
the lost future reward (every reward is >= 0) is what tripping costs. Every other step's
info has ``safety_tripped`` False and ``safety_cause`` "".

## Seeding

``reset(seed=s)`` seeds the env's ``np_random`` and resets the twin with sensor-noise
seed ``s`` (so ``reset(seed=scenario.run.seed)`` draws the noise a run of the scenario
draws); ``reset()`` without a seed draws the twin's seed from ``np_random``. The physics
itself is deterministic: with ideal sensors every episode of a given action sequence is
the same.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from hurex_mj.core.extras import install_hint

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as exc:  # an optional extra: say which
    raise ImportError(f"hurex_mj.envs.gym_env needs Gymnasium, the optional extra [gym]: {install_hint('gym')}") \
        from exc

from hurex_mj.core.fields import InputError
from hurex_mj.core.units import PA_PER_BAR
from hurex_mj.envs.agent_safety import SAFETY_CAUSES, SafetyView, agent_loop, check_control_timestep, check_safety_flag
from hurex_mj.envs.dm_env import REWARD_SCALE_RAD
from hurex_mj.plant.twin import PhysicallyImpossibleState
from hurex_mj.sim import scenario as scenarios
from hurex_mj.sim.build import build

#: The id :func:`register_envs` registers.
ENV_ID = "hurex_mj/Knee-v0"
#: Names of the 13 observation entries, in order (units in the module doc).
OBSERVATION_NAMES = ("knee", "knee_velocity", "hip", "cable_force_flexor", "cable_force_extensor",
                     "pressure_flexor_bar", "pressure_extensor_bar", "reference_angle", "reference_velocity",
                     "reference_acceleration", "reference_hip", "safety_tripped", "safety_cause")
#: Seeds the twin accepts from np_random when reset() gets none (numpy Generator seeds).
_SEED_RANGE = 2 ** 63
#: Slack on the pressure bounds for the rounding of (Pa abs - atmosphere) / PA_PER_BAR, bar.
_ROUNDING_BAR = 1e-9


class KneeGymEnv(gymnasium.Env):
    """The twin as a ``gymnasium.Env`` tracking a scenario's reference (see the module doc)."""

    metadata = {"render_modes": []}

    def __init__(self, scenario: str | Path | scenarios.Scenario = "nominal_sine", *, control_timestep: float = 0.01,
                 duration: float | None = None, safety: bool = True) -> None:
        scenario = as_scenario(scenario)
        check_safety_flag(safety)
        control_timestep = check_control_timestep(control_timestep)
        setup = build(scenario, scenario.run.controllers[0], duration=duration)
        self.scenario = scenario
        self.twin = setup.twin
        self.reference = setup.reference
        self.duration = setup.duration
        self.initial_mean_force = setup.initial_mean_force
        self.twin.params.steps_in(control_timestep, "control_timestep")  # the twin holds each action whole ticks
        self.control_timestep = float(control_timestep)
        self.n_steps = int(round(self.duration / self.control_timestep))
        if self.n_steps < 1:
            raise InputError(f"duration = {self.duration!r} s is shorter than one control_timestep "
                             f"of {self.control_timestep:g} s")
        #: The closed loop the env drives (agent mode); ``loop.run_log()`` is the episode's log so far.
        self.loop = agent_loop(setup, self.control_timestep, safety)
        self.safety = SafetyView(self.loop.supervisor)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float64)
        low, high = observation_bounds(self.twin)
        self.observation_space = spaces.Box(low, high, (len(OBSERVATION_NAMES),), np.float64)
        self._running = False
        self._last_observation: np.ndarray | None = None

    @property
    def measurement(self):
        """The last sensor reading (sensor faults applied): what the observation shows."""
        return self.loop.measurement

    # ---- the Gymnasium API ----
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if options:
            raise InputError(f"options = {options!r}: KneeGymEnv.reset takes no options")
        twin_seed = seed if seed is not None else int(self.np_random.integers(_SEED_RANGE))
        self.loop.reset(seed=twin_seed)
        self._running = True
        self._last_observation = self._observation()
        return self._last_observation.copy(), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        duties = self.check_action(action)
        self.require_running()
        duties = self.supervised(duties)
        try:
            self.twin.step(duties, self.control_timestep)
        except PhysicallyImpossibleState as exc:
            return self.impossible_outcome(exc)
        return self.step_outcome()

    # ---- the halves of a step, shared with the vector env ----
    def check_action(self, action: Any) -> tuple[float, float]:
        """The action as two finite duties; InputError naming the action space otherwise."""
        values = as_array(action)
        if (values is None or values.shape != (2,) or values.dtype == np.bool_
                or not (np.issubdtype(values.dtype, np.floating) or np.issubdtype(values.dtype, np.integer))
                or not np.all(np.isfinite(values))):
            raise InputError(f"action = {action!r} is not in the action space {self.action_space}: "
                             "two finite valve duties, shape (2,), in [-1, 1] (finite values outside are clipped)")
        return float(values[0]), float(values[1])

    def supervised(self, duties: tuple[float, float]) -> tuple[float, float]:
        """The duties the valves get for the agent's `duties` (the loop's tick: supervisor, valve and plant faults)."""
        return self.loop.act(duties)

    def require_running(self) -> None:
        """RuntimeError unless an episode is under way (reset() called, no end since)."""
        if not self._running:
            raise RuntimeError("the episode has ended (or never started): call reset() before step()")

    def step_outcome(self) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """(observation, reward, terminated, truncated, info) after the twin took one action."""
        loop = self.loop
        loop.observe()
        observation = self._observation()
        error = self.twin.knee - loop.reference_sample.angle
        reward = 1.0 / (1.0 + (error / REWARD_SCALE_RAD) ** 2)
        terminated = self.safety.tripped
        if terminated and not np.all(np.isfinite(observation)):
            # a failed sensor's NaN trips the supervisor on this very reading (sensor_nan):
            # the terminal observation keeps that channel's last reading, inside the space
            observation = np.where(np.isfinite(observation), observation, self._last_observation)
        truncated = not terminated and loop.tick >= self.n_steps
        self._running = not (terminated or truncated)
        if not self._running:
            loop.finish()
        self._last_observation = observation
        info = {"tracking_error_rad": error, "physically_impossible": False, **self._safety_info()}
        return observation.copy(), reward, terminated, truncated, info

    def _safety_info(self) -> dict[str, Any]:
        """The info entries of the supervisor (module doc)."""
        if not self.safety.tripped:
            return {"safety_tripped": False, "safety_cause": ""}
        return {"safety_tripped": True, "safety_cause": SAFETY_CAUSES[self.safety.cause_index],
                "safety_events": tuple(self.safety.events)}

    def impossible_outcome(self, exc: PhysicallyImpossibleState) -> tuple[np.ndarray, float, bool, bool, dict]:
        """The step's result when the twin left the physically possible states (module doc)."""
        self._running = False
        return self._last_observation.copy(), 0.0, True, False, {
            "physically_impossible": True, "error": str(exc), "time": float(exc.time if exc.time is not None
                                                                            else self.twin.time)}

    def _observation(self) -> np.ndarray:
        """The 13 observations: the loop's reading, the reference sample at its time, the supervisor's state."""
        measurement, ref = self.loop.measurement, self.loop.reference_sample
        forces, pressures = measurement.cable_forces, measurement.pressures_bar
        tripped, cause = self.safety.observation()
        return np.array((measurement.knee, measurement.knee_velocity, measurement.hip, forces[0], forces[1],
                         pressures[0], pressures[1], ref.angle, ref.velocity, ref.acceleration, ref.hip_angle,
                         tripped, cause), dtype=np.float64)


def as_scenario(scenario: str | Path | scenarios.Scenario) -> scenarios.Scenario:
    """A loaded Scenario from a shipped scenario name, a scenario file path or a Scenario."""
    if isinstance(scenario, scenarios.Scenario):
        return scenario
    if not isinstance(scenario, (str, Path)):
        raise InputError(f"scenario = {scenario!r} must be a shipped scenario name, a .toml path or a Scenario")
    return scenarios.load_scenario(scenario)


def as_array(value: Any) -> np.ndarray | None:
    """`value` as a numpy array, or None when numpy cannot make one (a ragged list)."""
    try:
        return np.asarray(value)
    except (ValueError, TypeError):
        return None


def observation_bounds(twin) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of the 13 observations of `twin` (the module doc's table)."""
    p, spec = twin.params, twin.sensor_spec
    low, high = np.full(len(OBSERVATION_NAMES), -math.inf), np.full(len(OBSERVATION_NAMES), math.inf)
    if spec.cable_forces.noise_std == 0.0:
        low[3:5] = 0.0 - spec.cable_forces.resolution  # force_n is clipped at 0 N (a cable cannot push)
    if spec.pressures_bar.noise_std == 0.0:
        step = spec.pressures_bar.resolution + _ROUNDING_BAR
        low[5:7] = -p.atmosphere_pa / PA_PER_BAR - step  # vacuum, gauge
        high[5:7] = p.supply_pressure_bar + p.overpressure_margin_bar + step
    low[11:13] = (0.0, -1.0)
    high[11:13] = (1.0, len(SAFETY_CAUSES) - 1.0)
    return low, high


def register_envs() -> None:
    """Register ``hurex_mj/Knee-v0`` with Gymnasium (once; later calls do nothing).

    ``kwargs``: ``scenario`` (default ``"nominal_sine"``), ``control_timestep``,
    ``duration``; ``gymnasium.make_vec`` also takes ``num_envs`` and ``threads``."""
    if ENV_ID in gymnasium.registry:
        return
    gymnasium.register(ENV_ID, entry_point="hurex_mj.envs.gym_env:KneeGymEnv",
                       vector_entry_point="hurex_mj.envs.vector_env:KneeVectorEnv",
                       kwargs={"scenario": "nominal_sine"})


def stack_bounds(spaces_: Sequence[spaces.Box]) -> tuple[np.ndarray, np.ndarray]:
    """The elementwise widest (low, high) of several observation spaces (for a vector env)."""
    return (np.min([s.low for s in spaces_], axis=0), np.max([s.high for s in spaces_], axis=0))
