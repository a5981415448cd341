"""The tables and sentences of REPORT.md, rendered from run records (no files, no figures)."""

from __future__ import annotations

import math
from typing import Any, Sequence

from hurex_mj.analysis.records import controller_label as label
from hurex_mj.analysis.records import index_runs

#: (with spasticity, without): the report gives the RMSE ratio of the pair per controller.
SPASTICITY_PAIR = ("gait_spastic", "gait_patient")


def format_value(value: Any, digits: int = 4, scale: float = 1.0) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if isinstance(value, int) and scale == 1.0:
        return str(value)
    return f"{scale * value:.{digits}f}"


def format_percent(fraction: Any) -> str:
    """0.643 -> '64 %' (under 1 % but not 0: '<1 %')."""
    if fraction is None or not math.isfinite(float(fraction)):
        return "-"
    value = 100.0 * float(fraction)
    return "<1 %" if 0.0 < value < 0.5 else f"{value:.0f} %"


#: Columns of the side-by-side tables: (record key, header, digits[, scale]); fractions
#: are shown in % (scale 100).
TRACKING_COLUMNS = (("rmse_deg", "RMSE (deg)", 4), ("rmse_second_half_deg", "RMSE 2nd half (deg)", 5),
                    ("max_abs_error_deg", "max error (deg)", 4),
                    ("phase_lag_s", "phase lag (s)", 4))
EFFORT_COLUMNS = (("air_used_g", "air (g)", 3), ("air_used_nl", "air (NL)", 2), ("valve_reversals", "valve reversals", 0),
                  ("peak_pressure_bar", "peak pressure (bar)", 2), ("tick_mean_us", "tick mean (us)", 1),
                  ("tick_median_us", "tick median (us)", 1))
LIMIT_COLUMNS = (("duty_saturation_fraction", "valve saturated (%)", 1, 100.0),
                 ("pressure_at_supply_fraction", "at supply (%)", 1, 100.0),
                 ("pressure_at_atmosphere_fraction", "at 0 bar (%)", 1, 100.0),
                 ("min_pressure_bar", "min pressure (bar)", 2), ("peak_pressure_bar", "peak pressure (bar)", 2),
                 ("peak_cable_force_n", "peak cable force (N)", 0))
EXTENDED_COLUMNS = (("rmse_deg", "RMSE (deg)", 3), ("max_abs_error_deg", "max error (deg)", 3),
                    ("air_used_g", "air (g)", 2), ("duty_saturation_fraction", "valve saturated (%)", 1, 100.0),
                    ("peak_pressure_bar", "peak pressure (bar)", 2))
EXTENDED_EFFORT_COLUMNS = tuple(c for c in EFFORT_COLUMNS if c[0] not in ("air_used_g", "peak_pressure_bar"))
#: A scenario whose valves are saturated more than this fraction of the ticks gets a
#: statement in the report saying so and naming the limit.
SATURATION_STATEMENT = 0.05
#: Fraction of ticks at the supply above which the supply (not the valve area) is named as the limit.
SUPPLY_LIMITED = 0.01


def side_by_side(records: Sequence[dict[str, Any]], scenarios: Sequence[str], controllers: Sequence[str],
                 columns: Sequence[tuple]) -> str:
    """Markdown table: one row per scenario, each column once per controller."""
    by = index_runs(records)
    header = ["scenario"] + [f"{column[1]} {label(c)}" for column in columns for c in controllers]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for s in scenarios:
        cells = [f"`{s}`"]
        for key, _, digits, *scale in columns:
            cells += [format_value(by.get((s, c), {}).get(key), digits, *scale) for c in controllers]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def saturation_statement(scenario: str, records: dict[str, dict[str, Any]], controllers: Sequence[str],
                         always: bool = False) -> str | None:
    """One sentence on where `scenario`'s pneumatics saturate, from its records by controller.

    When a controller's valves are saturated more than :data:`SATURATION_STATEMENT` of the
    ticks, it says by how much and names the limit: the supply pressure when a PMA sits at
    the supply (more than :data:`SUPPLY_LIMITED` of the ticks), else the valve area; and an
    exhausted PMA (at 0 bar more than 5 % of the ticks). Otherwise None, or with `always`
    a sentence saying the pneumatics follow.
    """
    runs = [(c, records[c]) for c in controllers if c in records]
    if not runs:
        return None
    shares = " / ".join(f"{format_percent(r.get('duty_saturation_fraction'))} ({label(c)})" for c, r in runs)
    worst = max(float(r.get("duty_saturation_fraction") or 0.0) for _, r in runs)
    if worst <= SATURATION_STATEMENT:
        if not always:
            return None
        return (f"`{scenario}`: the valves are saturated only {shares} of the ticks: the pneumatics follow this "
                f"reference (peak pressure {max(float(r['peak_pressure_bar']) for _, r in runs):.1f} bar).")
    peak = max(float(r["peak_pressure_bar"]) for _, r in runs)
    supply = next((r.get("supply_pressure_bar") for _, r in runs if r.get("supply_pressure_bar") is not None), None)
    area = next((r.get("valve_area_max_m2") for _, r in runs if r.get("valve_area_max_m2") is not None), None)
    area_text = f"A_max = {area:.3g} m^2" if area is not None else "A_max"
    at_supply = max(float(r.get("pressure_at_supply_fraction") or 0.0) for _, r in runs)
    at_zero = max(float(r.get("pressure_at_atmosphere_fraction") or 0.0) for _, r in runs)
    text = f"`{scenario}`: the valves are saturated {shares} of the ticks; "
    if supply is None:
        text += f"peak pressure {peak:.1f} bar (supply pressure unknown)"
    elif at_supply > SUPPLY_LIMITED:
        text += (f"a PMA sits at the {supply:g} bar supply up to {format_percent(at_supply)} of the ticks (peak {peak:.1f} bar): "
                 f"the limit is the supply pressure")
    else:
        far = "far " if peak < 0.75 * supply else ""
        text += (f"peak pressure {peak:.1f} bar, {far}below the {supply:g} bar supply: the limit is the valve area "
                 f"{area_text} (the flow a fully open valve passes), not the supply")
    if at_zero > SATURATION_STATEMENT:
        text += (f"; a PMA is exhausted to 0 bar up to {format_percent(at_zero)} of the ticks (there, exhausting can go "
                 "no further)")
    return text + "."


def spasticity_line(records: Sequence[dict[str, Any]], controllers: Sequence[str]) -> str | None:
    """The "spasticity effect on RMSE" line: gait_spastic's RMSE over gait_patient's, per controller."""
    spastic, patient = SPASTICITY_PAIR
    by = index_runs(records)
    parts = []
    for c in controllers:
        a, b = by.get((spastic, c), {}).get("rmse_deg"), by.get((patient, c), {}).get("rmse_deg")
        if a is None or b is None:
            continue
        ratio = f"{a / b:.2f}x" if b > 0 else "-"
        parts.append(f"{label(c)} {a:.3f} / {b:.3f} deg = {ratio}")
    if not parts:
        return None
    return f"**Spasticity effect on RMSE** (`{spastic}` / `{patient}`): " + "; ".join(parts) + "."


def targets_table(results: Sequence[Any]) -> str:
    lines = ["| target | required | measured | result |", "|---|---|---|---|"]
    for r in results:
        verdict = "n/a" if r.passed is None else ("PASS" if r.passed else "FAIL")
        lines.append(f"| {r.target} | {r.required} | {r.measured} | {verdict} |")
    return "\n".join(lines)


def video_link(record: dict[str, Any]) -> str:
    folder, name = record["folder"], record["video_file"]
    fallback = f"; {record['video_fallback']}" if record.get("video_fallback") else ""
    return (f"[{name}]({folder}/{name}) ({record['video_frames']} frames at {record['video_fps']:g} fps, "
            f"{record['video_size']}, rendered at {format_value(record.get('video_render_fps'), 1)} frames/s{fallback})")


def videos_table(records: Sequence[dict[str, Any]]) -> str:
    """One row per run with a video: link, frames, size, rendering speed."""
    lines = ["| scenario | controller | video | frames | fps | size | rendering (frames/s) | render + encode (s) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in records:
        if "video_file" not in r:
            continue
        folder, name = r["folder"], r["video_file"]
        seconds = (r.get("video_render_s") or 0.0) + (r.get("video_encode_s") or 0.0)
        lines.append(f"| `{r['scenario']}` | {label(r['controller'])} | [{folder}/{name}]({folder}/{name}) | "
                     f"{r['video_frames']} | {r['video_fps']:g} | {r['video_size']} | {format_value(r.get('video_render_fps'), 1)} "
                     f"| {seconds:.1f} |")
    return "\n".join(lines)


