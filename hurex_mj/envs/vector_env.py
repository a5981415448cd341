"""A Gymnasium vector environment (``KneeVectorEnv``) over a TwinBatch: N knee envs stepped in lockstep; extra ``[gym]``.

``KneeVectorEnv("nominal_sine", num_envs=16)`` runs 16 copies of one scenario (each its
own twin; ``reset(seed=s)`` seeds sub-env i with ``s + i``), ``KneeVectorEnv([sc_a, sc_b])``
one sub-env per scenario (N scenarios, or one scenario with N parameter sets made with
``dataclasses.replace``). Each sub-env is a :class:`hurex_mj.envs.gym_env.KneeGymEnv`
(its spaces, reward, episode end, seeding and physically-impossible handling are those of
the module doc there); only the physics calls of one step are batched
(:class:`hurex_mj.plant.twin_batch.TwinBatch`, ``threads`` threads without the GIL), so
sub-env i gives, bit for bit, what a KneeGymEnv with the same scenario, seeds and
actions gives alone.

| | space |
|---|---|
| ``single_action_space`` | ``Box(-1, 1, (2,), float64)``: flexor, extensor valve duty |
| ``action_space`` | ``Box(-1, 1, (N, 2), float64)`` |
| ``single_observation_space`` | ``Box((13,), float64)``, the KneeGymEnv layout; bounds the widest over the sub-envs |
| ``observation_space`` | ``Box((N, 13), float64)`` |

``step`` returns observations (N, 13), rewards (N,) float64, terminated and truncated
(N,) bool, and an info dict of arrays with a ``_key`` mask each (Gymnasium's vector info
layout): ``tracking_error_rad``, ``physically_impossible`` (True for a sub-env whose step
left the physically possible states: it terminates alone, the others go on), ``error``
and ``time`` (set only where physically_impossible), ``safety_tripped`` and
``safety_cause``, and ``safety_events`` (set only where the safety supervisor latched a
safe state at this step: that sub-env terminates alone, as a physically impossible one).
Each sub-env has its own supervisor (``safety=False`` disables them all).

Autoreset: ``metadata["autoreset_mode"] = AutoresetMode.NEXT_STEP`` (Gymnasium's default,
https://farama.org/Vector-Autoreset-Mode): the step after a sub-env's terminated or
truncated resets it (``reset()`` without a seed: the next seed from its ``np_random``)
and ignores its action; that step returns its first observation, reward 0, terminated
and truncated False and the reset's info. ``reset(options={"reset_mask": mask})`` resets
only the sub-envs where the bool (N,) mask is True, as ``SyncVectorEnv`` does.

All sub-envs must share ``control_timestep``; they may last different times. Every twin
must run the native backend with compiled hip and loads (every shipped scenario does);
TwinBatch raises InputError otherwise.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from hurex_mj.core.extras import install_hint

try:
    from gymnasium import spaces
    from gymnasium.vector import AutoresetMode, VectorEnv
    from gymnasium.vector.utils import batch_space
except ImportError as exc:  # an optional extra: say which
    raise ImportError(f"hurex_mj.envs.vector_env needs Gymnasium, the optional extra [gym]: {install_hint('gym')}") \
        from exc

from hurex_mj.core.fields import InputError
from hurex_mj.envs.gym_env import OBSERVATION_NAMES, KneeGymEnv, as_array, stack_bounds
from hurex_mj.plant.twin import PhysicallyImpossibleState
from hurex_mj.plant.twin_batch import TwinBatch
from hurex_mj.sim import scenario as scenarios

ScenarioLike = str | Path | scenarios.Scenario


class KneeVectorEnv(VectorEnv):
    """N KneeGymEnv sub-environments whose twins step together (see the module doc)."""

    def __init__(self, scenario: ScenarioLike | Sequence[ScenarioLike] = "nominal_sine", num_envs: int | None = None,
                 *, control_timestep: float = 0.01, duration: float | None = None, threads: int = 1,
                 safety: bool = True) -> None:
        chosen = _scenario_list(scenario, num_envs)
        self.metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}
        self.envs = tuple(KneeGymEnv(s, control_timestep=control_timestep, duration=duration, safety=safety)
                          for s in chosen)
        self.batch = TwinBatch([env.twin for env in self.envs], threads)
        self.num_envs = len(self.envs)
        self.threads = threads
        self.control_timestep = self.envs[0].control_timestep
        self.single_action_space = spaces.Box(-1.0, 1.0, (2,), np.float64)
        low, high = stack_bounds([env.observation_space for env in self.envs])
        self.single_observation_space = spaces.Box(low, high, (len(OBSERVATION_NAMES),), np.float64)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._observations = np.zeros((self.num_envs, len(OBSERVATION_NAMES)), dtype=np.float64)
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)
        self._started = False

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every sub-env (or those of ``options["reset_mask"]``); seeds: None (each from
        its own np_random), an int s (sub-env i gets s + i) or one seed per sub-env."""
        seeds = _seed_list(seed, self.num_envs)
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if options:
            raise InputError(f"options = {options!r}: KneeVectorEnv.reset takes only 'reset_mask'")
        if mask is None:
            mask = np.ones(self.num_envs, dtype=np.bool_)
        elif not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (self.num_envs,)):
            raise InputError(f"options['reset_mask'] = {mask!r} must be a bool numpy array of shape ({self.num_envs},)")
        if isinstance(seed, int) and not isinstance(seed, bool):
            super().reset(seed=seed)
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(mask).tolist():
            self._observations[i], info = self.envs[i].reset(seed=seeds[i])
            infos = self._add_info(infos, info, i)
        self._autoreset[mask] = False
        self._started = True
        return self._observations.copy(), infos

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One control tick of every sub-env (module doc: autoreset, infos)."""
        duties = self._check_actions(actions)
        if not self._started:
            raise RuntimeError("call reset() before step()")
        n = self.num_envs
        rewards = np.zeros(n, dtype=np.float64)
        terminated, truncated = np.zeros(n, dtype=np.bool_), np.zeros(n, dtype=np.bool_)
        outcomes: dict[int, tuple] = {}
        stepping = np.flatnonzero(~self._autoreset)
        dt, batch = self.control_timestep, self.batch
        with batch.callbacks():
            batch.check_installed()
            for row in stepping.tolist():
                self.envs[row].require_running()
            for row in stepping.tolist():
                batch.begin_one(row, self.envs[row].supervised(duties[row]), dt)
            batch.advance_parallel(stepping)
            for row in stepping.tolist():
                env = self.envs[row]
                try:
                    batch.finish_one(row, dt)
                except PhysicallyImpossibleState as exc:
                    outcomes[row] = env.impossible_outcome(exc)
                else:
                    outcomes[row] = env.step_outcome()
        infos: dict[str, Any] = {}
        for i in range(n):
            if self._autoreset[i]:
                self._observations[i], info = self.envs[i].reset()
            else:
                self._observations[i], rewards[i], terminated[i], truncated[i], info = outcomes[i]
            infos = self._add_info(infos, info, i)
        self._autoreset = terminated | truncated
        return self._observations.copy(), rewards, terminated, truncated, infos

    def _check_actions(self, actions: Any) -> list[tuple[float, float]]:
        """The (N, 2) actions as N pairs of finite duties; InputError naming the action space otherwise."""
        values = as_array(actions)
        if (values is None or values.shape != (self.num_envs, 2) or values.dtype == np.bool_
                or not (np.issubdtype(values.dtype, np.floating) or np.issubdtype(values.dtype, np.integer))
                or not np.all(np.isfinite(values))):
            shape = "ragged" if values is None else f"shape {values.shape}, dtype {values.dtype}"
            raise InputError(f"actions ({shape}) are not in the action space "
                             f"{self.action_space}: one pair of finite valve duties per sub-env, shape "
                             f"({self.num_envs}, 2), in [-1, 1] (finite values outside are clipped)")
        return [(float(a), float(b)) for a, b in values.astype(np.float64).tolist()]

    def close_extras(self, **kwargs: Any) -> None:
        self.batch.close()
        for env in self.envs:
            env.close()


def _scenario_list(scenario: ScenarioLike | Sequence[ScenarioLike], num_envs: int | None) -> list[ScenarioLike]:
    """One scenario per sub-env: `num_envs` copies of one, or the given sequence."""
    if num_envs is not None and (isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1):
        raise InputError(f"num_envs = {num_envs!r} must be an integer >= 1")
    if isinstance(scenario, (str, Path, scenarios.Scenario)):
        return [scenario] * (1 if num_envs is None else num_envs)
    chosen = list(scenario)
    if not chosen:
        raise InputError("a KneeVectorEnv needs at least one scenario")
    if num_envs is not None and num_envs != len(chosen):
        raise InputError(f"num_envs = {num_envs} but {len(chosen)} scenarios were given (one per sub-env)")
    return chosen


def _seed_list(seed: int | Sequence[int | None] | None, n: int) -> list[int | None]:
    """Gymnasium's vector seeding: None for all, s -> [s, s + 1, ...], or one per sub-env."""
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        return [int(seed) + i for i in range(n)]
    if isinstance(seed, (str, bytes)) or not hasattr(seed, "__len__"):
        raise InputError(f"seed = {seed!r} must be an int, None or a list of one per sub-env ({n})")
    seeds = list(seed)
    if len(seeds) != n:
        raise InputError(f"seed: {len(seeds)} seeds given for {n} sub-envs (give one per sub-env, an int or None)")
    return seeds
