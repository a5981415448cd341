"""The environments with the safety supervisor in place: a fault trips it at the tick a run of
the scenario logs it, the agent sees it (observation, termination, info), a fault-free
episode never does, and the vector env still equals the single envs.

Every driver runs the one tick (:class:`hurex_mj.sim.runner.ClosedLoop`): an env whose agent
is the scenario's controller, run() and the lockstep batch give the same log, row for row,
and the same events.
"""

import dataclasses

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from hurex_mj.core.fields import InputError
from hurex_mj.envs import dm_env as dm_knee_env
from hurex_mj.envs.agent_safety import NO_CAUSE, SAFETY_CAUSES
from hurex_mj.envs.gym_env import OBSERVATION_NAMES, KneeGymEnv
from hurex_mj.envs.vector_env import KneeVectorEnv
from hurex_mj.sim.build import build, run_scenario
from hurex_mj.sim.lockstep import LoopSpec, run_lockstep
from hurex_mj.sim.runlog import RunLog
from hurex_mj.sim.runner import ClosedLoop
from hurex_mj.sim.scenario import load_scenario
from hurex_mj.sim.supervisor import CAUSES

pytestmark = pytest.mark.filterwarnings("ignore:.*Box observation space (minimum|maximum) value is")
FAULT_AT = 0.5  # s: the shipped fault set's faults start at 12 s; moved earlier for short episodes
TRIPPED, CAUSE = OBSERVATION_NAMES.index("safety_tripped"), OBSERVATION_NAMES.index("safety_cause")
STATE = ("time", "reference", "knee", "knee_measured", "knee_velocity", "hip", "pressures_bar", "cable_forces",
         "air_used")  # a log row's state; "duties" is what was decided there, "compute_time" wall time


def _early(name: str, start: float = FAULT_AT):
    """A shipped fault scenario with its fault moved to `start` s."""
    sc = load_scenario(name)
    faults = tuple(dataclasses.replace(f, start=start, end=max(f.end - f.start + start, start + 0.01)
                                       if f.end != float("inf") else f.end) for f in sc.faults)
    return dataclasses.replace(sc, faults=faults)


def _controller_as_agent(scenario):
    """The scenario's first controller, built afresh, to act as the agent."""
    setup = build(scenario, scenario.run.controllers[0])
    setup.controller.reset()
    return setup.controller


def _assert_one_tick(scenario, duration, episode: RunLog, steps: int):
    """`episode`, the log of an env episode of `steps` steps whose agent was the scenario's
    controller, is the log run() and the lockstep batch give for the scenario: its rows
    decided, then its final state (whose duties are those held, where run() decides again)."""
    alone = run_scenario(scenario, scenario.run.controllers[0], duration=duration)
    setup = build(scenario, scenario.run.controllers[0], duration=duration)
    together, = run_lockstep([LoopSpec.of(setup)])
    for name in STATE + ("duties",):
        assert np.array_equal(getattr(together, name), getattr(alone, name), equal_nan=True), name
    assert together.events == alone.events and together.supervised and alone.supervised
    assert len(episode.time) == steps + 1 and episode.supervised
    for name in STATE:
        assert np.array_equal(getattr(episode, name), getattr(alone, name)[:steps + 1], equal_nan=True), name
    assert np.array_equal(episode.duties[:steps], alone.duties[:steps])
    # the supervisor checked every reading the episode took (its final state's too, when it tripped there)
    assert list(episode.events) == [e for e in alone.events if e["time_s"] <= episode.time[steps]]


def _gym_episode(env, controller, seed):
    """Run `env` with `controller` choosing each action from the env's measurement; every step's
    outcome, with the time of the reading it returns."""
    obs, _ = env.reset(seed=seed)
    out = []
    for _ in range(env.n_steps):
        t = env.twin.time
        action = controller.step(t, env.measurement, env.reference.sample(t))
        outcome = env.step(np.asarray(action, dtype=float))
        out.append((env.loop.time,) + outcome)
        if out[-1][3] or out[-1][4]:
            break
    return obs, out


@pytest.mark.parametrize("name", ["sine_pma_burst", "sine_encoder_spike", "gait_load_cell_offset",
                                  "sine_valve_stuck_open_inlet", "gait_encoder_freeze"])
def test_a_fault_trips_the_env_at_the_tick_the_supervisor_of_a_run_logs_it(name):
    scenario = _early(name)
    duration = FAULT_AT + 1.5
    run_events = run_scenario(scenario, scenario.run.controllers[0], duration=duration).events
    assert run_events, "the run itself must trip (else the test shows nothing)"
    env = KneeGymEnv(scenario, duration=duration)
    _, steps = _gym_episode(env, _controller_as_agent(scenario), scenario.run.seed)
    t, obs, reward, terminated, truncated, info = steps[-1]
    first = run_events[0]
    assert terminated and not truncated and t == first["time_s"]
    assert all(s[1][TRIPPED] == 0.0 and s[1][CAUSE] == NO_CAUSE and not s[5]["safety_tripped"] for s in steps[:-1])
    assert obs[TRIPPED] == 1.0 and SAFETY_CAUSES[int(obs[CAUSE])] == first["cause"] == info["safety_cause"]
    assert info["safety_tripped"] and info["safety_events"][0] == first
    assert [e for e in run_events if e["time_s"] == t] == list(info["safety_events"])  # the same tick, the same log
    _assert_one_tick(scenario, duration, env.loop.run_log(), len(steps))
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))
    obs, _ = env.reset(seed=0)  # a new episode: the latch and the faults' state are cleared
    assert obs[TRIPPED] == 0.0 and obs[CAUSE] == NO_CAUSE and env.safety.events == []


def test_the_dm_env_task_terminates_with_discount_zero_at_the_same_tick():
    scenario = _early("sine_pma_burst")
    duration = FAULT_AT + 1.0
    first = run_scenario(scenario, scenario.run.controllers[0], duration=duration).events[0]
    env, controller = dm_knee_env.load(scenario, duration=duration), _controller_as_agent(scenario)
    step = env.reset()
    while not step.last():
        t = env.twin.time
        step = env.step(np.asarray(controller.step(t, env.measurement, env.reference.sample(t)), dtype=float))
    # the step whose reading tripped the supervisor ends the episode, at the run's tick
    assert env.loop.time == first["time_s"] and step.discount == 0.0 and step.reward > 0.0
    assert step.observation["safety_tripped"][0] == 1.0
    assert SAFETY_CAUSES[int(step.observation["safety_cause"][0])] == first["cause"] == env.events[0]["cause"]
    _assert_one_tick(scenario, duration, env.loop.run_log(), env.loop.tick)
    assert env.step(np.zeros(2)).first()  # the next step starts a new episode
    assert env.events == []


@pytest.mark.parametrize("name", ["nominal_sine", "gait_patient", "torque_disturbance"])
def test_a_fault_free_episode_never_trips(name):
    scenario = load_scenario(name)
    env = KneeGymEnv(scenario, duration=6.0)
    _, steps = _gym_episode(env, _controller_as_agent(scenario), scenario.run.seed)
    assert len(steps) == env.n_steps and steps[-1][4] and not steps[-1][3]  # truncated at the time limit
    assert all(s[1][TRIPPED] == 0.0 and s[1][CAUSE] == NO_CAUSE and not s[5]["safety_tripped"] for s in steps)
    assert env.safety.supervisor is not None and env.safety.events == []
    _assert_one_tick(scenario, 6.0, env.loop.run_log(), len(steps))


def test_disabling_the_supervisor_leaves_the_fault_and_no_event():
    scenario = _early("sine_pma_burst")
    env = KneeGymEnv(scenario, duration=FAULT_AT + 1.0, safety=False)
    _, steps = _gym_episode(env, _controller_as_agent(scenario), scenario.run.seed)
    assert len(steps) == env.n_steps and not any(s[3] for s in steps)
    assert all(s[1][TRIPPED] == 0.0 and s[1][CAUSE] == NO_CAUSE for s in steps)
    assert min(p[6] for p in (s[1] for s in steps[-20:])) < 0.5  # the burst PMA did empty: the fault acted
    for bad in ("no", 1, None):
        with pytest.raises(InputError, match="safety"):
            KneeGymEnv("nominal_sine", safety=bad)
        with pytest.raises(InputError, match="safety"):
            dm_knee_env.load("nominal_sine", safety=bad)


def test_the_cause_list_is_the_supervisors():
    assert SAFETY_CAUSES == tuple(CAUSES) and len(set(SAFETY_CAUSES)) == len(SAFETY_CAUSES)
    space = KneeGymEnv("nominal_sine").observation_space
    assert (space.low[TRIPPED], space.high[TRIPPED]) == (0.0, 1.0)
    assert (space.low[CAUSE], space.high[CAUSE]) == (-1.0, len(SAFETY_CAUSES) - 1.0)


@pytest.mark.parametrize("name", ["sine_pma_burst", "gait_encoder_spike"])
def test_check_env_passes_on_a_fault_scenario(name):
    check_env(KneeGymEnv(_early(name, 0.05), duration=0.3).unwrapped, skip_render_check=True)


def test_vector_env_equals_single_envs_through_trips_and_autoresets():
    names = [_early("sine_pma_burst", 0.05), "nominal_sine", _early("gait_encoder_dropout", 0.12)]
    vec = KneeVectorEnv(names, duration=0.3, threads=2)
    ref = SyncVectorEnv([lambda s=s: KneeGymEnv(s, duration=0.3) for s in names], autoreset_mode=AutoresetMode.NEXT_STEP)
    a, b = vec.reset(seed=3), ref.reset(seed=3)
    assert np.array_equal(a[0], b[0])
    rng = np.random.default_rng(8)
    tripped = np.zeros(len(names), dtype=bool)
    for _ in range(70):
        actions = rng.uniform(-0.2, 0.2, (len(names), 2))
        x, y = vec.step(actions), ref.step(actions)
        for u, v in zip(x[:4], y[:4]):
            assert np.array_equal(u, v, equal_nan=True)  # a dropped-out encoder reads NaN
        assert x[4].keys() == y[4].keys()
        for key in x[4]:
            assert np.array_equal(x[4][key], y[4][key], equal_nan=key == "tracking_error_rad"), key
        assert np.array_equal(x[4]["safety_tripped"], x[2]) and np.array_equal(x[0][:, TRIPPED] == 1.0, x[2])
        tripped |= x[2]
    assert tripped.tolist() == [True, False, True]
    vec.close()


@pytest.mark.parametrize("answer, cause", [(None, "controller_missed_tick"), (RuntimeError("lost"), "controller_exception"),
                                           ((0.1, 0.1), "controller_late_tick")])
def test_an_outside_callers_answer_meets_the_watchdog_as_a_controllers_would(answer, cause):
    """Agent mode, as an external controller drives it: a missing, failed or late answer is
    the watchdog's event; without a supervisor a missing one holds the last duties."""
    scenario = load_scenario("nominal_sine")
    setup = build(scenario, scenario.run.controllers[0], duration=0.05)
    loop = ClosedLoop(setup.twin, None, setup.reference, setup.duration, initial_mean_force=setup.initial_mean_force,
                      supervisor=setup.supervisor, sample_time=0.01)
    with setup.twin.callbacks():
        for _ in range(2):
            setup.twin.step(loop.act((0.2, -0.1)), loop.sample_time)
            loop.observe()
        late = 2.0 * scenario.safety.latency_limit if cause == "controller_late_tick" else 0.0
        loop.act(answer, latency=late)
    assert [e.cause for e in loop.events] == [cause] and loop.events[0].as_dict()["time_s"] == pytest.approx(0.02)
    bare = ClosedLoop(setup.twin, None, setup.reference, setup.duration, sample_time=0.01)
    assert bare.act((0.3, -0.2)) == (0.3, -0.2)
    setup.twin.step((0.3, -0.2), 0.01)
    bare.observe()
    assert bare.act(None) == (0.3, -0.2)  # a missed tick: the valves hold the last duties
    with pytest.raises(RuntimeError, match="lost"):
        bare.act(RuntimeError("lost"))
    with pytest.raises(InputError, match="neither"):
        ClosedLoop(setup.twin, None, setup.reference, 1.0)
    quiet = ClosedLoop(setup.twin, setup.controller, setup.reference, 0.02, log=False)
    assert quiet.decide() is not None
    with pytest.raises(RuntimeError, match="log=False"):
        quiet.run_log()
