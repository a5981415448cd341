"""The safe-state study: the fault set with each safe state forced, and false alarms injected on a healthy plant.

:func:`fault_set` runs the fault set (``scenarios/faults``, or any names) with one
controller, the supervisor's safe state left to its per-cause choice (``"auto"``) or
forced to one of :data:`~hurex_mj.sim.supervisor.SAFE_STATES`, and returns
:func:`~hurex_mj.experiments.fault_checks.fault_figures` for each run.
:func:`study` does it for every safe state (``docs/faults.md``'s table, :func:`study_markdown`).
:func:`false_alarm` runs fault-free scenarios with a trip forced at a time
(:meth:`hurex_mj.sim.supervisor.Supervisor.force`), to show what a false alarm does to a
healthy knee. :func:`table` formats either as the fixed-width rows of ``docs/faults.md``.
:func:`brake_study` runs the fault set's runaway at several drives, so that the knee reaches
the soft limit at several speeds, under hold and under brake (:func:`brake_markdown`): where
holding alone keeps the knee within the margin, and where only braking does.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

import numpy as np

from hurex_mj.experiments.fault_checks import fault_figures
from hurex_mj.experiments.sets import set_scenarios
from hurex_mj.sim.build import build
from hurex_mj.sim.lockstep import LoopSpec, run_lockstep
from hurex_mj.sim.scenario import Scenario, load_scenario
from hurex_mj.sim.supervisor import SAFE_STATES


def _runs(scenarios: Sequence[Scenario], controller: str, threads: int, forced: tuple | None = None) -> list:
    specs = []
    for scenario in scenarios:
        setup = build(scenario, controller)
        if setup.supervisor is None:
            raise ValueError(f"scenario {scenario.name!r} runs without the supervisor ([safety] enabled = false)")
        if forced is not None:
            setup.supervisor.force(*forced)
        specs.append(LoopSpec.of(setup))
    return run_lockstep(specs, threads=threads, errors="return")


def _with_safe_state(scenario: Scenario, safe_state: str) -> Scenario:
    return dataclasses.replace(scenario, safety=dataclasses.replace(scenario.safety, safe_state=safe_state))


def fault_set(names: Sequence[str] | None = None, controller: str = "ff_pid", safe_state: str = "auto",
              threads: int = 1) -> list[dict[str, Any]]:
    """The fault-set figures of `names` (default: the whole fault set) with `safe_state`;
    a run that failed gives a row with its ``error``."""
    scenarios = [_with_safe_state(load_scenario(n), safe_state) for n in (names or set_scenarios("faults"))]
    rows = []
    for scenario, log in zip(scenarios, _runs(scenarios, controller, threads)):
        if isinstance(log, Exception):
            rows.append({"scenario": scenario.name, "error": str(log)})
        else:
            rows.append({"scenario": scenario.name, **fault_figures(log, scenario), "events": list(log.events)})
    return rows


def false_alarm(names: Sequence[str], at_s: float, cause: str, pma: int = 0, controller: str = "ff_pid",
                safe_state: str = "auto", threads: int = 1) -> list[dict[str, Any]]:
    """Fault-free scenarios `names` with a `cause` trip on PMA `pma` forced at `at_s` s (the
    safe state per cause, or `safe_state` for every cause): the figures from the trip on
    (knee range and peak speed after it, the knee at the trip, the peak pressure after it)."""
    scenarios = [_with_safe_state(load_scenario(n), safe_state) for n in names]
    rows = []
    for scenario, log in zip(scenarios, _runs(scenarios, controller, threads, (at_s, cause, pma))):
        if isinstance(log, Exception):
            rows.append({"scenario": scenario.name, "error": str(log)})
            continue
        figures = {**fault_figures(log, scenario), "events": list(log.events)}
        after = log.time >= at_s - 1e-9
        knee = np.degrees(log.knee[after])
        figures.update(fault_start_s=at_s, fault=f"forced {cause}", knee_min_deg=float(knee.min()),
                       knee_max_deg=float(knee.max()), knee_at_trip_deg=float(knee[0]),
                       peak_velocity_after_deg_s=float(np.max(np.abs(np.degrees(log.knee_velocity[after])))),
                       peak_pressure_bar=float(np.max(log.pressures_bar[after])),
                       detection_ms=(log.events[0]["time_s"] - at_s) * 1e3 if log.events else math.nan)
        rows.append({"scenario": scenario.name, **figures})
    return rows


def study(names: Sequence[str] | None = None, controller: str = "ff_pid", threads: int = 1) -> dict[str, list]:
    """The fault set with each safe state forced and with the per-cause choice ("auto")."""
    return {state: fault_set(names, controller, state, threads) for state in SAFE_STATES + ("auto",)}


def _cell(r: dict[str, Any]) -> str:
    if "error" in r:
        return "error"
    out = "" if r["within_limits"] else " OUT"
    return (f"{r['knee_min_deg']:.0f}..{r['knee_max_deg']:.0f} deg, {r['peak_velocity_after_deg_s']:.0f} deg/s, "
            f"{r['peak_pressure_bar']:.1f} bar{out}")


def study_markdown(results: dict[str, list]) -> str:
    """The study as the markdown table of ``docs/faults.md``: one row per scenario, one
    column per safe state (knee range, peak knee speed after the fault, peak pressure;
    OUT = beyond the soft limits plus the margin)."""
    states = list(results)
    lines = ["| scenario | " + " | ".join("auto (chosen)" if s == "auto" else s for s in states) + " |",
             "|---|" + "---|" * len(states)]
    for k, first in enumerate(results[states[0]]):
        lines.append(f"| {first['scenario']} | " + " | ".join(_cell(results[s][k]) for s in states) + " |")
    return "\n".join(lines)


def brake_study(name: str = "sine_controller_slow_runaway", drives: Sequence[float] = (0.05, 0.1, 0.2, 0.3, 0.5),
                states: Sequence[str] = ("hold", "brake"), controller: str = "ff_pid", threads: int = 1,
                valve_area_m2: float | None = None, **safety: Any) -> list[dict[str, Any]]:
    """The runaway scenario `name` with its agonist's inlet at each of `drives` (a slower or a faster
    knee at the soft limit; a faster drive than these is caught earlier by the knee-speed
    limit, before the knee reaches a soft limit), under each of `states` (`safety`: other ``[safety]`` settings, e.g.
    ``brake_speed=0`` to brake at any speed; `valve_area_m2`: plant and model valves of that area).
    Per run: the fault figures, the true knee speed at the trip, and the knee where it settles."""
    base = load_scenario(name)
    if valve_area_m2 is not None:
        base = dataclasses.replace(base, plant=dataclasses.replace(base.plant, valve_area_max=valve_area_m2),
                                   nominal=dataclasses.replace(base.nominal, valve_area_max=valve_area_m2))
    scenarios = []
    for state in states:
        for drive in drives:
            faults = tuple(dataclasses.replace(f, drive=float(drive)) for f in base.faults)
            scenarios.append((state, float(drive), dataclasses.replace(
                base, faults=faults, safety=dataclasses.replace(base.safety, safe_state=state, **safety))))
    rows = []
    for (state, drive, scenario), log in zip(scenarios, _runs([s for _, _, s in scenarios], controller, threads)):
        row: dict[str, Any] = {"scenario": scenario.name, "state": state, "drive": drive}
        if isinstance(log, Exception):
            rows.append({**row, "error": str(log)})
            continue
        figures = fault_figures(log, scenario)
        trip = int(np.searchsorted(log.time, log.events[0]["time_s"] - 1e-9)) if log.events else len(log.time) - 1
        rows.append({**row, **figures, "trip_speed_deg_s": float(np.degrees(abs(log.knee_velocity[trip]))),
                     "settled_knee_deg": float(np.degrees(log.knee[-1]))})
    return rows


def brake_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """:func:`brake_study`'s rows as a markdown table: one row per drive, per state the first
    cause, the knee's peak and where it settles (OUT = beyond the soft limits plus the margin)."""
    states = list(dict.fromkeys(r["state"] for r in rows))
    drives = list(dict.fromkeys(r["drive"] for r in rows))
    by = {(r["state"], r["drive"]): r for r in rows}
    header = " | ".join(f"{s}: cause, peak / settled knee" for s in states)
    lines = [f"| drive | knee speed at the trip | {header} |", "|---|---|" + "---|" * len(states)]
    for drive in drives:
        first = by[(states[0], drive)]
        speed = "error" if "error" in first else f"{first['trip_speed_deg_s']:.1f} deg/s"
        cells = []
        for state in states:
            r = by[(state, drive)]
            cells.append("error" if "error" in r else (
                f"{r['cause'] or '-'}, {r['knee_max_deg']:.2f} / {r['settled_knee_deg']:.1f} deg"
                + ("" if r["within_limits"] else " OUT")))
        lines.append(f"| {drive:g} | {speed} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as fixed-width lines: detection, first cause and reaction, escalations,
    peak pressure, knee range, peak speed after the fault, within the limits."""
    lines = []
    for r in rows:
        if "error" in r:
            lines.append(f"{r['scenario']:34s} ERROR {r['error']}")
            continue
        later = [e["cause"] for e in r["events"][1:] if e["cause"] == "pressure_runaway"]
        lines.append(f"{r['scenario']:34s} det={r['detection_ms']:7.0f}ms {r['cause']:26s} {r['reaction'][:30]:30s} "
                     f"{'-> ' + later[0] if later else '':19s} p={r['peak_pressure_bar']:.2f} "
                     f"knee={r['knee_min_deg']:6.1f}..{r['knee_max_deg']:5.1f} v={r['peak_velocity_after_deg_s']:6.1f} "
                     f"ok={r['within_limits']} n={len(r['events'])}")
    return "\n".join(lines)


__all__ = ["fault_set", "false_alarm", "study", "study_markdown", "brake_study", "brake_markdown", "table"]
