"""The twin's MuJoCo callbacks: other models and the user's own callbacks are untouched,
the previous callbacks come back after every block (also on exceptions), and stepping the
model without them is detected."""

import mujoco
import numpy as np
import pytest

import hurex_mj

#: The physics must not depend on the callback backend: every test runs on both.
pytestmark = pytest.mark.usefixtures("twin_backend")


@pytest.fixture(scope="module")
def nominal_twin():
    return hurex_mj.KneeTwin()


# ---------------------------------------------------------------- callback isolation
FOREIGN_USER_XML = """
<mujoco model="foreign_user">
  <option timestep="0.002"/>
  <worldbody>
    <body>
      <joint name="j" type="hinge" axis="0 1 0" damping="0.05"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="1"/>
    </body>
  </worldbody>
  <actuator>
    <general name="user1" joint="j" dyntype="user" gaintype="user" biastype="user"/>
    <general name="user3" joint="j" dyntype="user" gaintype="user" biastype="user" actdim="3"/>
    <motor name="m" joint="j" gear="1"/>
  </actuator>
</mujoco>
"""

FOREIGN_PLAIN_XML = """
<mujoco model="foreign_plain">
  <worldbody>
    <body>
      <joint name="j" type="hinge" axis="0 1 0" damping="0.05"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="1"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="m" joint="j" gear="1"/>
    <general name="filt" joint="j" dyntype="filter" dynprm="0.05"/>
  </actuator>
</mujoco>
"""


def _step_foreign(model, n=300):
    data = mujoco.MjData(model)
    data.qpos[0] = 0.4
    data.ctrl[:] = np.linspace(0.2, -0.3, model.nu)
    if model.na:
        data.act[:] = np.linspace(0.5, -0.1, model.na)
    rows = []
    for _ in range(n):
        mujoco.mj_step(model, data)
        rows.append(np.concatenate([data.qpos, data.qvel, data.act, data.actuator_force, [data.time]]))
    return np.array(rows)


class _Sentinels:
    """A user's own callbacks for the foreign model (process-wide, like the twin's)."""

    def __init__(self):
        self.calls = 0

    def dyn(self, m, d, i):
        self.calls += 1
        if m.actuator_actnum[i] == 1:
            return d.ctrl[i] - 2.0 * d.act[m.actuator_actadr[i]]
        adr = m.actuator_actadr[i]
        for k in range(3):
            d.act_dot[adr + k] = 0.1 * (k + 1) - d.act[adr + k]
        return 0.0

    def gain(self, m, d, i):
        return 0.5

    def bias(self, m, d, i):
        return -0.2 * d.qvel[0]

    def control(self, m, d):
        d.ctrl[2] = 0.3 * np.sin(5.0 * d.time)

    def install(self):
        mujoco.set_mjcb_act_dyn(self.dyn)
        mujoco.set_mjcb_act_gain(self.gain)
        mujoco.set_mjcb_act_bias(self.bias)
        mujoco.set_mjcb_control(self.control)

    def installed(self):
        return (mujoco.get_mjcb_act_dyn() == self.dyn and mujoco.get_mjcb_act_gain() == self.gain
                and mujoco.get_mjcb_act_bias() == self.bias and mujoco.get_mjcb_control() == self.control)


def _none_installed():
    return (mujoco.get_mjcb_act_dyn() is None and mujoco.get_mjcb_act_gain() is None
            and mujoco.get_mjcb_act_bias() is None and mujoco.get_mjcb_control() is None)


@pytest.fixture(scope="module")
def foreign_models():
    # compiled before any Python callback is installed (MuJoCo #1014)
    for setter in (mujoco.set_mjcb_act_dyn, mujoco.set_mjcb_act_gain, mujoco.set_mjcb_act_bias,
                   mujoco.set_mjcb_control):
        setter(None)
    return (mujoco.MjModel.from_xml_string(FOREIGN_USER_XML), mujoco.MjModel.from_xml_string(FOREIGN_PLAIN_XML))


def test_foreign_models_unaffected_by_twin_callbacks(nominal_twin, foreign_models, clean_callbacks):
    twin = nominal_twin
    twin.reset()
    for model in foreign_models:
        reference = _step_foreign(model)
        with twin.callbacks():
            assert not _none_installed()
            inside = _step_foreign(model)
            twin.step((0.3, -0.3), duration=0.05)       # the twin works in between
            inside_again = _step_foreign(model)
        assert np.array_equal(reference, inside)
        assert np.array_equal(reference, inside_again)
        assert _none_installed()
    # sanity: the user model's defaults (gain 1, bias 0, act_dot 0) really are what is compared
    ref_user = _step_foreign(foreign_models[0])
    assert np.allclose(ref_user[:, 2:6], np.linspace(0.5, -0.1, 4))


def test_foreign_model_keeps_users_own_callbacks(nominal_twin, foreign_models, clean_callbacks):
    """With a user's callbacks installed, the twin's block hands the foreign model over to them."""
    model = foreign_models[0]
    twin = nominal_twin
    twin.reset()
    sentinels = _Sentinels()
    sentinels.install()
    reference = _step_foreign(model)
    assert sentinels.calls > 0
    without = _step_foreign(model)
    assert np.array_equal(reference, without)
    mujoco.set_mjcb_act_dyn(None)                   # the sentinels really change the result
    assert not np.array_equal(reference, _step_foreign(model))
    sentinels.install()
    with twin.callbacks():
        inside = _step_foreign(model)
        twin.step((0.3, -0.3), duration=0.05)
    assert np.array_equal(reference, inside)
    assert sentinels.installed()
    # and twin.step alone also restores them
    twin.step((0.1, 0.1), duration=0.01)
    assert sentinels.installed()


def test_twin_unaffected_by_users_callbacks(foreign_models, clean_callbacks):
    """The twin's own physics is the same whether or not other callbacks were installed."""
    def run():
        twin = hurex_mj.KneeTwin()
        log = []
        for u in [(0.5, -0.2), (-0.3, 0.4), (0.0, 0.0)]:
            twin.step(u, duration=0.1)
            log.append([twin.knee, *twin.pressures_pa, *twin.cable_forces])
        return np.array(log)

    plain = run()
    twin = hurex_mj.KneeTwin()           # compile before installing Python callbacks
    sentinels = _Sentinels()
    sentinels.install()
    log = []
    for u in [(0.5, -0.2), (-0.3, 0.4), (0.0, 0.0)]:
        twin.step(u, duration=0.1)
        log.append([twin.knee, *twin.pressures_pa, *twin.cable_forces])
    assert np.array_equal(plain, np.array(log))
    assert sentinels.installed()


def test_callbacks_restored_after_block_and_on_exception(nominal_twin, clean_callbacks):
    twin = nominal_twin
    twin.reset()
    # previous = None
    with twin.callbacks():
        assert mujoco.get_mjcb_act_dyn() is not None and mujoco.get_mjcb_control() is not None
    assert _none_installed()
    with pytest.raises(KeyError):
        with twin.callbacks():
            twin.step((0.2, 0.2), duration=0.01)
            raise KeyError("boom")
    assert _none_installed()
    # previous = a user's sentinel functions
    sentinels = _Sentinels()
    sentinels.install()
    with twin.callbacks():
        assert not sentinels.installed()
        with twin.callbacks():                      # nested blocks keep the installation
            pass
        assert not sentinels.installed()
    assert sentinels.installed()
    with pytest.raises(ZeroDivisionError):
        with twin.callbacks():
            1 / 0
    assert sentinels.installed()


class _FailingLoad:
    def torque(self, t, knee, knee_velocity):
        if t > 0.02:
            raise OverflowError("load model failed")
        return 0.0


def test_callbacks_restored_when_a_callback_raises(clean_callbacks):
    twin = hurex_mj.KneeTwin(knee_loads=[_FailingLoad()])
    with pytest.raises(OverflowError):
        twin.step((0.0, 0.0), duration=0.1)
    assert _none_installed()
    # the aborted mj_step leaves the data mid-step; reset, then the same with a user's callbacks
    twin.reset()
    sentinels = _Sentinels()
    sentinels.install()
    with pytest.raises(OverflowError):
        twin.step((0.0, 0.0), duration=0.1)
    assert sentinels.installed()


def test_raw_step_without_callbacks_is_detected(nominal_twin, clean_callbacks):
    twin = nominal_twin
    twin.reset()
    twin.step((0.2, 0.2), duration=0.01)
    with twin.callbacks():                       # raw stepping inside the block is fine
        mujoco.mj_step(twin.model, twin.data, nstep=5)
    twin.measure()
    twin.step((0.2, 0.2), duration=0.01)
    mujoco.mj_step(twin.model, twin.data)        # outside: gain 1, bias 0, act_dot 0 silently
    with pytest.raises(RuntimeError, match="without"):
        twin.step((0.2, 0.2))
    with pytest.raises(RuntimeError):
        twin.measure()
    twin.reset()                                 # reset clears it
    twin.step((0.2, 0.2))
    twin.measure()


def test_a_twin_builds_inside_another_twins_block(clean_callbacks):
    """Compiling with a Python callback installed fails in MuJoCo (#1014): building a twin,
    or an environment, inside another twin's block must still work."""
    from hurex_mj.envs import dm_env as env

    first = hurex_mj.KneeTwin()
    with first.callbacks():
        second = hurex_mj.KneeTwin(shank_mass=5.0)
        environment = env.load("nominal_sine")
        assert mujoco.get_mjcb_act_dyn() == first._callbacks._own()["dyn"]  # the open block kept its callbacks
    second.step((0.2, -0.2), 0.05)
    environment.reset()
    assert mujoco.get_mjcb_act_dyn() is None


def test_blocks_closing_out_of_order_restore_what_was_there(clean_callbacks):
    a, b = hurex_mj.KneeTwin(), hurex_mj.KneeTwin()
    outer_a, outer_b = a.callbacks(), b.callbacks()
    outer_a.__enter__()
    outer_b.__enter__()
    outer_a.__exit__(None, None, None)  # a closes first
    assert mujoco.get_mjcb_act_dyn() == b._callbacks._own()["dyn"]
    b.step((0.1, 0.0), 0.02)  # b still steps with its own callbacks
    outer_b.__exit__(None, None, None)
    assert all(get() is None for get in (mujoco.get_mjcb_act_dyn, mujoco.get_mjcb_act_gain,
                                         mujoco.get_mjcb_act_bias, mujoco.get_mjcb_control))
    hurex_mj.KneeTwin()  # and a later twin builds


def test_a_raw_step_after_a_forward_inside_the_block_is_detected(clean_callbacks):
    """mj_forward inside callbacks() counts the coming step as seen; a raw mj_step outside
    then runs without the pneumatics. The twin finds it at its next step."""
    twin = hurex_mj.KneeTwin()
    twin.step((0.5, -0.5), 0.05)  # pressures moving: act_dot is far from zero
    with twin.callbacks():
        mujoco.mj_forward(twin.model, twin.data)
    mujoco.mj_step(twin.model, twin.data)  # without the callbacks
    with pytest.raises(RuntimeError, match="without its pneumatic callbacks"):
        twin.step((0.5, -0.5), 0.01)


def test_steps_and_forwards_with_the_callbacks_are_not_flagged(clean_callbacks):
    twin = hurex_mj.KneeTwin()
    with twin.callbacks():
        for _ in range(20):
            mujoco.mj_forward(twin.model, twin.data)
            twin.data.ctrl[:2] = (0.6, -0.6)
            mujoco.mj_step(twin.model, twin.data, nstep=3)
    twin.step((0.1, 0.1), 0.02)
    twin.measure()


def test_blocks_reopened_out_of_order_do_not_loop_on_a_third_model(clean_callbacks):
    """Each twin hands another model to the twin that owns it or to what was there before,
    never to a chain of twins (which closing and reopening out of order makes circular)."""
    a, b, c = hurex_mj.KneeTwin(), hurex_mj.KneeTwin(), hurex_mj.KneeTwin()
    block_a, block_b = a.callbacks(), b.callbacks()
    block_a.__enter__()
    block_b.__enter__()
    block_a.__exit__(None, None, None)
    with a.callbacks():
        mujoco.mj_forward(c.model, c.data)  # a third twin's model: no recursion
        a.step((0.1, 0.0), 0.01)
    block_b.__exit__(None, None, None)
    assert mujoco.get_mjcb_act_dyn() is None


def test_a_raw_step_is_still_reported_when_a_load_raises_in_the_same_call(clean_callbacks):
    from hurex_mj.plant.disturbances import ConstantTorque

    class Breaks:
        def torque(self, t, knee, knee_velocity):
            if t > 0.0605:
                raise ValueError("a load fails")
            return 0.0

    twin = hurex_mj.KneeTwin(knee_loads=[Breaks(), ConstantTorque(0.0)])
    twin.step((0.5, -0.5), 0.05)
    with twin.callbacks():
        mujoco.mj_forward(twin.model, twin.data)
    mujoco.mj_step(twin.model, twin.data)  # without the callbacks
    with pytest.raises(ValueError, match="a load fails"):
        twin.step((0.5, -0.5), 0.02)
    with pytest.raises(RuntimeError, match="without its pneumatic callbacks"):
        twin.step((0.5, -0.5), 0.01)
