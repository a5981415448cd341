"""Shared test setup for hurex-mj.

MUJOCO_GL must be set before anything imports dm_control (which reads it at import);
EGL works on these CPU-only machines (Mesa), OSMesa does not.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import pytest  # noqa: E402


@pytest.fixture
def clean_callbacks():
    """Guarantee that no MuJoCo callback is installed before and after a test.

    MuJoCo callbacks are process-wide globals: a test that leaks one would silently change
    every later test (and compiling a model with a Python callback installed fails).
    """
    def clear():
        mujoco.set_mjcb_act_dyn(None)
        mujoco.set_mjcb_act_gain(None)
        mujoco.set_mjcb_act_bias(None)
        mujoco.set_mjcb_control(None)
        mujoco.set_mjcb_passive(None)

    clear()
    yield
    clear()


@pytest.fixture(params=["native", "python"])
def twin_backend(request, monkeypatch):
    """Run the test once per callback backend: every KneeTwin built without an explicit
    ``backend`` gets this one (the physics must not depend on the backend)."""
    from hurex_mj.plant.twin import KneeTwin

    defaults = dict(KneeTwin.__init__.__kwdefaults__)
    defaults["backend"] = request.param
    monkeypatch.setattr(KneeTwin.__init__, "__kwdefaults__", defaults)
    return request.param
