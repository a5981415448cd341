"""Speed benchmark of the twin: every case of the speed issue measured in one run, as ratios.

``hurex-mj bench`` (:mod:`hurex_mj.cli.bench`) prints the table and writes it as JSON.
Nothing here is asserted: these machines are shared and noisy, so only ratios from one
run are meaningful.

Cases (the stepping cases hold random duties for 10 ms chunks, as a 100 Hz controller would):
- ``twin.step``: the full twin through its public API (callbacks installed per call,
  sensor history, physical-state checks), native and Python backends;
- ``twin, raw mj_step``: the twin's model stepped with ``mujoco.mj_step(m, d, 10)`` inside
  ``with twin.callbacks()`` (the pneumatic and hip callbacks only), both backends;
- ``built-in actuators``: the same MJCF with the two PMAs replaced by built-in
  first-order filter actuators with affine bias, and the hip drive left unpowered;
- the paper's nominal closed loop (nominal_sine, FF+PID), both backends;
- a lockstep batch of closed-loop nominal runs (half PID, half FF+PID) with 1 and 2 threads;
- the median Python time of one controller tick per registered controller;
- the first-use compile time of the native callbacks (a fresh process with empty caches)
  and their start from the disk cache (a second fresh process).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from typing import Callable, Sequence

import mujoco
import numpy as np

from hurex_mj.controllers import CONTROLLERS, make_controller
from hurex_mj.physics.params import TwinParams
from hurex_mj.plant.layout import BACKENDS
from hurex_mj.plant.model import build_mjcf
from hurex_mj.plant.twin import KneeTwin
from hurex_mj.sim import runner
from hurex_mj.sim.build import build
from hurex_mj.sim.lockstep import LoopSpec, run_lockstep
from hurex_mj.sim.scenario import load_scenario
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
    """Simulated seconds per wall second of each stepping case (best of `repeats`, interleaved)."""
    n = int(round(seconds / _CHUNK_S))
    duties = _duty_sequence(n)
    twins = {backend: KneeTwin(backend=backend) for backend in BACKENDS}
    params = twins["native"].params
    nsub = int(round(_CHUNK_S / params.timestep))
    builtin = builtin_actuator_model(params)
    builtin_data = mujoco.MjData(builtin)

    def builtin_raw(u: np.ndarray) -> None:
        builtin_data.ctrl[:2] = u
        mujoco.mj_step(builtin, builtin_data, nstep=nsub)

    best = {"built-in actuators": np.inf}
    for _ in range(repeats):
        for backend, twin in twins.items():
            twin.reset(pressures_bar=(2.0, 2.0))
            api = f"twin.step ({backend})"
            best[api] = min(best.get(api, np.inf), _time_run(lambda u, t=twin: t.step(u, _CHUNK_S), duties))
            twin.reset(pressures_bar=(2.0, 2.0))

            def raw(u: np.ndarray, t=twin) -> None:
                t.data.ctrl[:2] = u
                mujoco.mj_step(t.model, t.data, nstep=nsub)

            with twin.callbacks():
                key = f"twin, raw mj_step ({backend})"
                best[key] = min(best.get(key, np.inf), _time_run(raw, duties))
        mujoco.mj_resetData(builtin, builtin_data)
        best["built-in actuators"] = min(best["built-in actuators"], _time_run(builtin_raw, duties))
    return {name: seconds / wall for name, wall in best.items()}


def closed_loop(seconds: float = 60.0, scenario_name: str = "nominal_sine", controller: str = "ff_pid") -> dict[str, float]:
    """Simulated seconds per wall second of the scenario's closed loop, per backend (one run each)."""
    scenario = load_scenario(scenario_name)
    result = {}
    for backend in BACKENDS:
        setup = build(scenario, controller, duration=seconds, backend=backend)
        tic = time.perf_counter()
        runner.run(setup.twin, setup.controller, setup.reference, setup.duration,
                   initial_mean_force=setup.initial_mean_force)
        result[backend] = setup.duration / (time.perf_counter() - tic)
    return result


def lockstep(runs: int = 64, seconds: float = 10.0, threads: Sequence[int] = (1, 2)) -> dict[int, float]:
    """Aggregate simulated seconds per wall second of `runs` nominal closed loops in lockstep, per thread count."""
    scenario = load_scenario("nominal_sine")
    result = {}
    for count in threads:
        specs = []
        for k in range(runs):
            setup = build(scenario, "ff_pid" if k % 2 else "pid", duration=seconds)
            specs.append(LoopSpec(setup.twin, setup.controller, setup.reference, setup.duration,
                                  setup.initial_mean_force))
        tic = time.perf_counter()
        run_lockstep(specs, threads=count)
        result[count] = runs * seconds / (time.perf_counter() - tic)
    return result


_STARTUP = """
import json, time
t0 = time.perf_counter()
from hurex_mj.plant.native.entry_points import compiled_callbacks
compiled = compiled_callbacks()
print(json.dumps({"seconds": time.perf_counter() - t0}))
"""


def compile_times() -> dict[str, float]:
    """Seconds to make the native callbacks ready in a fresh process: with empty caches
    (numba's and the generated module's), then again from the caches just written."""
    with tempfile.TemporaryDirectory(prefix="hurex-bench-") as folder:
        env = dict(os.environ, HUREX_MJ_CACHE_DIR=os.path.join(folder, "hurex"),
                   NUMBA_CACHE_DIR=os.path.join(folder, "numba"))
        times = []
        for _ in range(2):
            done = subprocess.run([sys.executable, "-c", _STARTUP], env=env, capture_output=True, text=True,
                                  check=True)
            times.append(json.loads(done.stdout.strip().splitlines()[-1])["seconds"])
    return {"first use (empty caches)": times[0], "from the disk cache": times[1]}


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


def run_all(seconds: float = 10.0, repeats: int = 3, batch_runs: int = 64, loop_seconds: float = 60.0,
            progress: Callable[[float], None] | None = None) -> dict:
    """Every case, in one run: the figures of :func:`format_table`; `progress` (if given) is
    told the fraction of the cases done after each."""
    cases = (("stepping", lambda: measure(seconds, repeats)), ("closed_loop", lambda: closed_loop(loop_seconds)),
             ("lockstep", lambda: lockstep(batch_runs, seconds)), ("controller_tick_us", controller_ticks_us),
             ("compile_s", compile_times))
    figures: dict = {}
    for done, (name, case) in enumerate(cases, start=1):
        figures[name] = case()
        if progress is not None:
            progress(done / len(cases))
    figures["settings"] = {"seconds": seconds, "repeats": repeats, "batch_runs": batch_runs,
                           "loop_seconds": loop_seconds}
    return figures


def format_table(figures: dict) -> str:
    """The benchmark as Markdown tables (ratios to the built-in-actuator model and to real time)."""
    speeds, settings = figures["stepping"], figures["settings"]
    reference = speeds["built-in actuators"]
    lines = [f"simulated {settings['seconds']:g} s per stepping case, 1 ms Euler steps in 10 ms chunks, random duties",
             "", "| case | simulated s / wall s | ratio to built-in |", "|---|---|---|"]
    lines += [f"| {name} | {speed:.1f} | {speed / reference:.3f} |" for name, speed in speeds.items()]
    lines += ["", f"| paper's nominal closed loop (FF+PID, {settings['loop_seconds']:g} s) | x real time |", "|---|---|"]
    lines += [f"| {backend} backend | {speed:.0f} |" for backend, speed in figures["closed_loop"].items()]
    batch = figures["lockstep"]
    lines += ["", f"| lockstep batch, {settings['batch_runs']} nominal closed loops x {settings['seconds']:g} s "
              "| aggregate x real time |", "|---|---|"]
    lines += [f"| {count} thread{'s' if count > 1 else ''} | {speed:.0f} |" for count, speed in batch.items()]
    if 1 in batch and 2 in batch:
        lines.append(f"| parallel efficiency, 1 -> 2 threads | {batch[2] / (2 * batch[1]):.0%} |")
    lines += ["", "| controller | median tick (us, Python) |", "|---|---|"]
    lines += [f"| {name} | {tick:.1f} |" for name, tick in figures["controller_tick_us"].items()]
    lines += ["", "| native callbacks ready in a fresh process | s |", "|---|---|"]
    lines += [f"| {name} | {value:.2f} |" for name, value in figures["compile_s"].items()]
    return "\n".join(lines)
