"""External knee torques: pulse shapes and impulse against closed forms, the other loads, bad values rejected."""

import math

import numpy as np
import pytest

from hurex_mj.plant import disturbances as dist

#: The physics must not depend on the callback backend: every test runs on both.
pytestmark = pytest.mark.usefixtures("twin_backend")


@pytest.mark.parametrize("shape, middle", [("half_sine", 1.0), ("rectangle", 1.0), ("triangle", 1.0),
                                           ("raised_cosine", 1.0)])
def test_pulse_shapes_peak_in_the_middle_and_vanish_outside(shape, middle):
    pulse = dist.TorquePulse(start=2.0, duration=0.4, peak=-8.0, shape=shape)
    assert pulse.torque(2.2, 0.0, 0.0) == pytest.approx(-8.0 * middle)
    assert pulse.torque(1.99, 0.0, 0.0) == 0.0 and pulse.torque(2.41, 0.0, 0.0) == 0.0
    assert isinstance(pulse.torque(2.1, 0.0, 0.0), float)


def test_half_sine_pulse_impulse():
    pulse = dist.TorquePulse(start=0.0, duration=0.3, peak=8.0)
    t = np.linspace(0.0, 0.3, 30001)
    impulse = np.trapezoid([pulse.torque(x, 0.0, 0.0) for x in t], t)
    assert impulse == pytest.approx(2.0 / math.pi * 8.0 * 0.3, rel=1e-6)


def test_other_loads():
    assert dist.ConstantTorque(2.0, start=1.0, stop=2.0).torque(1.5, 0.0, 0.0) == 2.0
    assert dist.ConstantTorque(2.0, start=1.0, stop=2.0).torque(2.5, 0.0, 0.0) == 0.0
    assert dist.SineTorque(3.0, period=4.0).torque(1.0, 0.0, 0.0) == pytest.approx(3.0)
    catch = dist.Spasticity(gain=2.0, threshold=1.0)
    assert catch.torque(0.0, 0.0, 0.5) == 0.0
    assert catch.torque(0.0, 0.0, 3.0) == pytest.approx(-4.0)
    assert catch.torque(0.0, 0.0, -3.0) == pytest.approx(4.0)


@pytest.mark.parametrize("kwargs", [dict(start=-1.0, duration=0.3, peak=1.0), dict(start=0.0, duration=0.0, peak=1.0),
                                    dict(start=0.0, duration=0.3, peak=math.nan),
                                    dict(start=0.0, duration=0.3, peak=1.0, shape="square")])
def test_bad_pulses_are_rejected(kwargs):
    with pytest.raises(ValueError):
        dist.TorquePulse(**kwargs)


def test_a_constant_torque_without_an_end_lasts_forever():
    load = dist.ConstantTorque(5.0)
    assert load.stop == math.inf and load.torque(1.0e6, 0.0, 0.0) == 5.0
    with pytest.raises(ValueError, match="stop"):
        dist.ConstantTorque(5.0, start=2.0, stop=1.0)
