"""Fuzzing what reaches a controller (hypothesis): corrupted sensor readings and references in a
supervised closed loop, and malformed actions and arguments through the envs and the twin's API.

- Closed loop (supervisor on): readings replaced, at hypothesis-chosen ticks, by NaN, +-inf,
  huge values, negative pressures, jumps or a frozen (repeated) reading, and references
  far out of range or NaN. The run must end normally (a whole RunLog, a finite plant
  state) or with a supervisor event; a non-finite reading of a channel the supervisor
  reads must trip ``sensor_nan`` at the very tick it is read (the hip encoder is not one:
  the controllers use the prescribed hip, and a NaN there changes nothing). A non-finite
  reference later in the run is the controller's to handle (non-finite duties trip the
  watchdog; a controller that shapes its reference may answer finite ones). A reference whose first angle is outside the knee's
  range is an InputError naming it (the run starts at rest there). Never an uncaught
  exception, never a lost log.
- Envs (dm_env, Gymnasium, vector) and ``KneeTwin.step``/``reset``: any action or argument
  is either used (finite duties clipped to [-1, 1], as documented) or an InputError naming
  it, raised before anything is stepped.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import hurex_mj  # noqa: E402
from hurex_mj.core.fields import InputError  # noqa: E402
from hurex_mj.envs import dm_env as dm_knee_env  # noqa: E402
from hurex_mj.envs.gym_env import KneeGymEnv  # noqa: E402
from hurex_mj.envs.vector_env import KneeVectorEnv  # noqa: E402
from hurex_mj.sim.build import build  # noqa: E402
from hurex_mj.sim.runner import ClosedLoop  # noqa: E402
from hurex_mj.sim.scenario import load_scenario  # noqa: E402

TICKS = 40  # 0.4 s of the paper's sine per example
CHANNELS = ("knee", "knee_velocity", "hip", "force0", "force1", "pressure0", "pressure1")
BAD = st.one_of(st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300, 1e9, -1e9, -5.0, -1.01325, 0.0,
                                 "jump", "frozen"]),
                st.floats(-1e6, 1e6))
CORRUPTIONS = st.lists(st.tuples(st.integers(0, TICKS - 1), st.sampled_from(CHANNELS), BAD), max_size=6)
REFERENCES = st.lists(st.tuples(st.integers(0, TICKS - 1), st.sampled_from(["angle", "velocity", "acceleration"]),
                                st.sampled_from([math.nan, math.inf, 1e6, -1e6, 10.0, -10.0])), max_size=3)


class _Corrupted:
    """A fault schedule (the duck type ClosedLoop calls) whose sensor "fault" replaces readings."""

    plant = valves = controller = ()
    sensors = (True,)

    def __init__(self, corruptions, sample_time: float) -> None:
        self.at = {}
        for tick, channel, value in corruptions:
            self.at.setdefault(tick, []).append((channel, value))
        self.dt, self.previous, self.non_finite_ticks = sample_time, None, set()

    def reset(self) -> None:
        self.previous = None

    def measure(self, m):
        tick = int(round(m.time / self.dt))
        values = {"knee": m.knee, "knee_velocity": m.knee_velocity, "hip": m.hip, "force0": m.cable_forces[0],
                  "force1": m.cable_forces[1], "pressure0": m.pressures_bar[0], "pressure1": m.pressures_bar[1]}
        for channel, value in self.at.get(tick, ()):
            if value == "jump":
                value = values[channel] + 1.0
            elif value == "frozen":
                value = values[channel] if self.previous is None else self.previous[channel]
            values[channel] = float(value)
        self.previous = values
        if not all(math.isfinite(v) for k, v in values.items() if k != "hip"):  # the supervisor reads these
            self.non_finite_ticks.add(tick)
        return dataclasses.replace(m, knee=values["knee"], knee_velocity=values["knee_velocity"], hip=values["hip"],
                                   cable_forces=np.array([values["force0"], values["force1"]]),
                                   pressures_bar=np.array([values["pressure0"], values["pressure1"]]))

    def valve_duties(self, duties, t, dt):
        return duties

    def apply_plant(self, twin, t) -> None:
        pass


class _Reference:
    """The scenario's reference with some samples replaced."""

    def __init__(self, inner, changes, sample_time: float) -> None:
        self.inner, self.dt = inner, sample_time
        self.changes = {}
        for tick, name, value in changes:
            self.changes.setdefault(tick, []).append((name, value))

    def sample(self, t: float):
        ref = self.inner.sample(t)
        replaced = dict(self.changes.get(int(round(t / self.dt)), ()))
        return dataclasses.replace(ref, **replaced) if replaced else ref


@pytest.fixture(scope="module")
def loop_parts():
    scenario = load_scenario("nominal_sine")
    return build(scenario, "ff_pid", duration=TICKS * 0.01)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                   HealthCheck.function_scoped_fixture])
@given(CORRUPTIONS, REFERENCES)
def test_corrupted_readings_and_references_end_normally_or_with_an_event(loop_parts, corruptions, references):
    setup = loop_parts
    dt = setup.controller.sample_time
    faults = _Corrupted(corruptions, dt)
    reference = _Reference(setup.reference, references, dt)
    start = reference.sample(0.0).angle
    if not abs(start) <= setup.twin.params.knee_limit:  # the run starts at rest on the reference's first angle
        with pytest.raises(InputError, match="reference angle at t = 0"):
            ClosedLoop(setup.twin, setup.controller, reference, TICKS * dt, supervisor=setup.supervisor, faults=faults)
        return
    loop = ClosedLoop(setup.twin, setup.controller, reference, TICKS * dt, initial_mean_force=setup.initial_mean_force,
                      supervisor=setup.supervisor, faults=faults)
    with setup.twin.callbacks():
        for _ in range(TICKS + 1):
            duties = loop.decide()
            if duties is None:
                break
            setup.twin.step(duties, dt)
            loop.observe()
    log = loop.run_log()
    assert len(log.time) == TICKS + 1 and np.isfinite(log.knee).all() and np.isfinite(log.pressures_bar).all()
    assert np.all(np.abs(log.duties) <= 1.0)
    events: dict[int, str] = {}
    for e in log.events:  # the first cause logged at each tick
        events.setdefault(round(e["time_s"] / dt), e["cause"])
    for tick in faults.non_finite_ticks:  # a non-finite reading is seen at the tick it is read
        if tick < TICKS and not any(t < tick for t in events):
            assert events.get(tick) == "sensor_nan", (tick, log.events)


ACTIONS = st.one_of(
    st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6)), max_size=4),
    st.tuples(st.floats(-10.0, 10.0), st.floats(-10.0, 10.0)),
    st.sampled_from([None, [0.1, [0.2, 0.3]], [[], 0.5], "ab", b"\x00\x01", True, [True, False], [[0.1, 0.2]], {"a": 1}, [0.1, "x"],
                     np.zeros(2, dtype=bool), np.zeros((2, 1)), np.array([1 + 2j, 0j]), np.float32([0.5, -0.5]),
                     np.int64([1, -1]), np.array(["0.1", "0.2"])]))


def _expected_duties(action):
    """The clipped duties a valid action gives, or None when it must be refused."""
    try:
        values = np.asarray(action)
    except Exception:  # noqa: BLE001 - ragged lists and the like: refused
        return None
    if values.shape != (2,) or values.dtype == np.bool_ or not (
            np.issubdtype(values.dtype, np.floating) or np.issubdtype(values.dtype, np.integer)):
        return None
    values = values.astype(float)
    return None if not np.isfinite(values).all() else np.clip(values, -1.0, 1.0)


@pytest.fixture(scope="module")
def envs():
    return dm_knee_env.load("nominal_sine", duration=1.0), KneeGymEnv("nominal_sine", duration=1.0)


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(ACTIONS)
def test_any_env_action_is_clipped_or_an_input_error_naming_it(envs, action):
    dm, gym_env = envs
    expected = _expected_duties(action)
    for env in (dm, gym_env):
        env.reset() if env is dm else env.reset(seed=0)
        before = env.twin.time
        if expected is None:
            with pytest.raises(InputError, match="action"):
                env.step(action)
            assert env.twin.time == before  # nothing stepped
        else:
            env.step(action)
            assert env.twin.time > before and np.array_equal(env.twin.duties, expected)


@settings(max_examples=30, deadline=None)
@given(st.lists(ACTIONS, min_size=2, max_size=2))
def test_any_vector_action_is_used_or_an_input_error_naming_the_space(actions):
    vec = _vector()
    vec.reset(seed=0)
    try:  # the batch as one array, as numpy makes it (a bool row beside a float one becomes float)
        batch = np.asarray(actions)
    except (TypeError, ValueError):
        batch = None
    valid = (batch is not None and batch.shape == (2, 2) and batch.dtype != np.bool_
             and (np.issubdtype(batch.dtype, np.floating) or np.issubdtype(batch.dtype, np.integer))
             and np.isfinite(batch).all())
    if not valid:
        with pytest.raises(InputError, match="action space"):
            vec.step(actions)
        assert all(env.twin.time == 0.0 for env in vec.envs)
    else:
        vec.step(actions)
        for env, row in zip(vec.envs, batch.astype(float)):
            assert np.array_equal(env.twin.duties, np.clip(row, -1.0, 1.0))


_VECTOR: list = []


def _vector() -> KneeVectorEnv:
    if not _VECTOR:
        _VECTOR.append(KneeVectorEnv("nominal_sine", num_envs=2, duration=1.0))
    return _VECTOR[0]


ARGUMENTS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**9, 10**9),
                      st.sampled_from([None, "0.1", True, [], [0.1], (0.1, 0.2, 0.3), (math.nan, 1.0), (1.0, -1.0),
                                       (2.0, 2.0), (7.0, 1.0), (1.0, 1.0)]))


@pytest.fixture(scope="module")
def twin():
    return hurex_mj.KneeTwin()


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(knee=ARGUMENTS, pressures=ARGUMENTS, valves=ARGUMENTS, duration=ARGUMENTS)
def test_the_twins_api_arguments_are_used_or_an_input_error_naming_them(twin, knee, pressures, valves, duration):
    twin.reset()
    for name, call in (("knee", lambda: twin.reset(knee=knee)),
                       ("pressures_bar", lambda: twin.reset(pressures_bar=pressures)),
                       ("valves", lambda: twin.step(valves, 0.01)),
                       ("duration", lambda: twin.step((0.0, 0.0), duration))):
        try:
            call()
        except InputError as exc:
            assert name in str(exc), (name, str(exc))
        except TypeError as exc:  # not a sequence where a sequence is needed: Python's own message
            raise AssertionError(f"{name}: a TypeError instead of an InputError: {exc}") from exc
        assert math.isfinite(twin.knee) and np.isfinite(twin.pressures_bar).all()
