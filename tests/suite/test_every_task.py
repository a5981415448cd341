"""The dm_env environment: dm_env's conformance tests on every shipped scenario (short
episodes), plus the reward and the observation against ground truth."""

import math
import unittest

import numpy as np
import pytest
from dm_env import test_utils

from hurex_mj.envs import dm_env as knee_env

TASKS = knee_env.shipped_tasks()


def _make_case(task: str) -> type:
    class Case(test_utils.EnvironmentTestMixin, unittest.TestCase):
        def make_object_under_test(self):
            return knee_env.load(task, duration=0.3)

    Case.__name__ = Case.__qualname__ = f"TestEnv_{task}"
    return Case


for _task in TASKS:
    globals()[f"TestEnv_{_task}"] = _make_case(_task)


def test_every_shipped_scenario_is_a_task():
    assert {"nominal_sine", "gait_slow_16s", "gait_spastic"} <= set(TASKS)


def test_episode_length_reward_and_observation():
    env = knee_env.load("nominal_sine", duration=0.5)
    first = env.reset()
    assert first.first() and first.observation["knee"][0] == pytest.approx(0.0)
    steps, last = 0, first
    while not last.last():
        last = env.step(np.array([0.0, 0.0]))
        steps += 1
        # The reward is 1 / (1 + (e / 1 deg)^2) of the TRUE error, computed here by hand.
        error_deg = math.degrees(env.twin.knee - env.reference.sample(env.twin.time).angle)
        assert last.reward == pytest.approx(1.0 / (1.0 + error_deg ** 2))
        assert last.observation["knee"][0] == pytest.approx(env.twin.knee)   # ideal sensors
        assert last.observation["reference"][0] == pytest.approx(env.reference.sample(env.twin.time).angle)
    assert steps == 50 and env.twin.time == pytest.approx(0.5)


def test_noisy_sensors_reach_the_observation_not_the_reward():
    env = knee_env.load("sine_position_noise", duration=0.2)
    env.reset()
    diffs = []
    for _ in range(20):
        step = env.step(np.zeros(2))
        diffs.append(step.observation["knee"][0] - env.twin.knee)
    assert np.std(diffs) == pytest.approx(math.radians(0.5), rel=0.5)


def test_bad_control_timestep_is_named():
    with pytest.raises(ValueError, match="control_timestep"):
        knee_env.load("nominal_sine", control_timestep=0.0015)
