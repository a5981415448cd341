"""The native (numba) backend: struct offsets, agreement with the Python backend, the cache, the fall-back."""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import mujoco
import numpy as np
import pytest

import hurex_mj
from hurex_mj.core.units import PA_PER_BAR
from hurex_mj.plant import layout
from hurex_mj.plant.faults import FaultSchedule, ValveStuckClosed, ValveStuckOpen
from hurex_mj.plant.native import entry_points as native
from hurex_mj.plant.native.callbacks import BackendFallbackWarning, choose_backend
from hurex_mj.plant.native.offsets import Offsets, choose_offset, find_offsets
from hurex_mj.plant.valves import ProportionalValves
from hurex_mj.sim import runner
from hurex_mj.sim.build import build
from hurex_mj.sim.scenario import load_scenario
from hurex_mj.tasks.trajectories import Sampled, Sine

_OFFSETOF = """
#include <stdio.h>
#include <stddef.h>
#include <mujoco/mujoco.h>
int main(void) {{ printf("{formats}\\n", {fields}); return 0; }}
"""


def test_offsets_match_the_headers_shipped_with_mujoco(tmp_path):
    """The offsets found at run time are offsetof() in the C headers of the installed MuJoCo."""
    compiler = shutil.which("gcc") or shutil.which("cc")
    include = Path(mujoco.__file__).parent / "include"
    if compiler is None or not (include / "mujoco" / "mujoco.h").exists():
        pytest.skip("needs a C compiler and MuJoCo's headers")
    fields = [(("mjModel" if name.startswith("model_") else "mjData"), name.split("_", 1)[1]) for name in Offsets._fields]
    source = _OFFSETOF.format(formats=" ".join(["%zu"] * len(fields)),
                              fields=", ".join(f"offsetof({s}, {f})" for s, f in fields))
    (tmp_path / "offsets.c").write_text(source)
    subprocess.run([compiler, f"-I{include}", str(tmp_path / "offsets.c"), "-o", str(tmp_path / "offsets")],
                   check=True, capture_output=True)
    expected = [int(v) for v in subprocess.run([str(tmp_path / "offsets")], capture_output=True, text=True,
                                               check=True).stdout.split()]
    assert list(find_offsets()) == expected


def test_a_stray_copy_of_an_address_in_one_probe_does_not_move_the_offset():
    """The candidates of a failure seen in the suite: one probe's mjData held a stale copy of
    qpos's address past the pointers (162264), which the last-match rule took; the field is
    where both probes hold it, the last common candidate (a zero-size array before it shares
    the address: 160680)."""
    assert choose_offset("data_qpos", [160680, 160696, 162264], [160680, 160696]) == 160696
    assert choose_offset("data_qpos", [160680, 160696], [160680, 160696, 161000]) == 160696
    with pytest.raises(RuntimeError, match="data_qpos is not at one offset common"):
        choose_offset("data_qpos", [160696], [160704])


def test_a_scalar_must_sit_at_exactly_one_common_offset():
    assert choose_offset("data_time", [8, 160656], [160656, 170000]) == 160656
    with pytest.raises(RuntimeError, match="data_time"):
        choose_offset("data_time", [8, 160656], [8, 160656])


def _pair(**kwargs):
    return [hurex_mj.KneeTwin(backend=backend, **kwargs) for backend in ("native", "python")]


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.array_equal(a, b))


def test_open_loop_random_duties_bit_identical():
    """10 s of random duties: knee and pressures agree bit for bit (target: 1e-9 relative)."""
    traces = []
    for twin in _pair():
        rng = np.random.default_rng(7)
        trace = []
        with twin.callbacks():
            for _ in range(1000):
                twin.step(tuple(rng.uniform(-1.0, 1.0, 2)), 0.01)
                trace.append((twin.knee, *twin.pressures_pa, twin.air_used))
        traces.append(np.array(trace))
    assert traces[0].shape == (1000, 4)
    assert _same(*traces)


@pytest.mark.parametrize("hip", [Sine(amplitude=0.4, period=1.3, offset=0.1, phase=0.2),
                                 Sampled(times=(0.0, 0.5, 1.2, 2.0, 10.0), angles=(0.0, 0.3, -0.2, 0.4, 0.0))],
                         ids=["sine", "sampled"])
def test_moving_hip_bit_identical(hip):
    """10 s with the hip driven: hip and knee agree bit for bit, and the hip follows its trajectory."""
    traces = []
    for twin in _pair(hip=hip):
        trace = []
        with twin.callbacks():
            for _ in range(1000):
                twin.step((0.05, -0.05), 0.01)
                trace.append((twin.hip, twin.knee, *twin.pressures_pa))
        traces.append(np.array(trace))
    assert _same(*traces)
    times = 0.01 * np.arange(1, 1001)
    wanted = np.array([hip.state(t)[0] for t in times])
    assert np.max(np.abs(traces[0][:, 0] - wanted)) < 5e-3  # the computed-torque drive tracks it


@pytest.mark.parametrize("name", ["nominal_sine", "gait_spastic", "torque_disturbance", "muscle_physical"])
def test_closed_loop_runs_bit_identical(name):
    """The paper's nominal closed loop and two with patient / disturbance loads and realistic sensors."""
    scenario = load_scenario(name)
    logs = []
    for backend in ("native", "python"):
        setup = build(scenario, "ff_pid", duration=6.0, backend=backend)
        assert setup.twin.backend == backend
        logs.append(runner.run(setup.twin, setup.controller, setup.reference, setup.duration,
                               initial_mean_force=setup.initial_mean_force))
    for field in ("knee", "knee_measured", "hip", "pressures_bar", "cable_forces", "duties", "air_used"):
        assert _same(getattr(logs[0], field), getattr(logs[1], field)), field


def test_each_model_carries_its_own_parameters():
    """One compiled function, two twins of different plants, stepped alternately: each gets its own physics."""
    small, big = hurex_mj.KneeTwin(valve_area_max=1e-6), hurex_mj.KneeTwin(valve_area_max=4e-6)
    alone = hurex_mj.KneeTwin(valve_area_max=4e-6)
    for twin in (small, big, alone):
        twin.reset(pressures_bar=(2.0, 2.0))
    for _ in range(20):
        small.step((1.0, -1.0), 0.01)
        big.step((1.0, -1.0), 0.01)
        alone.step((1.0, -1.0), 0.01)
    assert _same(big.pressures_pa, alone.pressures_pa)
    assert big.pressures_bar[0] > small.pressures_bar[0] + 0.1
    words = big.model.numeric_data
    assert words[layout.W.magic] == layout.MAGIC and words[layout.W.flexor_area] == 4e-6


def test_stuck_valve_and_leak_agree_with_python():
    """A flexor valve pair stuck at full inlet (the fault words) on a leaking, weakened bank."""
    valves = ProportionalValves(2e-6, (1.0, 0.5), (0.0, 3e-7))
    stuck = [ValveStuckOpen(start=0.0, pma="flexor", valve="inlet"),
             ValveStuckClosed(start=0.0, pma="flexor", valve="exhaust")]
    traces = []
    for backend in ("native", "python"):
        twin = hurex_mj.KneeTwin(valves=valves, backend=backend)
        assert twin.backend == backend
        FaultSchedule(stuck, twin.params.supply_pressure_bar * PA_PER_BAR).apply_plant(twin, 0.0)
        twin.step((-1.0, 0.4), 0.3)
        assert twin.pressures_bar[0] > 2.5  # the stuck-open inlet fills against an exhaust command
        traces.append(np.array([*twin.pressures_pa, twin.knee]))
    assert _same(*traces)


def test_a_user_written_load_runs_in_python_with_compiled_actuators():
    class Push:
        def torque(self, t, knee, knee_velocity):
            return 2.0 if t > 0.1 else 0.0

    native_twin, python_twin = _pair(knee_loads=[Push()])
    assert native_twin.backend == "native" and not native_twin._callbacks.native_control
    for twin in (native_twin, python_twin):
        twin.step((0.0, 0.0), 0.5)
    assert native_twin.knee == python_twin.knee and native_twin.knee > 0.01


def test_a_user_written_hip_trajectory_runs_in_python_on_both_backends():
    """A hip with ``state`` only (no record) gives what the recorded trajectory of the same law gives."""
    sine = Sine(amplitude=0.2, period=0.8)

    class MyHip:
        def state(self, t):
            return sine.state(t)

    knees = []
    for backend in ("native", "python"):
        for hip in (sine, MyHip()):
            twin = hurex_mj.KneeTwin(hip=hip, backend=backend)
            if backend == "native":
                assert twin._callbacks.native_control == (hip is sine)
            twin.step((0.3, -0.3), 0.3)
            knees.append((twin.knee, twin.hip))
    assert all(k == knees[0] for k in knees) and abs(knees[0][1]) > 0.01


def test_a_subclass_that_changes_the_law_is_not_compiled():
    class Stiffer(hurex_mj.plant.patient.PatientKnee):
        def torque(self, t, knee, knee_velocity):
            return 3.0 * super().torque(t, knee, knee_velocity)

    assert layout.load_records([Stiffer()]) is None
    assert layout.load_records([hurex_mj.plant.patient.PatientKnee()]) is not None


def test_a_valve_bank_without_a_compiled_form_falls_back_with_a_warning():
    class Odd:
        def areas(self, pma_index, duty):
            return (abs(duty) * 1e-6, 0.0)

    with pytest.warns(BackendFallbackWarning, match="no compiled form"):
        twin = hurex_mj.KneeTwin(valves=Odd())
    assert twin.backend == "python"
    twin.step((0.5, 0.5), 0.05)


def test_without_numba_the_twin_falls_back_with_one_clear_message(monkeypatch):
    monkeypatch.setattr(hurex_mj.plant.native.callbacks, "numba_missing", lambda: "numba is not installed (test)")
    with pytest.warns(BackendFallbackWarning, match="numba is not installed"):
        assert choose_backend("native", ProportionalValves(2e-6)) == "python"
    with pytest.warns(BackendFallbackWarning):
        twin = hurex_mj.KneeTwin()
    assert twin.backend == "python"


def test_an_unknown_backend_names_the_choices():
    with pytest.raises(ValueError, match="backend = 'gpu' is not one of native, python"):
        hurex_mj.KneeTwin(backend="gpu")


def test_the_cache_key_changes_with_the_offsets():
    offsets = find_offsets()
    other = offsets._replace(data_time=offsets.data_time + 8)
    assert native._fingerprint(offsets, "0.68") != native._fingerprint(other, "0.68")
    from hurex_mj.physics.muscle_laws import MUSCLE_LAWS

    laws = tuple(MUSCLE_LAWS.values())
    assert native._fingerprint(offsets, "0.68", laws) != native._fingerprint(offsets, "0.68", laws[:1])
    assert native._fingerprint(offsets, "0.68") != native._fingerprint(offsets, "0.69")
    assert native.compiled_callbacks().source.name.startswith("hurex_native_")


def test_foreign_models_see_mujocos_defaults():
    """Inside a native twin's block another model's user actuator gets act_dot 0, gain 1, bias 0."""
    twin = hurex_mj.KneeTwin()
    other = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><joint name='j'/><geom size='.1'/></body></worldbody><actuator>"
        "<general joint='j' dyntype='user' gaintype='user' biastype='user' actdim='1'/></actuator></mujoco>")
    data = mujoco.MjData(other)
    data.ctrl[0], data.act[0] = 0.5, 0.25
    with twin.callbacks():
        assert mujoco.get_mjcb_act_dyn() is native.compiled_callbacks().dyn
        mujoco.mj_forward(other, data)
    assert data.act_dot[0] == 0.0 and data.actuator_force[0] == pytest.approx(0.25)
    assert math.isfinite(twin.knee)


def test_the_native_backend_compiles_every_body_the_python_backend_runs():
    """One source: native.compiled registers FUNCTIONS with numba, so each must list every function
    of the bodies and of the record evaluator (the Python-only helpers aside)."""
    import inspect

    from hurex_mj.plant import bodies, records

    # the muscle seam's plain form looks the law up in the registry; each set of laws gets a generated seam
    for module, python_only in ((bodies, {*bodies.SEAM, "_law_of"}), (records, {"own_record"})):
        defined = {f for name, f in vars(module).items() if inspect.isfunction(f) and f.__module__ == module.__name__
                   and name not in python_only}
        assert set(module.FUNCTIONS) == defined, module.__name__
