"""A long KneeTwin.step (issue 26 item 8): Ctrl-C stops it at a chunk boundary, the twin whole
there and usable; an uninterrupted long step is the same mj_step sequence as many short ones."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import textwrap
import time

import numpy as np
import pytest

from hurex_mj.plant.sensors import SensorSpec
from hurex_mj.plant.twin import CHUNK_STEPS, KneeTwin

LONG_STEP = textwrap.dedent("""
    import sys, time
    from hurex_mj.plant.twin import KneeTwin
    twin = KneeTwin(backend=sys.argv[1])
    twin.reset(knee=0.2, pressures_bar=(2.0, 2.0))
    twin.step((0.0, 0.0), 0.01)  # compiled and warm before the long step
    tic = time.perf_counter()
    try:
        print("stepping", flush=True)
        twin.step((0.05, -0.05), 3600.0)
    except KeyboardInterrupt:
        print(f"interrupted at {twin.time!r} after {time.perf_counter() - tic:.2f} s", flush=True)
        steps = round(twin.time / twin.params.timestep)
        twin.step((0.0, 0.0), 0.01)  # whole and usable
        m = twin.measure()
        print(f"steps {steps} then {round(twin.time / twin.params.timestep)} knee {m.knee!r}", flush=True)
    else:
        print("the step completed", flush=True)
""")


@pytest.mark.parametrize("backend", ["native", "python"])
def test_ctrl_c_stops_a_long_step_at_a_chunk_boundary(backend):
    env = {**os.environ, "MUJOCO_GL": "egl"}
    process = subprocess.Popen([sys.executable, "-c", LONG_STEP, backend], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, env=env, cwd=tempfile.gettempdir())
    try:
        assert process.stdout.readline().strip() == "stepping", process.stderr.read()
        time.sleep(0.5)  # into the long step (it lasts far longer): no marker can come from inside one MuJoCo call
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=20)  # the whole step is minutes: it must not run to its end
    finally:
        process.kill()
    assert process.returncode == 0, err
    lines = out.splitlines()
    assert lines[0].startswith("interrupted at "), out
    first, then = int(lines[1].split()[1]), int(lines[1].split()[3])
    assert (first - 10) % CHUNK_STEPS == 0 and 10 < first < 3_600_000  # stopped at a boundary of the long step
    assert then == first + 10
    assert np.isfinite(float(lines[1].split()[-1]))


def test_a_long_step_is_the_same_steps_as_many_short_ones():
    """Delayed sensors too: the channels read the same recorded history."""
    sensors = SensorSpec.realistic()
    steps = 2 * CHUNK_STEPS + 345

    def twin() -> KneeTwin:
        t = KneeTwin(sensors=sensors, seed=3)
        t.reset(knee=0.3, pressures_bar=(1.5, 2.5))
        return t

    one, many = twin(), twin()
    one.step((0.3, -0.2), steps * one.params.timestep)
    with many.callbacks():
        for _ in range(steps):
            many.step((0.3, -0.2))
    assert one.time == many.time
    for field in ("qpos", "qvel", "act", "userdata"):
        assert np.array_equal(getattr(one.data, field), getattr(many.data, field)), field
    a, b = one.measure(), many.measure()
    assert (a.knee, a.hip) == (b.knee, b.hip)
    assert np.array_equal(a.pressures_bar, b.pressures_bar) and np.array_equal(a.cable_forces, b.cable_forces)
