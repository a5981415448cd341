"""A patient stronger than the device, given through the API, is named in the twin's PhysicallyImpossibleState (issue 26 item 15)."""

from __future__ import annotations

import math

import pytest

import hurex_mj
from hurex_mj.physics.params import TwinParams
from hurex_mj.plant.errors import PhysicallyImpossibleState
from hurex_mj.plant.patient import PatientKnee, beyond_device


@pytest.mark.parametrize("backend", ["python", "native"])
def test_a_patient_the_device_cannot_hold_is_named_with_its_fields_and_the_device_limits(backend):
    twin = hurex_mj.KneeTwin(knee_loads=[PatientKnee(stiffness=500.0, rest_angle=2.5)], backend=backend)
    with pytest.raises(PhysicallyImpossibleState) as info:
        for _ in range(300):
            twin.step((0.0, 0.0), 0.01)
    message = str(info.value)
    assert "PatientKnee stiffness = 500 N m/rad, rest_angle = 2.5 rad" in message
    assert "the device can hold there" in message and "lower stiffness or move rest_angle" in message
    assert f"at the knee angle of {math.degrees(twin.params.knee_limit):.0f} deg" in message


def test_a_patient_the_device_can_hold_is_not_named():
    plant = TwinParams()
    assert beyond_device([PatientKnee()], plant, 0.3, 0.0) == ""
    assert beyond_device([PatientKnee(stiffness=500.0, rest_angle=2.5)], plant, math.nan, 0.0) == ""
    assert beyond_device([], plant, 1.4, 0.0) == ""
    assert "PatientKnee" in beyond_device([PatientKnee(stiffness=500.0, rest_angle=2.5)], plant, 1.4, 0.0)
