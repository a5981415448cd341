"""KneeTwin API: input validation, clipping, sensors (noise, quantisation, delay)."""

import math

import mujoco
import numpy as np
import pytest

import hurex_mj
from hurex_mj import ChannelSpec, PhysicallyImpossibleState, SensorSpec
from hurex_mj.core.fields import InputError
from hurex_mj.tasks.trajectories import Sine


@pytest.fixture(scope="module")
def twin():
    return hurex_mj.KneeTwin()


# ---------------------------------------------------------------- construction
def test_unknown_parameter_is_named():
    with pytest.raises(ValueError, match="shank_mas") as info:
        hurex_mj.KneeTwin(shank_mas=6.0)
    assert "shank_mass" in str(info.value)          # lists the valid names


@pytest.mark.parametrize("name, value, range_text", [
    ("shank_mass", -1.0, "(0, 50]"),
    ("shank_mass", 0.0, "(0, 50]"),
    ("thigh_mass", -2.0, "(0, 50]"),
    ("shank_length", -0.1, "(0, 1]"),
    ("shank_length", 0.0, "(0, 1]"),
    ("thigh_length", -0.42, "(0, 1]"),
    ("supply_pressure_bar", 0.0, "(0, 6]"),        # at atmosphere
    ("supply_pressure_bar", -0.5, "(0, 6]"),       # below atmosphere
    ("valve_area_max", 0.0, "(0, 0.0001]"),
    ("valve_area_max", -1e-6, "(0, 0.0001]"),
    ("shank_mass", math.nan, "(0, 50]"),
    ("timestep", math.inf, "(0, 0.0025]"),
])
def test_bad_parameter_names_field_and_range(name, value, range_text):
    with pytest.raises(ValueError) as info:
        hurex_mj.KneeTwin(**{name: value})
    message = str(info.value)
    assert name in message
    assert range_text in message


def test_valid_overrides_are_applied():
    t = hurex_mj.KneeTwin(shank_mass=6.0, supply_pressure_bar=5.0)
    assert t.params.shank_mass == 6.0
    assert t.params.supply_pa == pytest.approx(5e5 + 101325.0)


def test_physically_impossible_state_is_runtime_error():
    assert issubclass(hurex_mj.PhysicallyImpossibleState, RuntimeError)


# ---------------------------------------------------------------- step
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("index", [0, 1])
def test_non_finite_duty_raises(twin, bad, index):
    twin.reset()
    duties = [0.1, 0.1]
    duties[index] = bad
    with pytest.raises(ValueError, match=rf"valves\[{index}\].*\[-1, 1\]"):
        twin.step(tuple(duties))
    assert twin.time == 0.0                           # nothing was stepped


def test_wrong_number_of_duties(twin):
    twin.reset()
    with pytest.raises(ValueError, match="valves"):
        twin.step((0.1, 0.2, 0.3))


def test_duties_outside_range_are_clipped(twin):
    twin.reset(pressures_bar=(2.0, 2.0))
    twin.step((2.0, -3.0), duration=0.05)
    np.testing.assert_array_equal(twin.duties, [1.0, -1.0])
    clipped = (twin.knee, *twin.pressures_pa)
    twin.reset(pressures_bar=(2.0, 2.0))
    twin.step((1.0, -1.0), duration=0.05)
    assert (twin.knee, *twin.pressures_pa) == clipped
    # inflating raised the flexor, venting lowered the extensor
    assert twin.pressures_bar[0] > 2.0 > twin.pressures_bar[1]


def test_duration_rounding_and_validation(twin):
    twin.reset()
    twin.step((0.0, 0.0), duration=0.0104)
    assert twin.time == pytest.approx(0.010, abs=1e-12)
    twin.step((0.0, 0.0))
    assert twin.time == pytest.approx(0.011, abs=1e-12)
    for bad in (0.0, -0.01, 0.0004):
        with pytest.raises(ValueError, match=r"duration.*\[0.001, 3600\] s"):
            twin.step((0.0, 0.0), duration=bad)


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_duration_raises_value_error_naming_it(twin, bad):
    twin.reset()
    with pytest.raises(ValueError, match="duration"):
        twin.step((0.0, 0.0), duration=bad)


# ---------------------------------------------------------------- reset
@pytest.mark.parametrize("pressures, index", [
    ((math.nan, 2.0), 0), ((2.0, math.inf), 1), ((-math.inf, 2.0), 0),
    ((-0.1, 2.0), 0), ((2.0, 6.5), 1), ((7.0, 2.0), 0)])
def test_reset_bad_pressures(twin, pressures, index):
    with pytest.raises(ValueError, match=rf"pressures_bar\[{index}\].*\[0, 6\] bar"):
        twin.reset(pressures_bar=pressures)


def test_reset_pressures_follow_supply_override():
    t = hurex_mj.KneeTwin(supply_pressure_bar=4.0)
    with pytest.raises(ValueError, match=r"\[0, 4\]"):
        t.reset(pressures_bar=(4.5, 1.0))
    t.reset(pressures_bar=(4.0, 0.0))
    np.testing.assert_allclose(t.pressures_pa, [4e5 + 101325.0, 101325.0], rtol=1e-12)


@pytest.mark.parametrize("knee", [1.6, -1.51, math.nan, math.inf, 3.0])
def test_reset_knee_outside_joint_limits(twin, knee):
    with pytest.raises(ValueError, match=r"knee.*\[-1.5, 1.5\] rad"):
        twin.reset(knee=knee)


def test_reset_knee_limit_follows_override():
    t = hurex_mj.KneeTwin(knee_limit=1.0)
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        t.reset(knee=1.2)
    t.reset(knee=-1.0)
    assert t.knee == -1.0


def test_reset_sets_state(twin):
    twin.reset(knee=0.3, pressures_bar=(1.5, 4.0))
    assert twin.time == 0.0
    assert twin.knee == 0.3 and twin.knee_velocity == 0.0
    np.testing.assert_allclose(twin.pressures_bar, [1.5, 4.0], rtol=1e-12)
    np.testing.assert_allclose(twin.pressures_pa, [251325.0, 501325.0], rtol=1e-12)
    assert twin.air_used == 0.0 and np.all(twin.air_exhausted_per_pma == 0.0)
    # eq 14, by hand
    np.testing.assert_allclose(twin.contractions, [0.015 + 0.02 * (0.3 + math.pi / 4),
                                                   0.015 + 0.02 * (math.pi / 4 - 0.3)], rtol=1e-12)


# ---------------------------------------------------------------- sensors
def _same(a, b):
    return (a.time == b.time and a.knee == b.knee and a.knee_velocity == b.knee_velocity and a.hip == b.hip
            and np.array_equal(a.cable_forces, b.cable_forces) and np.array_equal(a.pressures_bar, b.pressures_bar))


def test_ideal_sensors_equal_truth():
    t = hurex_mj.KneeTwin(hip=Sine(0.2, 1.0))
    t.reset(knee=0.2, pressures_bar=(3.0, 2.0))
    assert _same(t.measure(), t.truth())
    for _ in range(20):
        t.step((0.4, -0.2), duration=0.01)
        m = t.measure()
        assert _same(m, t.truth())
        assert m.knee == t.knee and m.hip == t.hip
        np.testing.assert_array_equal(m.pressures_bar, t.pressures_bar)
        np.testing.assert_array_equal(m.cable_forces, t.cable_forces)


def test_knee_noise_std():
    sigma = 0.002
    t = hurex_mj.KneeTwin(sensors=SensorSpec.ideal().with_knee_noise(sigma), seed=5)
    t.reset(knee=0.1)
    t.step((0.0, 0.0), duration=0.01)
    reads = np.array([t.measure().knee for _ in range(4000)])
    err = reads - t.knee
    assert abs(np.std(err) - sigma) < 0.1 * sigma
    assert abs(np.mean(err)) < 4 * sigma / math.sqrt(len(err))
    # only the knee channel is noisy
    m = t.measure()
    assert m.hip == t.hip and np.array_equal(m.pressures_bar, t.pressures_bar)


def test_noise_std_over_a_run():
    sigma = 0.05
    spec = SensorSpec(pressures_bar=ChannelSpec(noise_std=sigma))
    t = hurex_mj.KneeTwin(sensors=spec, seed=9)
    t.reset()
    errs = []
    for _ in range(1500):
        t.step((0.2, -0.1), duration=0.002)
        errs.append(t.measure().pressures_bar - t.pressures_bar)
    errs = np.array(errs)
    assert errs.shape == (1500, 2)
    np.testing.assert_allclose(errs.std(axis=0), sigma, rtol=0.1)


def test_quantisation():
    q_knee, q_p = 2 * math.pi / 4096, 0.01
    spec = SensorSpec(knee=ChannelSpec(resolution=q_knee), pressures_bar=ChannelSpec(resolution=q_p))
    t = hurex_mj.KneeTwin(sensors=spec)
    t.reset(knee=0.123456, pressures_bar=(2.345678, 1.0))
    for _ in range(30):
        t.step((0.3, 0.1), duration=0.01)
        m = t.measure()
        k = m.knee / q_knee
        assert k == pytest.approx(round(k), abs=1e-9)
        assert abs(m.knee - t.knee) <= q_knee / 2 + 1e-12
        steps = m.pressures_bar / q_p
        np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
        assert np.all(np.abs(m.pressures_bar - t.pressures_bar) <= q_p / 2 + 1e-12)
        assert m.hip == t.hip


def test_delay_returns_older_sample_per_timestep_stepping():
    """Stepping one timestep at a time, a 5 ms delay returns the truth of 5 steps ago."""
    t = hurex_mj.KneeTwin(sensors=SensorSpec(knee=ChannelSpec(delay=0.005)))
    t.reset(knee=0.0, pressures_bar=(4.0, 1.0))
    truths = [t.truth()]
    for k in range(60):
        t.step((0.5, -0.5))
        truths.append(t.truth())
        m = t.measure()
        assert m.time == t.time
        older = truths[max(len(truths) - 1 - 5, 0)]
        assert m.knee == older.knee
        np.testing.assert_array_equal(m.pressures_bar, t.pressures_bar)   # undelayed channel
    assert truths[-1].knee != truths[-6].knee                           # the knee moved


def test_delay_is_the_specified_delay_with_coarse_steps():
    """A 1 ms sensor delay (SensorSpec.realistic uses it) must read the truth of 1 ms ago even
    when the twin is stepped in 10 ms blocks (a 100 Hz controller): reference from an identical
    twin stepped one timestep at a time."""
    spec = SensorSpec(knee=ChannelSpec(delay=0.001))
    coarse = hurex_mj.KneeTwin(sensors=spec)
    fine = hurex_mj.KneeTwin()
    coarse.reset(knee=0.0, pressures_bar=(4.0, 1.0))
    fine.reset(knee=0.0, pressures_bar=(4.0, 1.0))
    fine_knee = {0: fine.knee}
    for k in range(1, 101):
        fine.step((0.5, -0.5))
        fine_knee[k] = fine.knee
    for block in range(1, 11):
        coarse.step((0.5, -0.5), duration=0.01)
        n = 10 * block
        assert coarse.knee == fine_knee[n]                                # same physics
        read = coarse.measure().knee
        lag = [n - k for k in range(n, -1, -1) if fine_knee[k] == read]
        assert read == fine_knee[n - 1], f"a 1 ms delay read the truth of {lag[0] if lag else '?'} ms ago"


def test_sensor_spec_rejects_negative_values():
    with pytest.raises(ValueError, match="noise_std"):
        ChannelSpec(noise_std=-0.1)
    with pytest.raises(ValueError, match="delay"):
        ChannelSpec(delay=math.nan)


def test_mj_forward_inside_the_callbacks_block_is_not_a_missed_step():
    """mj_forward runs the control callback without advancing time; it must not be taken
    for a step, and raw steps inside the block count as proper steps."""
    twin = hurex_mj.KneeTwin()
    twin.reset(knee=0.2, pressures_bar=(3.0, 2.0))
    with twin.callbacks():
        mujoco.mj_forward(twin.model, twin.data)
        mujoco.mj_step(twin.model, twin.data)
        mujoco.mj_forward(twin.model, twin.data)
    twin.step((0.1, 0.1), 0.01)          # no RuntimeError
    assert twin.time == pytest.approx(0.011)


def test_ground_truth_survives_a_raw_forward_without_callbacks():
    """An mj_forward outside the block leaves MuJoCo's default gain in actuator_force; the
    twin's cable forces come from the state (eq 10 inverted by hand here) and stay right."""
    twin = hurex_mj.KneeTwin()
    twin.reset(knee=0.2, pressures_bar=(3.0, 2.0))
    twin.step((0.0, 0.0), 0.01)
    mujoco.mj_forward(twin.model, twin.data)
    assert np.all(twin.data.actuator_force[:2] == 0.0)       # the silent default MuJoCo applied
    theta = twin.knee
    for k, sign in enumerate((1.0, -1.0)):
        c = (0.015 + 0.02 * (math.pi / 4 + sign * theta)) / 0.3 * 100.0
        p = twin.pressures_bar[k]
        offset = 0.025 + 0.2181 * c - 0.01748 * c**2 + 0.000533 * c**3
        slope = 0.001016 - 4.796e-05 * c + 7.474e-06 * c**2
        assert twin.cable_forces[k] == pytest.approx(max((p - offset) / slope, 0.0), rel=1e-9)
    assert np.all(twin.cable_forces > 100.0)


def test_physics_named_accessors_match_the_twin():
    twin = hurex_mj.KneeTwin(hip=Sine(0.2, 1.0))
    twin.reset(knee=0.3, pressures_bar=(2.5, 1.5))
    twin.step((0.4, -0.2), 0.05)
    assert twin.physics.knee_angle() == twin.knee
    assert twin.physics.hip_angle() == twin.hip
    np.testing.assert_array_equal(twin.physics.pressures_pa(), twin.pressures_pa)
    np.testing.assert_allclose(twin.pressures_bar, (twin.pressures_pa - 101325.0) / 1e5, rtol=1e-12)


@pytest.mark.parametrize("supply", [0.5, 1.0, 1.999])
def test_the_twin_builds_at_every_allowed_supply_pressure(supply):
    twin = hurex_mj.KneeTwin(supply_pressure_bar=supply)
    np.testing.assert_allclose(twin.pressures_bar, [supply, supply])
    twin.step((0.0, 0.0), 0.01)


def test_after_an_impossible_state_the_twin_refuses_to_step_until_reset():
    twin = hurex_mj.KneeTwin()
    twin.data.act[twin.indices.pma_pressure[0]] = 2.0e6  # Pa abs: far above supply + margin
    with pytest.raises(PhysicallyImpossibleState):
        twin.step((0.0, 0.0), 0.01)
    stopped = twin.time
    with pytest.raises(PhysicallyImpossibleState, match="reset"):
        twin.step((0.0, 0.0), 0.01)
    assert twin.time == stopped
    twin.reset()
    twin.step((0.0, 0.0), 0.01)
    assert twin.time == pytest.approx(0.01)


@pytest.mark.parametrize("valves", [{0: 0.5, 1: -0.5}, {0.5, -0.5}, "ab", b"ab", 0.5, None])
def test_duties_that_are_no_ordered_pair_are_refused_not_read_as_their_keys(valves):
    """Issue 26 item 13: a dict or a set was taken as its keys (duties (0, 1))."""
    twin = hurex_mj.KneeTwin()
    with pytest.raises(InputError, match="valves must be two duties"):
        twin.step(valves)
    with pytest.raises(InputError, match="pressures_bar must be two gauge pressures"):
        twin.reset(pressures_bar={0: 1.0, 1: 2.0} if isinstance(valves, dict) else 0.5 if valves is None else valves)
    twin.step(np.array([0.5, -0.5]))  # an array and a list are still pairs
    twin.step([0.5, -0.5])
