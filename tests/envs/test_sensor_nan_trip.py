"""Issue 26 item 5: a sensor that reads NaN trips the supervisor on the step that first shows it.

The Gymnasium env returned the NaN reading, outside its observation space, with
terminated=False, and tripped one step later; a run trips on the tick of that reading. Both
envs drive the one agent-mode loop, which hands each reading to the supervisor as it is
taken, so both end the episode there.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hurex_mj.envs import dm_env as dm_knee_env
from hurex_mj.envs.gym_env import KneeGymEnv
from hurex_mj.sim.build import run_scenario
from hurex_mj.sim.scenario import load_scenario

pytestmark = pytest.mark.filterwarnings("ignore:.*Box observation space (minimum|maximum) value is")
FAULT_AT = 0.3  # s: the shipped dropout starts at 12 s; moved earlier for a short episode
DURATION = 1.0


def _dropout(name: str):
    scenario = load_scenario(name)
    return dataclasses.replace(scenario, faults=tuple(dataclasses.replace(f, start=FAULT_AT) for f in scenario.faults))


def _finite(measurement) -> bool:
    return bool(np.all(np.isfinite([measurement.knee, measurement.knee_velocity, measurement.hip,
                                    *measurement.cable_forces, *measurement.pressures_bar])))


@pytest.mark.parametrize("name", ["sine_encoder_dropout", "gait_load_cell_nan", "gait_hip_encoder_dropout"])
def test_the_gym_step_that_first_shows_a_nan_reading_terminates_inside_the_space(name):
    scenario = _dropout(name)
    first = run_scenario(scenario, scenario.run.controllers[0], duration=DURATION).events[0]
    assert first["cause"] == "sensor_nan"
    env = KneeGymEnv(scenario, duration=DURATION)
    obs, _ = env.reset(seed=scenario.run.seed)
    while True:
        obs, reward, terminated, truncated, info = env.step(np.zeros(2))
        assert env.observation_space.contains(obs), obs
        if not _finite(env.measurement) or terminated or truncated:
            break
    assert not _finite(env.measurement), "the episode ended before the sensor failed"
    assert terminated and not truncated and info["safety_cause"] == "sensor_nan"
    assert env.loop.time == first["time_s"]  # the run's tick


def test_the_dm_env_step_that_first_shows_a_nan_reading_is_the_last():
    env = dm_knee_env.load(_dropout("sine_encoder_dropout"), duration=DURATION)
    step = env.reset()
    while not step.last() and _finite(env.measurement):
        step = env.step(np.zeros(2))
    assert not _finite(env.measurement) and step.last() and step.discount == 0.0
    assert env.events[0]["cause"] == "sensor_nan" and env.events[0]["time_s"] == env.loop.time
