"""A muscle law is a thing: the registry holds eq 10 and the physical law, and a toy law added
in this file alone runs a twin on both backends, bit for bit, with the force of its formula."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pytest

from hurex_mj.core.units import PA_PER_BAR
from hurex_mj.physics import mckibben
from hurex_mj.physics.muscle_laws import MUSCLE_LAWS, MuscleLaw, law_code, muscle_names, resolve_muscle
from hurex_mj.physics.muscle_laws.law import no_state_rates
from hurex_mj.physics.statics import holding_pressures_bar
from hurex_mj.plant import layout
from hurex_mj.plant.native.entry_points import numba_missing
from hurex_mj.plant.twin import KneeTwin
from hurex_mj.sim import schema


# ---- the toy law: F = stiffness * P_gauge * (1 - c / c_max), no states ----
@dataclass(frozen=True)
class ToyParams:
    stiffness: float = 2.0e-3  # N per Pa gauge at zero contraction
    c_max: float = 0.09  # m, the contraction at which the pull vanishes


def toy_tendon_gain(p, k, c, act, states):
    return -p[k] * (1.0 - c / p[k + 1])


def toy_tendon_bias(p, k, c, act, states, atmosphere):
    return p[k] * (1.0 - c / p[k + 1]) * atmosphere


def toy_force(params, contraction_m, pressure_bar, states=()):
    return max(0.0, params.stiffness * pressure_bar * PA_PER_BAR * (1.0 - contraction_m / params.c_max))


def toy_pressure_bar(params, contraction_m, force_n):
    return np.asarray(force_n) / (params.stiffness * (1.0 - np.asarray(contraction_m) / params.c_max)) / PA_PER_BAR


TOY = MuscleLaw(name="toy", states=0, params_type=ToyParams, force=toy_force, pressure_bar_for_force=toy_pressure_bar,
                tendon_gain=toy_tendon_gain, tendon_bias=toy_tendon_bias, state_rates=no_state_rates,
                words=lambda params: (params.stiffness, params.c_max), description="a linear toy")


@pytest.fixture
def toy(monkeypatch):
    monkeypatch.setitem(MUSCLE_LAWS, TOY.name, TOY)
    return TOY


def test_the_registry_holds_the_shipped_laws():
    assert muscle_names()[:2] == ("eq10", "physical")
    assert MUSCLE_LAWS["eq10"].states == 0 and MUSCLE_LAWS["physical"].states == mckibben.ELEMENTS
    assert resolve_muscle("eq10") == (MUSCLE_LAWS["eq10"], None)
    params = mckibben.McKibbenParams(f0=1.0)
    assert resolve_muscle(params) == (MUSCLE_LAWS["physical"], params)
    assert not hasattr(mckibben.McKibbenParams, "state_rates")  # the law's state rates replace it
    with pytest.raises(ValueError, match="toy"):
        KneeTwin(muscle="toy", backend="python")
    assert schema.MUSCLE_KEY.spec.choices == muscle_names()


def _run(backend: str) -> tuple[KneeTwin, list[tuple[float, ...]]]:
    twin = KneeTwin(muscle="toy", backend=backend)
    assert twin.backend == backend
    twin.reset(0.3, (2.5, 2.0))
    samples = []
    for k in range(150):
        twin.step(valves=(0.5 if k < 60 else -0.3, -0.2 if k < 90 else 0.4), duration=0.01)
        samples.append(twin.truth_sample())
    return twin, samples


def _toy_pull(twin: KneeTwin, params: ToyParams) -> np.ndarray:
    """The toy formula from the model's state, independently of the law's functions."""
    gauge = (np.asarray(twin.pressures_pa) - twin.params.atmosphere_pa)
    return np.maximum(0.0, params.stiffness * gauge * (1.0 - twin.contractions / params.c_max))


@pytest.mark.skipif(numba_missing() is not None, reason="the native backend needs numba")
def test_a_toy_law_runs_a_twin_on_both_backends(toy):
    assert law_code(toy) == 2.0 and schema.MUSCLE_KEY.read("plant", "toy") == "toy"
    python, native = _run("python"), _run("native")
    assert python[1] == native[1]  # bit for bit
    twin = native[0]
    params = ToyParams()
    np.testing.assert_allclose(twin.cable_forces, _toy_pull(twin, params), rtol=1e-12)
    assert twin.cable_forces.min() > 0.0 and twin.hysteresis_states.shape == (2, 0)
    # MuJoCo's actuator force is the callbacks' gain * P + bias: minus the pull at the actuator lengths
    for run in (python[0], native[0]):
        with run._callbacks.installed():
            mujoco.mj_forward(run.model, run.data)
        d, idx = run.data, run.indices
        c = run.params.pneumatics().contraction_at_zero_angle - d.actuator_length[list(idx.pma_actuators)]
        gauge = d.act[list(idx.pma_pressure)] - run.params.atmosphere_pa
        expected = params.stiffness * gauge * (1.0 - c / params.c_max)
        np.testing.assert_allclose(-d.actuator_force[list(idx.pma_actuators)], expected, rtol=1e-12)
    # the statics ask the law too
    knee = 0.2
    pressures = holding_pressures_bar(twin.params, knee, 0.0, 300.0, "toy")
    assert np.all(pressures > 0.0)


def test_a_twin_words_carry_the_law(toy):
    twin = KneeTwin(muscle="toy", backend="python")
    words = twin._callbacks.words
    assert words[layout.W.muscle] == 2.0
    assert words[layout.LAW_WORDS:layout.LAW_WORDS + 2] == [ToyParams().stiffness, ToyParams().c_max]
