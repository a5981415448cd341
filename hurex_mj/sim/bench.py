"""Speed benchmark of the twin: simulated seconds per wall second, and the ratio to the
same model stepped with MuJoCo's built-in actuators, measured in one run.

``hurex-mj bench [--seconds S] [--repeats N]`` (:mod:`hurex_mj.cli.bench`) prints a table. Nothing here is asserted:
these machines are shared and noisy, so only ratios from one run are meaningful.

Cases (each steps 10 ms chunks, as a 100 Hz controller would):
- ``twin.step``: the full twin through its public API (callbacks installed per call, sensor
  history, physical-state checks);
- ``twin, raw mj_step``: the twin's model stepped with ``mujoco.mj_step(m, d, 10)`` inside
  ``with twin.callbacks()`` (the pneumatic and hip callbacks only);
- ``built-in actuators``: the same MJCF with the two PMAs replaced by built-in
  first-order filter actuators with affine bias, and the hip drive left unpowered.

It also prints the Python time of one controller tick (issue #3's target: <= 100 us)
for each registered controller on the paper's sine reference.
"""

from __future__ import annotations

import time
from typing import Callable

import mujoco
import numpy as np

from hurex_mj.controllers import CONTROLLERS, make_controller
from hurex_mj.physics.params import TwinParams
from hurex_mj.plant.model import build_mjcf
from hurex_mj.plant.twin import KneeTwin
from hurex_mj.tasks.references import make_reference

_CHUNK_S = 0.01


def _duty_sequence(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, size=(n, 2))


def builtin_actuator_model(params: TwinParams) -> mujoco.MjModel:
    """The twin's MJCF with built-in filter actuators in place of the pneumatic callbacks."""
    root = build_mjcf(params)
    for name in ("flexor_pma", "extensor_pma"):
        act = root.find("actuator", name)
        act.dclass = None
        act.dyntype, act.dynprm = "filter", [0.05]
        act.gaintype, act.gainprm = "fixed", [-1000.0]
        act.biastype, act.biasprm = "affine", [0.0, 0.0, 0.0]
        act.actdim = 1
        act.ctrlrange, act.forcerange = [-1, 1], [-100000, 0]
    return mujoco.MjModel.from_xml_string(root.to_xml_string(), assets=root.get_assets())


def _time_run(stepper: Callable[[np.ndarray], None], duties: np.ndarray) -> float:
    tic = time.perf_counter()
    for u in duties:
        stepper(u)
    return time.perf_counter() - tic


def measure(seconds: float = 10.0, repeats: int = 3) -> dict[str, float]:
    """Simulated seconds per wall second of each case (best of `repeats`, interleaved)."""
    n = int(round(seconds / _CHUNK_S))
    duties = _duty_sequence(n)
    twin = KneeTwin()
    nsub = int(round(_CHUNK_S / twin.params.timestep))
    builtin = builtin_actuator_model(twin.params)
    builtin_data = mujoco.MjData(builtin)

    def twin_api(u: np.ndarray) -> None:
        twin.step(u, _CHUNK_S)

    def twin_raw(u: np.ndarray) -> None:
        twin.data.ctrl[:2] = u
        mujoco.mj_step(twin.model, twin.data, nstep=nsub)

    def builtin_raw(u: np.ndarray) -> None:
        builtin_data.ctrl[:2] = u
        mujoco.mj_step(builtin, builtin_data, nstep=nsub)

    best = {"twin.step": np.inf, "twin, raw mj_step": np.inf, "built-in actuators": np.inf}
    for _ in range(repeats):
        twin.reset(pressures_bar=(2.0, 2.0))
        best["twin.step"] = min(best["twin.step"], _time_run(twin_api, duties))
        twin.reset(pressures_bar=(2.0, 2.0))
        with twin.callbacks():
            best["twin, raw mj_step"] = min(best["twin, raw mj_step"], _time_run(twin_raw, duties))
        mujoco.mj_resetData(builtin, builtin_data)
        best["built-in actuators"] = min(best["built-in actuators"], _time_run(builtin_raw, duties))
    return {name: seconds / wall for name, wall in best.items()}


def controller_ticks_us(ticks: int = 5000) -> dict[str, float]:
    """Median wall time of one ``controller.step`` (us) per registered controller."""
    reference = make_reference("sine")
    measurement = KneeTwin().reset()
    samples = [reference.sample(0.01 * k) for k in range(ticks)]
    result = {}
    for name in sorted(CONTROLLERS):
        controller = make_controller(name)
        controller.reset()
        times = np.empty(ticks)
        for k, sample in enumerate(samples):
            tic = time.perf_counter()
            controller.step(0.01 * k, measurement, sample)
            times[k] = time.perf_counter() - tic
        result[name] = float(np.median(times) * 1e6)
    return result


def format_table(speeds: dict[str, float], seconds: float) -> str:
    reference = speeds["built-in actuators"]
    lines = [f"simulated {seconds:g} s per case, 1 ms Euler steps in 10 ms chunks, random duties",
             "| case | simulated s / wall s | ratio to built-in |", "|---|---|---|"]
    for name, speed in speeds.items():
        lines.append(f"| {name} | {speed:.1f} | {speed / reference:.3f} |")
    return "\n".join(lines)
