"""The supervisor on fault-free runs (false alarms) and the per-fault figures of the fault set.

:func:`false_alarms` runs shipped fault-free scenarios over many sensor-noise seeds with
realistic sensors, in lockstep (:func:`hurex_mj.sim.lockstep.run_lockstep`), and returns every
supervisor event; :func:`sweep_false_alarms` does the same for the cases of a grid sweep
from its answer on (the valve-sizing study's valves big enough for each stride). :func:`fault_figures`
measures one fault run's log for the REPORT.md row
(:mod:`hurex_mj.analysis.fault_table` renders it and judges the targets): time from the
fault to its detection and to the safe state, peak pressure, knee range, peak knee speed
after the fault.
"""

from __future__ import annotations

import dataclasses
import math
import re
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from hurex_mj.experiments.sweep.design import Case, build_cases
from hurex_mj.experiments.sweep.spec import load_sweep
from hurex_mj.plant.faults import describe
from hurex_mj.plant.sensors import SensorSpec
from hurex_mj.sim.build import build
from hurex_mj.sim.lockstep import LoopSpec, run_lockstep
from hurex_mj.sim.scenario import Scenario, load_scenario
from hurex_mj.sim.supervisor import SafetySettings

#: Times closer than this are the same tick, s (the log's times are sums of 10 ms steps).
TIME_EPS_S = 1e-9
#: A PMA this close below the pressure ceiling counts as at it, bar: the ceiling guard acts
#: on the measured pressure, the log holds the true one (ideal sensors: equal).
CEILING_BAND_BAR = 0.05
#: Two duties this close are the same (the log stores the duties the valves got, clipped).
DUTY_TOL = 1e-12
_SAFE_STATE_TEXT = re.compile(r"safe state (\w+)")
#: A later event's change of the latched state (an escalation, a switch, a release): the state taken.
_STATE_CHANGE = re.compile(r"(?:escalated|switched|released) from \w+ to (\w+)")
#: Runs stepped together by the false-alarm checks: each holds a MuJoCo model and data of
#: its own (megabytes), so hundreds of seeds x cases run in batches of this many.
LOCKSTEP_BATCH = 400


def false_alarms(names: Sequence[str], seeds: Sequence[int], *, duration: float | None = None,
                 threads: int = 1) -> list[dict[str, Any]]:
    """Every supervisor event (and every failed run) of `names` x their controllers x `seeds`,
    with realistic sensors: an empty list is no false alarm."""
    runs = [({"scenario": name}, scenario, duration) for name in names
            if not (scenario := load_scenario(name)).faults]
    return _events(runs, seeds, threads)


def sweep_false_alarms(sweep: str, smallest: Sequence[Mapping[str, Any]], seeds: Sequence[int], *,
                       duration: Callable[[Case], float | None] | None = None, threads: int = 1) -> list[dict[str, Any]]:
    """Every supervisor event (and every failed run) of grid sweep `sweep`'s cases at and above
    its answer, x the sweep's controllers x `seeds`, with realistic sensors: an empty list is
    no false alarm. `smallest` holds one row per combination of the other axes (their keys
    and values, as :func:`hurex_mj.analysis.sweep_report.answer` gives them) with its
    ``smallest`` value of the [answer] axis; `duration(case)` shortens a run (None: its own)."""
    spec = load_sweep(sweep)
    axis = spec.answer.axis
    runs = []
    for case in build_cases(spec):
        for row in smallest:
            others = {k: v for k, v in row.items() if k != "smallest"}
            if (row["smallest"] is not None and all(case.values[k] == v for k, v in others.items())
                    and case.values[axis] >= row["smallest"] * (1.0 - 1e-9)):
                runs.append(({"scenario": spec.name, "case": case.case_id, **case.values}, case.scenario,
                             duration(case) if duration is not None else None))
    return _events(runs, seeds, threads)


def _events(runs: Sequence[tuple[dict[str, Any], Scenario, float | None]], seeds: Sequence[int],
            threads: int) -> list[dict[str, Any]]:
    """The events of (label, scenario, duration) runs x their controllers x `seeds`, realistic
    sensors, in lockstep batches of :data:`LOCKSTEP_BATCH` runs."""
    todo = []
    for label, scenario, duration in runs:
        for seed in seeds:
            noisy = dataclasses.replace(scenario, sensors=SensorSpec.realistic(),
                                        run=dataclasses.replace(scenario.run, seed=int(seed)))
            todo += [({**label, "controller": c, "seed": int(seed)}, noisy, c, duration) for c in scenario.run.controllers]
    found = []
    for first in range(0, len(todo), LOCKSTEP_BATCH):
        batch = todo[first:first + LOCKSTEP_BATCH]
        setups = [build(noisy, controller, duration=duration) for _, noisy, controller, duration in batch]
        specs = [LoopSpec.of(s)
                 for s in setups]
        for (label, *_), result in zip(batch, run_lockstep(specs, threads=threads, errors="return")):
            if isinstance(result, Exception):
                found.append({**label, "error": str(result)})
                continue
            found += [{**label, **event} for event in result.events]
    return found


def fault_figures(log: Any, scenario: Scenario) -> dict[str, Any]:
    """The fault-set figures of one run of `scenario` (times in s and ms, angles in deg,
    pressures in bar gauge), all measured from its log; the verdicts against the targets
    are :mod:`hurex_mj.analysis.fault_table`'s.

    Detection is the first supervisor event at or after the fault starts (events before
    it are counted apart: false alarms). The safe state is the one the detecting event
    names; it counts as applied at the first logged tick from the detection on whose
    duties are that state's (:func:`safe_state_duties`), so the ticks in between are
    measured, not assumed.
    """
    faults = sorted(scenario.faults, key=lambda f: f.start)
    fault = faults[0] if faults else None
    start = fault.start if fault is not None else math.nan
    events = list(log.events)
    after_start = [e for e in events if fault is not None and e["time_s"] >= start - TIME_EPS_S]
    first = after_start[0] if after_start else None
    s = scenario.safety
    knee = np.degrees(log.knee)
    after = log.time >= start - TIME_EPS_S
    state = safe_state_named(first["reaction"]) if first is not None else ""
    ticks = math.nan
    if first is not None:
        row = int(np.searchsorted(log.time, first["time_s"] - TIME_EPS_S))
        applied = [k for k in range(row, len(log.time) - 1)
                   if safe_state_duties(state, log.duties[k], log.pressures_bar[k], s)]
        ticks = float(applied[0] - row) if applied else math.nan
    low, high = math.degrees(s.knee_min - s.knee_margin), math.degrees(s.knee_max + s.knee_margin)
    return {
        "fault": fault.kind if fault is not None else "",
        "fault_where": fault.where if fault is not None else "",
        "fault_description": "; ".join(describe(f) for f in faults),
        "fault_start_s": start,
        "fault_reached": bool(fault is not None and log.time[-1] >= start - TIME_EPS_S),
        "detected": first is not None,
        "events_before_fault": len(events) - len(after_start),
        "cause": first["cause"] if first is not None else "",
        "reaction": first["reaction"] if first is not None else "",
        "safe_state": state,
        "escalations": [f"{change.group(1)} at +{(e['time_s'] - first['time_s']) * 1e3:.0f} ms"
                        for e in after_start[1:] if (change := _STATE_CHANGE.match(e["reaction"]))]
                       if first is not None else [],
        "detection_ms": (first["time_s"] - start) * 1e3 if first is not None else math.nan,
        "safe_state_ticks_after_detection": ticks,
        "peak_pressure_bar": float(np.max(log.pressures_bar)),
        "pressure_ceiling_bar": float(s.pressure_ceiling),
        "knee_min_deg": float(knee.min()), "knee_max_deg": float(knee.max()),
        "soft_min_deg": math.degrees(s.knee_min), "soft_max_deg": math.degrees(s.knee_max),
        "margin_deg": math.degrees(s.knee_margin),
        "within_limits": bool(low <= knee.min() and knee.max() <= high),
        "peak_velocity_after_deg_s": (float(np.max(np.abs(np.degrees(log.knee_velocity[after]))))
                                      if after.any() else math.nan),
    }


def safe_state_named(reaction: str) -> str:
    """The safe state an event's reaction names ("safe state hold (...)" -> "hold"; "" if none)."""
    found = _SAFE_STATE_TEXT.search(reaction)
    return found.group(1) if found else ""


def safe_state_duties(state: str, duties: Sequence[float], pressures_bar: Sequence[float],
                      safety: SafetySettings) -> bool:
    """Whether one tick's logged duties are those of safe state `state`, as the safe states
    are specified (the supervisor's table), written here independently of its code:
    hold = both valves closed; vent = both exhaust at `vent_duty`; descent = each venting
    or closed, both alike; brace = one PMA exhausting fully, its antagonist filling fully;
    brake = the same as brace (against the motion), or both closed (a slow trip, or the hand-over to hold).
    A PMA at the pressure ceiling (within :data:`CEILING_BAND_BAR`) may instead exhaust
    fully in any state: the ceiling guard overrides the safe state, toward safety."""
    vent = -safety.vent_duty
    wanted = {"hold": [(0.0, 0.0)], "vent": [(vent, vent)], "descent": [(0.0, 0.0), (vent, vent)],
              "brace": [(-1.0, 1.0), (1.0, -1.0)], "brake": [(-1.0, 1.0), (1.0, -1.0), (0.0, 0.0)]}.get(state, [])
    at_ceiling = [float(p) >= safety.pressure_ceiling - CEILING_BAND_BAR for p in pressures_bar]
    return any(all(math.isclose(float(u), w, abs_tol=DUTY_TOL) or (at_ceiling[k] and float(u) == -1.0)
                   for k, (u, w) in enumerate(zip(duties, pair))) for pair in wanted)


__all__ = ["false_alarms", "sweep_false_alarms", "fault_figures", "safe_state_named", "safe_state_duties", "TIME_EPS_S", "CEILING_BAND_BAR"]
