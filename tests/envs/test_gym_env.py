"""The Gymnasium adapters: check_env on KneeGymEnv, KneeVectorEnv against N single envs
(through Gymnasium's own SyncVectorEnv, the reference of NEXT_STEP autoreset), seeding,
physically impossible states, bad actions, registration and the optional import."""

import dataclasses
import math
import subprocess
import sys
import tempfile

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from hurex_mj.core.fields import InputError
from hurex_mj.envs import dm_env as dm_knee_env
from hurex_mj.envs.gym_env import ENV_ID, KneeGymEnv, register_envs
from hurex_mj.envs.vector_env import KneeVectorEnv
from hurex_mj.sim.scenario import load_scenario

SHORT = 0.3  # s: 30 control ticks of 10 ms, a short episode
#: check_env warns about infinite Box bounds; the angles have none (gym_env's module doc).
pytestmark = pytest.mark.filterwarnings("ignore:.*Box observation space (minimum|maximum) value is")


def _fragile():
    """nominal_sine on a plant that bang-bang valve duties drive out of the PMAs' 0-25 %
    contraction within a few ticks: a 10 g shank without friction, 2.5 ms steps; no
    supervisor (it would stop the bang-bang before the state becomes impossible)."""
    sc = load_scenario("nominal_sine")
    return dataclasses.replace(sc, name="fragile", plant=dataclasses.replace(
        sc.plant, shank_mass=0.01, knee_friction=0.0, timestep=0.0025),
        safety=dataclasses.replace(sc.safety, enabled=False))


def _bang_bang(k: int) -> tuple[float, float]:
    """Full flexor fill and extensor exhaust, reversed every 10 ticks."""
    return (1.0, -1.0) if (k // 10) % 2 == 0 else (-1.0, 1.0)


def _run(env, actions, seed):
    """Every step's outcome of `actions` from reset(seed), the env reset again (unseeded)
    after each episode end, as NEXT_STEP autoreset does."""
    out = [env.reset(seed=seed)]
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        out.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            out.append(env.reset())
    return out


@pytest.mark.parametrize("name", ["nominal_sine", "gait_patient", "sine_position_noise"])
def test_check_env_passes(name):
    check_env(KneeGymEnv(name, duration=SHORT).unwrapped, skip_render_check=True)


def test_check_env_passes_through_gymnasium_make():
    register_envs()
    register_envs()  # idempotent
    env = gymnasium.make(ENV_ID, scenario="gait_patient", duration=SHORT)
    assert isinstance(env.unwrapped, KneeGymEnv) and env.unwrapped.scenario.name == "gait_patient"
    check_env(env.unwrapped)
    vec = gymnasium.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", duration=SHORT)
    assert isinstance(vec.unwrapped, KneeVectorEnv) and vec.num_envs == 3
    vec.close()


@pytest.mark.parametrize("name", ["nominal_sine", "sine_position_noise", "torque_disturbance"])
def test_same_episode_as_the_dm_env_task(name):
    """Observations (flattened in the documented order) and rewards equal KneeEnv's, bit for
    bit, from a reset seeded with the scenario's own seed."""
    dm, gym_env = dm_knee_env.load(name, duration=SHORT), KneeGymEnv(name, duration=SHORT)
    rng = np.random.default_rng(4)
    first, _ = gym_env.reset(seed=gym_env.scenario.run.seed)
    step = dm.reset()
    assert np.array_equal(first, np.concatenate(list(step.observation.values())))
    for k in range(gym_env.n_steps):
        action = rng.uniform(-1.0, 1.0, 2)
        step = dm.step(action)
        obs, reward, terminated, truncated, info = gym_env.step(action)
        assert np.array_equal(obs, np.concatenate(list(step.observation.values())))
        assert reward == step.reward and not terminated
        assert truncated == step.last() == (k == gym_env.n_steps - 1)
        error = gym_env.twin.knee - gym_env.reference.sample(gym_env.twin.time).angle
        assert info["tracking_error_rad"] == error and reward == 1.0 / (1.0 + (error / math.radians(1.0)) ** 2)
    with pytest.raises(RuntimeError, match="reset"):
        gym_env.step(np.zeros(2))


def test_observations_stay_in_the_space_and_layout_is_the_truth_with_ideal_sensors():
    env = KneeGymEnv("gait_patient", duration=1.0)
    env.action_space.seed(2)
    obs, _ = env.reset(seed=0)
    for _ in range(env.n_steps):
        assert obs in env.observation_space
        truth = env.twin.truth_sample()  # time, knee, knee velocity, hip, forces (2), pressures (2)
        ref = env.reference.sample(truth[0])
        assert obs.tolist() == [*truth[1:], ref.angle, ref.velocity, ref.acceleration, ref.hip_angle,
                                float(env.safety.tripped), float(env.safety.cause_index)]
        obs, _, terminated, _, _ = env.step(env.action_space.sample())
        if terminated:  # random duties may trip the supervisor
            break


def test_finite_bounds_only_where_the_physics_gives_them():
    ideal, noisy = KneeGymEnv("nominal_sine", duration=SHORT), KneeGymEnv("sine_position_noise", duration=SHORT)
    p = ideal.twin.params
    assert ideal.observation_space.high[5] >= p.supply_pressure_bar + p.overpressure_margin_bar
    assert np.isfinite(ideal.observation_space.low[3:7]).all() and np.isinf(ideal.observation_space.low[[0, 1, 2]]).all()
    assert noisy.observation_space.low[0] == -math.inf  # knee noise: unbounded
    realistic = dataclasses.replace(load_scenario("nominal_sine"), sensors=ideal.twin.sensor_spec.realistic())
    assert np.isinf(KneeGymEnv(realistic, duration=SHORT).observation_space.low[3:7]).all()  # noisy load cells


def test_seeded_resets_reproduce_episodes_and_different_seeds_differ():
    actions = np.random.default_rng(1).uniform(-1.0, 1.0, (70, 2))  # crosses two episode ends
    a, b = KneeGymEnv("sine_position_noise", duration=SHORT), KneeGymEnv("sine_position_noise", duration=SHORT)
    run_a, run_b = _run(a, actions, seed=11), _run(b, actions, seed=11)
    assert len(run_a) == len(run_b) == 1 + 70 + 2
    for x, y in zip(run_a, run_b):
        assert np.array_equal(x[0], y[0]) and x[1:] == y[1:]
    run_c = _run(a, actions, seed=12)
    assert not np.array_equal(run_a[0][0], run_c[0][0])  # the knee encoder's noise
    assert not np.array_equal(run_a[31][0], run_a[0][0])  # the unseeded reset after the first episode: new noise


@pytest.mark.parametrize("bad", [[math.nan, 0.0], [0.0, math.inf], [0.1, 0.2, 0.3], [[0.1, 0.2]], ["a", "b"],
                                 [True, False], None])
def test_bad_actions_raise_naming_the_action_space(bad):
    env = KneeGymEnv("nominal_sine", duration=SHORT)
    env.reset(seed=0)
    with pytest.raises(InputError, match=r"action space Box\(-1.0, 1.0, \(2,\), float64\)"):
        env.step(bad)
    env.step([2.0, -3.0])  # finite values outside [-1, 1] are clipped, as the twin clips them
    assert env.twin.duties.tolist() == [1.0, -1.0]


def test_a_physically_impossible_state_terminates_the_episode_instead_of_raising():
    env = KneeGymEnv(_fragile(), duration=1.0)
    previous, _ = env.reset(seed=0)
    for k in range(env.n_steps):
        obs, reward, terminated, truncated, info = env.step(_bang_bang(k))
        if terminated:
            break
        previous = obs
    assert terminated and not truncated and reward == 0.0
    assert info["physically_impossible"] and "contraction" in info["error"] and info["time"] > 0.0
    assert np.array_equal(obs, previous)  # the last valid state's observation
    with pytest.raises(RuntimeError, match="reset"):
        env.step((0.0, 0.0))
    env.reset()
    assert env.step((0.0, 0.0))[4]["physically_impossible"] is False


def _singles(scenarios, duration):
    return SyncVectorEnv([lambda s=s: KneeGymEnv(s, duration=duration) for s in scenarios],
                         autoreset_mode=AutoresetMode.NEXT_STEP)


def _assert_same(step_a, step_b):
    for x, y in zip(step_a[:4], step_b[:4]):
        assert x.dtype == y.dtype and np.array_equal(x, y)
    assert step_a[4].keys() == step_b[4].keys()
    for key in step_a[4]:
        assert np.array_equal(step_a[4][key], step_b[4][key]), key


def _assert_same_reset(reset_a, reset_b):
    assert np.array_equal(reset_a[0], reset_b[0]) and reset_a[1].keys() == reset_b[1].keys()


@pytest.mark.parametrize("threads", [1, 2])
def test_vector_env_equals_single_envs_bit_for_bit(threads):
    """Mixed scenarios (one of them fragile), through two episode ends: each sub-env equals
    its KneeGymEnv stepped alone, autoreset as Gymnasium's SyncVectorEnv does it."""
    names = ["nominal_sine", "gait_patient", "sine_position_noise", _fragile(), "torque_disturbance"]
    vec, ref = KneeVectorEnv(names, duration=SHORT, threads=threads), _singles(names, SHORT)
    _assert_same_reset(vec.reset(seed=7), ref.reset(seed=7))
    rng = np.random.default_rng(3)
    for k in range(70):
        actions = rng.uniform(-1.0, 1.0, (len(names), 2))
        actions[3] = _bang_bang(k)
        _assert_same(vec.step(actions), ref.step(actions))
    vec.close()


def test_an_impossible_sub_env_terminates_alone():
    vec = KneeVectorEnv(["nominal_sine", _fragile(), "nominal_sine"], duration=1.0)
    vec.reset(seed=0)
    ended = []
    for k in range(40):
        obs, rewards, terminated, truncated, info = vec.step(np.array([_bang_bang(k)] * 3))
        assert not truncated.any() and not terminated[[0, 2]].any()
        assert np.array_equal(info["physically_impossible"], terminated)
        if terminated[1]:
            ended.append(k)
            assert rewards[1] == 0.0 and rewards[0] > 0.0 and "PMA" in info["error"][1]
            assert info["_error"].tolist() == [False, True, False]
    assert ended and vec.envs[0].twin.time == pytest.approx(0.4)  # the others never stopped


def test_vector_api_contract():
    vec = KneeVectorEnv("sine_position_noise", num_envs=4, duration=SHORT)
    assert vec.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert vec.single_action_space == gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float64)
    assert vec.action_space.shape == (4, 2) and vec.observation_space.shape == (4, 13)
    assert vec.single_observation_space == KneeGymEnv("sine_position_noise").observation_space
    obs, _ = vec.reset(seed=[3, 3, 5, 5])
    assert obs in vec.observation_space and obs.dtype == np.float64
    assert np.array_equal(obs[0], obs[1]) and not np.array_equal(obs[0], obs[2])
    obs, rewards, terminated, truncated, _ = vec.step(vec.action_space.sample())
    assert rewards.shape == terminated.shape == truncated.shape == (4,) and rewards.dtype == np.float64
    assert terminated.dtype == truncated.dtype == np.bool_
    time_before = [env.twin.time for env in vec.envs]
    mask = np.array([True, False, False, True])
    obs2, _ = vec.reset(options={"reset_mask": mask})
    assert [env.twin.time for env in vec.envs] == [0.0, time_before[1], time_before[2], 0.0]
    assert np.array_equal(obs2[1:3], obs[1:3])
    for _ in range(vec.envs[0].n_steps - 1):
        vec.step(np.zeros((4, 2)))
    *_, truncated, _ = vec.step(np.zeros((4, 2)))
    assert truncated.tolist() == [True, False, False, True]  # the masked ones restarted later
    obs3, rewards, terminated, truncated, _ = vec.step(np.ones((4, 2)))  # NEXT_STEP: the action is ignored
    assert rewards[[0, 3]].tolist() == [0.0, 0.0] and not truncated[[0, 3]].any()
    assert vec.envs[0].twin.time == 0.0 and vec.envs[1].twin.time > 0.0


@pytest.mark.parametrize("bad", [np.zeros((3, 2)), np.zeros(2), np.full((2, 2), math.nan), np.zeros((2, 2), bool)])
def test_vector_bad_actions_raise_naming_the_action_space(bad):
    vec = KneeVectorEnv("nominal_sine", num_envs=2, duration=SHORT)
    vec.reset(seed=0)
    with pytest.raises(InputError, match=r"action space Box\(-1.0, 1.0, \(2, 2\), float64\)"):
        vec.step(bad)
    assert all(env.twin.time == 0.0 for env in vec.envs)  # nothing stepped


def test_vector_options_are_checked():
    with pytest.raises(InputError, match="num_envs"):
        KneeVectorEnv(["nominal_sine", "gait_patient"], num_envs=3)
    vec = KneeVectorEnv("nominal_sine", num_envs=2, duration=SHORT)
    with pytest.raises(InputError, match="2 sub-envs"):
        vec.reset(seed=[1, 2, 3])
    with pytest.raises(InputError, match="reset_mask"):
        vec.reset(options={"reset_mask": [True, False]})


def _python(code: str) -> subprocess.CompletedProcess:
    """Run `code` in a fresh interpreter, outside the checkout (whose hurex_mj/ would shadow the installed package)."""
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tempfile.gettempdir())


def test_importing_the_package_does_not_import_gymnasium():
    out = _python("import sys, hurex_mj, hurex_mj.envs.dm_env; hurex_mj.env; print('gymnasium' in sys.modules)")
    assert out.returncode == 0 and out.stdout.split() == ["False"], out.stderr


@pytest.mark.parametrize("module", ["hurex_mj.envs.gym_env", "hurex_mj.envs.vector_env"])
def test_without_gymnasium_the_error_names_the_extra(module):
    out = _python(f"import sys; sys.modules['gymnasium'] = None; import {module}")
    assert out.returncode != 0 and 'pip install ".[gym]"' in out.stderr, out.stderr


@pytest.mark.slow
def test_full_length_vector_env_equals_single_envs():
    """The paper's 60 s nominal and gait episodes, 16 sub-envs on 2 threads."""
    names = ["nominal_sine", "gait_patient", "sine_position_noise", "gait_spastic"] * 4
    vec, ref = KneeVectorEnv(names, threads=2), _singles(names, None)
    _assert_same_reset(vec.reset(seed=0), ref.reset(seed=0))
    rng = np.random.default_rng(5)
    for _ in range(max(env.n_steps for env in vec.envs) + 1):
        actions = rng.uniform(-1.0, 1.0, (len(names), 2))
        _assert_same(vec.step(actions), ref.step(actions))


@pytest.mark.parametrize("bad", [math.nan, math.inf, "0.01", -1.0, 0.0, 2.0])
def test_a_bad_control_timestep_is_one_input_error_naming_it(bad):
    """Issue 26 item 14: nan, inf, a string or -1 gave a raw ValueError, OverflowError,
    TypeError or "does not divide control_timestep of -1 s"."""
    from hurex_mj.core.fields import FieldError
    from hurex_mj.envs.dm_env import load

    for make in (lambda: KneeGymEnv("nominal_sine", control_timestep=bad), lambda: load("nominal_sine", control_timestep=bad)):
        with pytest.raises(FieldError) as caught:
            make()
        assert caught.value.field == "control_timestep" and "(0, 1] s" in str(caught.value)


@pytest.mark.parametrize("seed", ["s", b"ab", 1.5])
def test_a_vector_seed_that_is_no_int_or_list_is_named(seed):
    """Issue 26 item 15: reset(seed="s") said "1 seeds given"."""
    from hurex_mj.core.fields import InputError
    from hurex_mj.envs.vector_env import KneeVectorEnv

    envs = KneeVectorEnv("nominal_sine", num_envs=2, duration=0.1)
    with pytest.raises(InputError, match=r"seed = .* must be an int, None or a list of one per sub-env \(2\)"):
        envs.reset(seed=seed)
    envs.close()
