"""References: analytic derivatives against finite differences, defaults, the factory's errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hurex_mj.controllers.base import ReferenceSample
from hurex_mj.tasks import gait
from hurex_mj.tasks.references import (
    REFERENCES,
    ChirpReference,
    GaitReference,
    SineReference,
    StepReference,
    make_reference,
)
from hurex_mj.tasks.trajectories import Constant

CASES = {
    "sine": {},
    "sine_hip": {"hip_flexion_deg": 30.0, "offset_deg": 5.0, "phase_deg": 40.0},
    "step": {"amplitude_deg": 25.0, "rise_time_s": 0.7, "start_s": 0.4},
    "chirp": {"start_frequency_hz": 0.1, "end_frequency_hz": 2.0, "duration_s": 10.0},
    "gait": {},
    "gait_slow": {"stride_period_s": 12.0, "phase": 0.3, "knee_scale": 0.5},
}


def build(case):
    kind = case.split("_")[0]
    return make_reference(kind, **CASES[case])


@pytest.mark.parametrize("case", list(CASES))
def test_analytic_derivatives_match_finite_differences(case):
    ref = build(case)
    h = 1e-5
    for t in np.linspace(0.05, min(ref.duration, 12.0) - 0.05, 37):
        s, sp, sm = ref.sample(t), ref.sample(t + h), ref.sample(t - h)
        for value, derivative in (("angle", "velocity"), ("velocity", "acceleration"),
                                  ("acceleration", "jerk"), ("hip_angle", "hip_velocity"),
                                  ("hip_velocity", "hip_acceleration")):
            fd = (getattr(sp, value) - getattr(sm, value)) / (2 * h)
            scale = max(1.0, abs(getattr(s, derivative)))
            assert getattr(s, derivative) == pytest.approx(fd, abs=2e-5 * scale), (case, t, derivative)


@pytest.mark.parametrize("case", list(CASES))
def test_every_reference_gives_samples_a_hip_and_a_duration(case):
    ref = build(case)
    assert ref.duration > 0.0
    s = ref.sample(0.3)
    assert isinstance(s, ReferenceSample)
    hip = ref.hip.state(0.3)
    assert (s.hip_angle, s.hip_velocity, s.hip_acceleration) == pytest.approx(hip)
    assert ref.knee.derivatives(0.3) == pytest.approx((s.angle, s.velocity, s.acceleration, s.jerk))


def test_sine_defaults_are_the_papers_experiment():
    ref = make_reference("sine")
    assert isinstance(ref, SineReference)
    assert ref.period_s == 20.0 and ref.duration == 60.0
    assert ref.sample(0.0).angle == 0.0
    assert ref.sample(5.0).angle == pytest.approx(math.radians(10.0))
    assert ref.sample(15.0).angle == pytest.approx(math.radians(-10.0))
    assert isinstance(ref.hip, Constant) and ref.hip.angle == 0.0


def test_sine_is_about_the_hanging_position_for_a_flexed_hip():
    ref = make_reference("sine", hip_flexion_deg=30.0)
    s = ref.sample(0.0)
    assert s.hip_angle == pytest.approx(-math.radians(30.0))  # flexion = negative theta_h
    assert s.angle + s.hip_angle == pytest.approx(0.0)        # the shank hangs at the centre
    assert ref.sample(5.0).angle == pytest.approx(math.radians(40.0))


def test_step_is_smooth_and_reaches_its_target():
    ref = make_reference("step", amplitude_deg=15.0, rise_time_s=0.5, start_s=1.0, hold_s=2.0)
    assert isinstance(ref, StepReference)
    assert ref.duration == pytest.approx(3.5)
    assert ref.sample(0.9) == ReferenceSample(angle=0.0)
    end = ref.sample(1.5)
    assert end.angle == pytest.approx(math.radians(15.0))
    assert (end.velocity, end.acceleration, end.jerk) == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    mid = ref.sample(1.25)
    assert mid.angle == pytest.approx(math.radians(7.5))
    # jerk continuous at both ends (C3)
    for edge in (1.0, 1.5):
        assert ref.sample(edge - 1e-7).jerk == pytest.approx(ref.sample(edge + 1e-7).jerk, abs=1e-3)


def test_chirp_starts_at_its_start_frequency_and_ends_at_its_end_frequency():
    ref = make_reference("chirp", amplitude_deg=10.0, start_frequency_hz=0.2, end_frequency_hz=1.0, duration_s=20.0)
    assert isinstance(ref, ChirpReference)
    a = math.radians(10.0)

    def frequency(t):
        """Instantaneous frequency from one sample: x = A sin(phi), v = A cos(phi) phi'."""
        s = ref.sample(t)
        return abs(s.velocity) / math.sqrt(a * a - s.angle ** 2) / (2 * math.pi)

    for t_end, f_end in ((0.0, 0.2), (10.0, 0.6), (20.0, 1.0)):
        times = [t for t in np.linspace(t_end - 0.6, t_end, 61) if t >= 0.0 and abs(ref.sample(t).angle) < 0.5 * a]
        t = times[-1]
        expected = 0.2 + (1.0 - 0.2) * t / 20.0
        assert frequency(t) == pytest.approx(expected, rel=1e-9)
        assert expected == pytest.approx(f_end, abs=0.03)


def test_gait_reference_is_the_fit_in_the_twin_convention():
    ref = make_reference("gait")
    assert isinstance(ref, GaitReference)
    assert ref.stride_period_s == 1.1 and ref.duration == pytest.approx(11.0)
    hip_fit, knee_fit = gait.gait_fit()
    for phase in (0.025, 0.3, 0.725, 0.9):
        s = ref.sample(phase * 1.1)
        assert s.angle == pytest.approx(math.radians(float(knee_fit(phase))))
        assert s.hip_angle == pytest.approx(-math.radians(float(hip_fit(phase))))
    swing = ref.sample(0.725 * 1.1)
    assert math.degrees(swing.angle) == pytest.approx(73.9, abs=0.5)   # knee flexes in swing
    assert math.degrees(ref.sample(0.0275).hip_angle) < -40.0          # hip flexed at heel strike


def test_gait_phase_and_knee_scale():
    base = make_reference("gait", stride_period_s=2.0)
    shifted = make_reference("gait", stride_period_s=2.0, phase=0.25)
    assert shifted.sample(0.0).angle == pytest.approx(base.sample(0.5).angle)
    half = make_reference("gait", stride_period_s=2.0, knee_scale=0.5)
    mean = gait.gait_fit()[1].a0
    assert math.degrees(half.sample(0.7).angle) - mean == pytest.approx(
        0.5 * (math.degrees(base.sample(0.7).angle) - mean))


def test_factory_lists_kinds_and_options():
    assert set(REFERENCES) == {"sine", "step", "chirp", "gait"}
    with pytest.raises(ValueError, match="valid kinds: sine, step, chirp, gait"):
        make_reference("square")
    with pytest.raises(ValueError, match="valid options: amplitude_deg, period"):
        make_reference("sine", amplitud_deg=3.0)


@pytest.mark.parametrize("kind, option, value, message", [
    ("sine", "period_s", 0.0, r"period_s = 0.0 s is outside the allowed range \(0, 3600\] s"),
    ("sine", "amplitude_deg", 95.0, r"amplitude_deg = 95.0 deg is outside the allowed range \[0, 80\] deg"),
    ("sine", "cycles", -1.0, "cycles"),
    ("step", "rise_time_s", 0.0, "rise_time_s"),
    ("chirp", "end_frequency_hz", 20.0, "end_frequency_hz"),
    ("gait", "stride_period_s", 0.1, r"stride_period_s = 0.1 s is outside the allowed range \[0.5, 60\] s"),
    ("gait", "harmonics", 2.5, "harmonics"),
    ("gait", "knee_scale", 1.5, "knee_scale"),
    ("sine", "hip_flexion_deg", 150.0, "hip_flexion_deg"),
    ("sine", "amplitude_deg", "10", "amplitude_deg must be a number"),
])
def test_factory_rejects_bad_options_naming_them(kind, option, value, message):
    with pytest.raises(ValueError, match=message):
        make_reference(kind, **{option: value})


def test_references_must_stay_in_the_knee_range():
    with pytest.raises(ValueError, match="outside the twin's knee range"):
        make_reference("sine", amplitude_deg=50.0, offset_deg=50.0)
    with pytest.raises(ValueError, match="outside the twin's knee range"):
        make_reference("step", amplitude_deg=80.0, initial_deg=20.0)


@pytest.mark.parametrize("kind, old, new, value", [
    ("sine", "period", "period_s", 12.0), ("step", "start_time", "start_s", 2.0), ("step", "hold", "hold_s", 1.0),
    ("chirp", "duration", "duration_s", 30.0), ("gait", "stride_period", "stride_period_s", 4.0),
])
def test_the_0_1_option_names_are_errors_listing_the_new_ones(kind, old, new, value):
    """Removed in 0.3 (CHANGELOG.md): the old name is refused, never read as the new one."""
    with pytest.raises(ValueError, match=f"unknown option.*{old} for the {kind} reference; valid options: .*{new}"):
        make_reference(kind, **{old: value})
    with pytest.raises(ValueError, match=f"unknown option.*{old}"):
        make_reference(kind, **{old: value, new: value})
    assert getattr(make_reference(kind, **{new: value}), new) == value


def test_the_classes_neither_take_nor_answer_the_0_1_names():
    with pytest.raises(TypeError, match="period"):
        SineReference(period=12.0)
    with pytest.raises(TypeError, match="start_time"):
        StepReference(start_time=2.0)
    with pytest.raises(AttributeError, match="stride_period"):
        GaitReference(stride_period_s=3.0).stride_period
    with pytest.raises(AttributeError):
        SineReference().no_such_option
