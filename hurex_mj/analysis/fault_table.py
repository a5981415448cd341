"""REPORT.md's fault-set section: one row per fault scenario x controller, each target met or not, from the runs.

The figures of a row are the run record's ``fault`` entry
(:func:`hurex_mj.experiments.fault_checks.fault_figures`, measured from the run's log) and
its events; whether its results were written is checked here on the files themselves.
The fault set's targets are declared here, once; what each fault kind can meet is the
kind's own (``detection`` and ``detection_reason`` of :mod:`hurex_mj.plant.faults`):

| target | met when |
|---|---|
| detection | a sensor fault (``where = "sensors"`` in :mod:`hurex_mj.plant.faults`) is detected within :data:`DETECTION_TARGET_MS` of its start; other faults have no detection target |
| safe state | applied within :data:`SAFE_STATE_TARGET_TICKS` controller ticks of the detection |
| pressure | the peak true PMA pressure of the run is at most the ``[safety]`` ceiling |
| knee range | the true knee stays within the soft limits plus the margin |
| nothing lost | the run completed and its log, metrics and figures are on disk and readable |
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

from hurex_mj.analysis.records import controller_label as label
from hurex_mj.plant.faults import FAULT_CLASSES, kinds_where
from hurex_mj.sim.runlog import RunLog
from hurex_mj.sim.supervisor import LEAK, SafetySettings

#: Issue #12: a sensor fault that can be detected at all is detected within this, ms.
DETECTION_TARGET_MS = 50.0
#: Issue #12: the safe state acts within this many control ticks of the detection.
SAFE_STATE_TARGET_TICKS = 2

_SAFETY = SafetySettings()
#: The encoder checks' leaky sums: time constant in ticks, and the tolerance, deg.
_LEAK_TICKS = 1.0 / (1.0 - LEAK)
_ENCODER_TOLERANCE_DEG = math.degrees(_SAFETY.frozen_tolerance)

def _leaky_ticks(per_tick_deg: float) -> float:
    """Ticks until a leaky sum (factor LEAK) of `per_tick_deg` a tick passes the encoder tolerance (inf: never)."""
    fill = _ENCODER_TOLERANCE_DEG * (1.0 - LEAK) / per_tick_deg
    return math.inf if fill >= 1.0 else math.ceil(math.log(1.0 - fill) / math.log(LEAK))


#: The supervisor's figures a kind's ``detection_reason`` may name as ``{name}`` fields.
REASON_FIGURES: dict[str, float] = {
    "tolerance_deg": _ENCODER_TOLERANCE_DEG, "leak_ticks": _LEAK_TICKS,
    "drift_ticks_at_2_deg_s": _leaky_ticks(2.0 * 0.01),
    "slowest_drift_deg_s": _ENCODER_TOLERANCE_DEG / (0.01 * _LEAK_TICKS),
    "hip_tolerance_deg": math.degrees(_SAFETY.hip_tolerance),
    "hip_frozen_tolerance_deg": math.degrees(_SAFETY.hip_frozen_tolerance),
    "hip_drift_ms_at_2_deg_s": 1e3 * math.degrees(_SAFETY.hip_tolerance) / 2.0,
}


def _reasons(detection: str, where: str | None = None) -> dict[str, str]:
    """Kind -> its ``detection_reason`` with the supervisor's figures, for the registered kinds
    of that `detection` (and acting in `where`, if given)."""
    return {kind: cls.detection_reason.format(**REASON_FIGURES) for kind, cls in FAULT_CLASSES.items()
            if cls.detection == detection and where in (None, cls.where)}


def slow_sensor_faults() -> dict[str, str]:
    """Sensor faults that are detected, but not within the target, and why (physics, not tuning):
    the kinds of ``detection = "late"``."""
    return _reasons("late", "sensors")


def undetectable_faults() -> dict[str, str]:
    """Faults no sensor can tell from a healthy device, and why: the kinds of ``detection = "never"``."""
    return _reasons("never")


def sensor_fault_kinds() -> tuple[str, ...]:
    """The fault kinds that act in the sensor path (:mod:`hurex_mj.plant.faults`)."""
    return kinds_where("sensors")


def detectable_within_target() -> tuple[str, ...]:
    """The sensor faults that must be detected within :data:`DETECTION_TARGET_MS`: every
    sensor fault but those whose kind declares it slow or undetectable, with their reasons."""
    return tuple(k for k in sensor_fault_kinds() if FAULT_CLASSES[k].detection == "detected")


def verdicts(figures: Mapping[str, Any]) -> dict[str, bool | None]:
    """Each target of the module's table for one run's fault figures (None: no target applies)."""
    detected = bool(figures["detected"])
    sensor = figures["fault"] in sensor_fault_kinds() and figures.get("fault_reached", True)
    detection = _finite(figures.get("detection_ms"))
    ticks = _finite(figures.get("safe_state_ticks_after_detection"))
    return {
        "detection": (detected and figures["events_before_fault"] == 0 and detection is not None
                      and detection <= DETECTION_TARGET_MS) if sensor else None,
        "safe_state": (ticks is not None and ticks <= SAFE_STATE_TARGET_TICKS) if detected else None,
        "pressure": float(figures["peak_pressure_bar"]) <= float(figures["pressure_ceiling_bar"]),
        "knee": bool(figures["within_limits"]),
    }


def check_written(out_dir: Path | str, record: Mapping[str, Any]) -> str:
    """What of a run's results is missing or unreadable ("" when all is there): every file
    its record lists, a log with one row per tick plus the final state and the record's
    events, and the run's own metrics.json naming the run."""
    folder = Path(out_dir) / str(record.get("folder", ""))
    files = dict(record.get("files") or {})
    missing = [name for name in files.values() if not (folder / name).is_file() or (folder / name).stat().st_size == 0]
    if missing or not files:
        return "missing: " + (", ".join(missing) or "the file list")
    try:
        log = RunLog.load_npz(folder / files["log_npz"])
        own = json.loads((folder / files["metrics"]).read_text(encoding="utf-8"))
    except (OSError, ValueError, KeyError) as exc:
        return f"unreadable: {type(exc).__name__}: {exc}"
    if len(log.time) != int(record["ticks"]) + 1:
        return f"log has {len(log.time)} rows for {record['ticks']} ticks"
    if [(e["time_s"], e["cause"]) for e in log.events] != [(e["time_s"], e["cause"]) for e in record.get("events", [])]:
        return "the log's events differ from the record's"
    if (own.get("scenario"), own.get("controller")) != (record["scenario"], record["controller"]):
        return "the run's metrics.json names another run"
    return ""


def fault_section(out_dir: Path | str, names: Sequence[str], controllers: Sequence[str],
                  records: Sequence[Mapping[str, Any]], failures: Sequence[Mapping[str, Any]]) -> list[str]:
    """The REPORT.md section of the fault scenarios `names` x `controllers`: the table, the
    targets met, the faults not detected and the sensor faults detected late, with why."""
    by = {(r["scenario"], r["controller"]): r for r in records if "fault" in r}
    failed = {(f["scenario"], f["controller"]): f for f in failures}
    rows, tally = [], {k: [0, 0] for k in ("detection", "safe_state", "pressure", "knee", "kept")}
    late, undetected, early, over = [], {}, [], []
    for name in names:
        for c in controllers:
            record = by.get((name, c))
            if record is None:
                why = failed.get((name, c))
                lost = f"run failed: {why['type']}: {why['message']}" if why else "not run"
                rows.append(f"| `{name}` | {label(c)} | " + " | ".join(["-"] * 9) + f" | **{_cell(lost)}** |")
                tally["kept"][1] += 1
                continue
            f, v = record["fault"], verdicts(record["fault"])
            lost = check_written(out_dir, record)
            for key, ok in (*v.items(), ("kept", not lost)):
                if ok is not None:
                    tally[key][0] += int(ok)
                    tally[key][1] += 1
            if v["detection"] is False and f["detected"]:
                late.append((name, c, f))
            if not f["detected"] and f.get("fault_reached", True):
                undetected.setdefault(f["fault"], []).append(f"`{name}` / {label(c)}")
            if v["pressure"] is False:
                over.append((name, c, f))
            if f["events_before_fault"]:
                early.append(f"`{name}` / {label(c)}: {f['events_before_fault']}")
            rows.append(_row(name, c, record, f, v, lost))
    header = ("| scenario | controller | fault (kind, start) | detected by | fault to detection (ms) | detection "
              f"to safe state (ticks, target <= {SAFE_STATE_TARGET_TICKS}) | safe state | peak PMA pressure / "
              "ceiling (bar gauge) | knee range / soft limits + margin (deg) | peak knee speed after the fault "
              "(deg/s) | lost |")
    table = "\n".join([header, "|" + "---|" * 11, *rows])
    summary = ", ".join(f"{name} {tally[key][0]}/{tally[key][1]}" for key, name in (
        ("detection", f"sensor faults detected within {DETECTION_TARGET_MS:g} ms"),
        ("safe_state", f"safe state within {SAFE_STATE_TARGET_TICKS} ticks of detection"),
        ("pressure", "peak pressure within the ceiling"), ("knee", "knee within the soft limits plus margin"),
        ("kept", "nothing lost")))
    return ["## Fault set: detection, safe state, limits",
            "Each scenario of `scenarios/faults/` injects one fault (a `[[faults]]` entry of the scenario schema) into "
            "the paper's sine or the 16 s gait with a patient, the safety supervisor on. Every figure is measured "
            "from the run: detection is the first supervisor event from the fault's start; the safe state is the "
            "one that event latched, counted as applied at the first tick whose logged duties are that state's; "
            "pressures and the knee are the twin's true ones over the whole run; *lost* checks the run's files "
            "on disk. Each target cell says met or NOT MET (targets: `hurex_mj/analysis/fault_table.py`); sensor "
            f"faults have a detection target of {DETECTION_TARGET_MS:g} ms, the others none.",
            table, f"**Targets met (runs):** {summary}.",
            _undetected(undetected), _late(late), _over_ceiling(over), _early(early)]


def _row(name: str, controller: str, record: Mapping[str, Any], f: Mapping[str, Any], v: Mapping[str, Any],
         lost: str) -> str:
    detection = "-" if not f["detected"] else f"{f['detection_ms']:.0f}"
    if v["detection"] is not None:
        detection += f": {_met(v['detection'])}" if f["detected"] else ": **NOT MET** (not detected)"
    elif f["detected"]:
        detection += " (no target)"
    ticks = _finite(f.get("safe_state_ticks_after_detection"))
    safe = ("-" if not f["detected"] else (f"{ticks:.0f}: {_met(v['safe_state'])}" if ticks is not None
                                           else "never applied: **NOT MET**"))
    knee = (f"{f['knee_min_deg']:.1f} .. {f['knee_max_deg']:.1f} / {f['soft_min_deg'] - f['margin_deg']:.1f} .. "
            f"{f['soft_max_deg'] + f['margin_deg']:.1f}: {_met(v['knee'])}")
    over = float(f["peak_pressure_bar"]) - float(f["pressure_ceiling_bar"])
    pressure = (f"{f['peak_pressure_bar']:.4f} / {f['pressure_ceiling_bar']:.2f}: {_met(v['pressure'])}"
                + (f" (+{1e3 * over:.2g} mbar)" if over > 0.0 else ""))
    cause = (f"`{f['cause']}`" if f["detected"] else
             "not detected" if f.get("fault_reached", True) else "the run ended before the fault")
    if f["events_before_fault"]:
        cause += f" ({f['events_before_fault']} event(s) before the fault)"
    return (f"| `{name}` | {label(controller)} | `{f['fault']}` at {f['fault_start_s']:g} s | {cause} | {detection} | "
            f"{safe} | {_safe_state(f)} | {pressure} | {knee} | {_number(f['peak_velocity_after_deg_s'], 1)} | "
            f"{'**' + _cell(lost) + '**' if lost else 'nothing'} |")


def _safe_state(f: Mapping[str, Any]) -> str:
    """The safe state latched on detection, and each it changed to after (hold, then brace at +20 ms, then
    hold at +480 ms: an escalation, a switch, a release)."""
    escalations = f.get("escalations") or []
    return ", then ".join([f["safe_state"] or "-", *escalations])


def _undetected(found: Mapping[str, Sequence[str]]) -> str:
    if not found:
        return "Every fault of the set was detected."
    lines = ["**Not detected:**"]
    for kind, runs in found.items():
        reason = undetectable_faults().get(kind, "**no reason declared: a fault the supervisor should have seen**")
        lines.append(f"- `{kind}` ({', '.join(runs)}): {reason}.")
    return "\n".join(lines)


def _late(found: Sequence[tuple[str, str, Mapping[str, Any]]]) -> str:
    if not found:
        return f"Every detected sensor fault was detected within {DETECTION_TARGET_MS:g} ms."
    lines = [f"**Sensor faults detected later than {DETECTION_TARGET_MS:g} ms:**"]
    for kind in dict.fromkeys(f["fault"] for _, _, f in found):
        runs = ", ".join(f"`{n}` / {label(c)} {f['detection_ms']:.0f} ms" for n, c, f in found if f["fault"] == kind)
        reason = slow_sensor_faults().get(kind, "**declared detectable within the target: a regression**")
        lines.append(f"- `{kind}` ({runs}): {reason}.")
    return "\n".join(lines)


def _over_ceiling(found: Sequence[tuple[str, str, Mapping[str, Any]]]) -> str:
    """The runs whose true pressure passed the ceiling, by how much and in which safe state."""
    if not found:
        return "No run's PMA pressure passed its ceiling."
    worst = max(float(f["peak_pressure_bar"]) - float(f["pressure_ceiling_bar"]) for _, _, f in found)
    states = ", ".join(dict.fromkeys(f["safe_state"] or "no safe state" for _, _, f in found))
    runs = ", ".join(f"`{n}` / {label(c)}" for n, c, _ in found)
    return (f"**PMA pressure above the ceiling** in {len(found)} run(s), by up to {1e3 * worst:.2g} mbar, in safe "
            f"state {states}: {runs}.")


def _early(found: Sequence[str]) -> str:
    return ("" if not found else "**Events before the fault started (false alarms):** " + "; ".join(found) + ".")


def _met(ok: bool | None) -> str:
    return "n/a" if ok is None else ("met" if ok else "**NOT MET**")


def _finite(value: Any) -> float | None:
    return None if value is None or not math.isfinite(float(value)) else float(value)


def _number(value: Any, digits: int) -> str:
    number = _finite(value)
    return "-" if number is None else f"{number:.{digits}f}"


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


__all__ = ["DETECTION_TARGET_MS", "SAFE_STATE_TARGET_TICKS", "REASON_FIGURES", "slow_sensor_faults",
           "undetectable_faults", "sensor_fault_kinds", "detectable_within_target", "verdicts", "check_written",
           "fault_section"]
