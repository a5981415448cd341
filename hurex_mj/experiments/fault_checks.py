"""The supervisor on fault-free runs (false alarms) and the per-fault figures of the fault set.

:func:`false_alarms` runs shipped fault-free scenarios over many sensor-noise seeds with
realistic sensors, in lockstep (:func:`hurex_mj.sim.batch.run_lockstep`), and returns every
supervisor event. :func:`fault_figures` turns one fault run's log into the REPORT.md row:
time from the fault to its detection and to the safe state, peak pressure, knee range,
peak knee speed after the fault, and what was lost.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

import numpy as np

from hurex_mj.plant.sensors import SensorSpec
from hurex_mj.sim.batch import LoopSpec, run_lockstep
from hurex_mj.sim.build import build
from hurex_mj.sim.scenario import Scenario, load_scenario


def false_alarms(names: Sequence[str], seeds: Sequence[int], *, duration: float | None = None,
                 threads: int = 1) -> list[dict[str, Any]]:
    """Every supervisor event (and every failed run) of `names` x their controllers x `seeds`,
    with realistic sensors: an empty list is no false alarm."""
    specs, labels = [], []
    for name in names:
        scenario = load_scenario(name)
        if scenario.faults:
            continue
        for seed in seeds:
            noisy = dataclasses.replace(scenario, sensors=SensorSpec.realistic(),
                                        run=dataclasses.replace(scenario.run, seed=int(seed)))
            for controller in scenario.run.controllers:
                setup = build(noisy, controller, duration=duration)
                specs.append(LoopSpec(setup.twin, setup.controller, setup.reference, setup.duration,
                                      setup.initial_mean_force, setup.supervisor, setup.faults))
                labels.append((name, controller, int(seed)))
    found = []
    for (name, controller, seed), result in zip(labels, run_lockstep(specs, threads=threads, errors="return")):
        if isinstance(result, Exception):
            found.append({"scenario": name, "controller": controller, "seed": seed, "error": str(result)})
            continue
        found += [{"scenario": name, "controller": controller, "seed": seed, **event} for event in result.events]
    return found


def fault_figures(log: Any, scenario: Scenario) -> dict[str, Any]:
    """The fault-set figures of one run (times in s and ms, angles in deg)."""
    fault = scenario.faults[0] if scenario.faults else None
    start = fault.start if fault is not None else math.nan
    events = list(log.events)
    detected = events[0]["time_s"] if events else math.nan
    ts = float(log.time[1] - log.time[0]) if len(log.time) > 1 else math.nan
    # the safe state acts from the tick of detection: its duties are those of that tick's row
    safe = detected
    after = log.time >= start - 1e-9
    knee = np.degrees(log.knee)
    s = scenario.safety
    return {
        "fault": fault.kind if fault is not None else "",
        "fault_start_s": start,
        "detected": bool(events),
        "cause": events[0]["cause"] if events else "",
        "reaction": events[0]["reaction"] if events else "",
        "detection_ms": (detected - start) * 1e3 if events else math.nan,
        "safe_state_ticks_after_detection": (safe - detected) / ts if events else math.nan,
        "peak_pressure_bar": float(np.max(log.pressures_bar)),
        "pressure_ceiling_bar": s.pressure_ceiling,
        "knee_min_deg": float(knee.min()), "knee_max_deg": float(knee.max()),
        "soft_min_deg": math.degrees(s.knee_min), "soft_max_deg": math.degrees(s.knee_max),
        "margin_deg": math.degrees(s.knee_margin),
        "within_limits": bool(knee.min() >= math.degrees(s.knee_min - s.knee_margin)
                              and knee.max() <= math.degrees(s.knee_max + s.knee_margin)),
        "peak_velocity_after_deg_s": float(np.max(np.abs(np.degrees(log.knee_velocity[after])))) if after.any() else math.nan,
        "events": events,
    }


__all__ = ["false_alarms", "fault_figures"]
