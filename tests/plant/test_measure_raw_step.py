"""measure() finds a raw mj_step made after an mj_forward inside callbacks(), as the next step() does (issue 26 item 15)."""

from __future__ import annotations

import mujoco
import pytest

import hurex_mj


@pytest.mark.parametrize("backend", ["python", "native"])
def test_measure_finds_a_raw_step_after_a_forward_inside_the_block(clean_callbacks, backend):
    twin = hurex_mj.KneeTwin(backend=backend)
    twin.step((0.5, -0.5), 0.05)  # pressures moving: act_dot is far from zero
    with twin.callbacks():
        mujoco.mj_forward(twin.model, twin.data)
    twin.measure()  # a forward alone is no step
    mujoco.mj_step(twin.model, twin.data)  # without the callbacks
    with pytest.raises(RuntimeError, match="without its pneumatic callbacks"):
        twin.measure()
    with pytest.raises(RuntimeError, match="without its pneumatic callbacks"):
        twin.step((0.5, -0.5), 0.01)


@pytest.mark.parametrize("backend", ["python", "native"])
def test_measure_after_honest_steps_and_forwards_is_not_flagged(clean_callbacks, backend):
    twin = hurex_mj.KneeTwin(backend=backend)
    twin.measure()  # straight after the reset's forward
    with twin.callbacks():
        for _ in range(10):
            mujoco.mj_forward(twin.model, twin.data)
            twin.measure()
            twin.data.ctrl[:2] = (0.6, -0.6)
            mujoco.mj_step(twin.model, twin.data, nstep=3)
            twin.measure()
    for _ in range(10):
        twin.step((0.3, -0.2), 0.01)
        twin.measure()
    twin.reset(knee=0.2)
    twin.measure()
