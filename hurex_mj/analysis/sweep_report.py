"""SWEEP.md: a sweep's summary statistics per controller, its answer, its worst runs written out as runnable scenarios.

Per controller: runs done and failed, the median, 95th percentile and worst of
`rmse_deg` and `air_used_g`, the fraction of runs within the spec's `within_deg` (RMSE),
the highest PMA pressure and its margin to the supply and to the PMA's 6 bar rating. The
`worst` runs of each controller (largest RMSE, and every failed run up to the same
number) are written to ``worst/<controller>-worst-<k>.toml`` / ``<controller>-failed-<k>.toml``,
each the case's resolved scenario with that controller: ``hurex-mj run`` on the file
repeats the run. With an ``[answer]`` (grid designs): for each value of the other axes,
the smallest value of the answer's axis from which every larger value meets the
threshold, with the air use, the peak pressure and the supply margin there.

A partial sweep (``--limit``, or runs still to do) says so with its count of runs done of the
design's, and its answer holds only the combinations whose runs at every grid value of the
answer's axis are done: the others are counted as not decided, never reported as "no
value works".
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from hurex_mj.analysis.records import controller_label
from hurex_mj.core import toml_text
from hurex_mj.core.files import write_text
from hurex_mj.physics.params import TwinParams

#: The PMA's pressure rating, bar gauge: the highest supply a TwinParams allows (Festo DMSP-40).
PMA_RATING_BAR = TwinParams.__dataclass_fields__["supply_pressure_bar"].metadata["spec"].high


@dataclass(frozen=True)
class SpecSummary:
    """What the report needs of a sweep spec (plain values)."""

    name: str
    description: str
    base: str
    design: str
    keys: tuple[str, ...]
    controllers: tuple[str, ...]
    cases: int  # of the whole design (a --limit runs fewer)
    within_deg: float
    worst: int
    answer: dict[str, Any] | None
    text: str

    @classmethod
    def of(cls, spec: Any, cases: int) -> "SpecSummary":
        """The summary of `spec` (a SweepSpec) whose whole design has `cases` cases."""
        answer = spec.answer
        grid = {a.key: tuple(a.values) for a in spec.axes}
        return cls(spec.name, spec.description, str(spec.base), spec.design, tuple(spec.keys),
                   tuple(spec.controllers), cases, spec.within_deg, spec.worst,
                   None if answer is None else dict(axis=answer.axis, controller=answer.controller,
                                                    metric=answer.metric, at_most=answer.at_most,
                                                    values=grid.get(answer.axis, ()),
                                                    combinations=math.prod(len(v) for k, v in grid.items()
                                                                           if k != answer.axis)), spec.text)

    @property
    def runs(self) -> int:
        """Runs of the whole design: every case with every controller."""
        return self.cases * len(self.controllers)


def _values(rows: Sequence[dict[str, Any]], metric: str) -> np.ndarray:
    return np.array([float(r[metric]) for r in rows if r["status"] == "ok" and r.get(metric) is not None
                     and math.isfinite(float(r[metric]))])


def summary(rows: Sequence[dict[str, Any]], controller: str, within_deg: float) -> dict[str, Any]:
    """The statistics of one controller's runs (NaN where no run finished)."""
    mine = [r for r in rows if r["controller"] == controller]
    out: dict[str, Any] = {"controller": controller, "runs": len(mine),
                           "failed": sum(1 for r in mine if r["status"] != "ok")}
    for metric in ("rmse_deg", "air_used_g"):
        v = _values(mine, metric)
        out[f"{metric}_median"] = float(np.median(v)) if len(v) else math.nan
        out[f"{metric}_p95"] = float(np.percentile(v, 95)) if len(v) else math.nan
        out[f"{metric}_worst"] = float(np.max(v)) if len(v) else math.nan
    rmse = _values(mine, "rmse_deg")
    # a failed run is not within any bound: the fraction counts every run of the controller
    out["within_fraction"] = float(np.sum(rmse <= within_deg) / len(mine)) if mine else math.nan
    peak = _values(mine, "peak_pressure_bar")
    out["peak_pressure_bar"] = float(np.max(peak)) if len(peak) else math.nan
    margins = [float(r["supply_pressure_bar"]) - float(r["peak_pressure_bar"]) for r in mine
               if r["status"] == "ok" and r.get("supply_pressure_bar") is not None]
    out["supply_margin_bar"] = min(margins) if margins else math.nan
    return out


def answer(rows: Sequence[dict[str, Any]], keys: Sequence[str], spec: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Per combination of the other axes: the smallest value of spec["axis"] from which the
    controller's metric stays <= at_most for every larger value (None when none does).

    With spec["values"] (the axis's grid values), a combination without a run at each of them
    is left out: what its missing runs would give is not known."""
    axis, metric, limit = spec["axis"], spec["metric"], spec["at_most"]
    others = [k for k in keys if k != axis]
    mine = [r for r in rows if r["controller"] == spec["controller"]]
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in mine:
        groups.setdefault(tuple(r[k] for k in others), []).append(r)
    found = []
    needed = set(spec.get("values") or ())
    for combo, runs in sorted(groups.items(), key=lambda item: tuple((str(type(v)), v) for v in item[0])):
        if not needed <= {r[axis] for r in runs}:
            continue
        runs = sorted(runs, key=lambda r: r[axis])

        def meets(r: dict[str, Any]) -> bool:
            return r["status"] == "ok" and r.get(metric) is not None and float(r[metric]) <= limit
        smallest = None
        for k in range(len(runs)):
            if all(meets(r) for r in runs[k:]):
                smallest = runs[k]
                break
        row = {**dict(zip(others, combo)), "smallest": None if smallest is None else smallest[axis],
               "best": min((float(r[metric]) for r in runs if r["status"] == "ok" and r.get(metric) is not None),
                           default=math.nan)}
        if smallest is not None:
            row.update({metric: smallest[metric], "air_used_g": smallest.get("air_used_g"),
                        "peak_pressure_bar": smallest.get("peak_pressure_bar"),
                        "supply_margin_bar": float(smallest["supply_pressure_bar"]) - float(smallest["peak_pressure_bar"]),
                        "case": smallest["case"]})
        found.append(row)
    return found


def _fmt(value: Any) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def write_worst(out: Path, rows: Sequence[dict[str, Any]], controllers: Sequence[str], count: int,
                case_data: Mapping[str, Mapping[str, Any]], name: str) -> list[tuple[str, str, Path]]:
    """The worst runs of each controller as scenario files; returns (controller, case, path)."""
    written = []
    for controller in controllers:
        ok = sorted((r for r in rows if r["controller"] == controller and r["status"] == "ok"
                     and r.get("rmse_deg") is not None), key=lambda r: -float(r["rmse_deg"]))[:count]
        failed = [r for r in rows if r["controller"] == controller and r["status"] != "ok"][:count]
        for label, chosen in (("worst", ok), ("failed", failed)):
            for k, r in enumerate(chosen, start=1):
                data = dict(case_data[r["case"]])
                data["name"] = f"{name}-{r['case']}-{controller}"[:64]
                data["run"] = {**data.get("run", {}), "controllers": [controller]}
                what = (f"RMSE {float(r['rmse_deg']):.4g} deg" if label == "worst"
                        else f"failed: {r['error_type']}: {r['error']}")
                path = out / "worst" / f"{controller}-{label}-{k}.toml"
                header = (f"# Sweep {name}, {r['case']} with {controller}: {' '.join(what.split())[:300]}\n"
                          f"# Repeat it with: hurex-mj run worst/{path.name}")
                write_text(path, toml_text.dumps(data, header))
                written.append((controller, r["case"], path))
    return written


def _events_line(rows: Sequence[dict[str, Any]], controllers: Sequence[str]) -> str:
    """How many finished runs the safety supervisor acted in, per controller, and their first causes."""
    ok = [r for r in rows if r["status"] == "ok"]
    if not any(r.get("supervised") for r in ok):
        return "Safety supervisor: off (or not recorded) in every run."
    parts = []
    for c in controllers:
        tripped = [r for r in ok if r["controller"] == c and (r.get("event_count") or 0) > 0]
        causes = sorted({str(r.get("first_event_cause")) for r in tripped})
        parts.append(f"{controller_label(c)} {len(tripped)} of {sum(1 for r in ok if r['controller'] == c)}"
                     + (f" (first causes: {', '.join(f'`{x}`' for x in causes)})" if causes else ""))
    return "Safety supervisor events (runs in which it acted): " + "; ".join(parts) + "."


def summary_lines(rows: Sequence[dict[str, Any]], spec: SpecSummary, level: str = "##") -> list[str]:
    """The summary table per controller, the pressure margin and the answer, as Markdown
    lines under headings of `level` (also used by REPORT.md)."""
    lines = [f"{level} Summary per controller", "",
              f"RMSE in deg, air in g; 'within' = fraction of runs with RMSE <= {spec.within_deg:g} deg (a failed run "
              "counts as not within); pressures in bar gauge, the PMA rating is "
              f"{PMA_RATING_BAR:g} bar.", "",
              "| controller | runs | failed | RMSE median | RMSE p95 | RMSE worst | air median | air p95 | air worst "
              "| within | peak pressure | min supply margin |", "|---" * 12 + "|"]
    for c in spec.controllers:
        s = summary(rows, c, spec.within_deg)
        lines.append(f"| {controller_label(c)} | {s['runs']} | {s['failed']} | {_fmt(s['rmse_deg_median'])} | "
                     f"{_fmt(s['rmse_deg_p95'])} | {_fmt(s['rmse_deg_worst'])} | {_fmt(s['air_used_g_median'])} | "
                     f"{_fmt(s['air_used_g_p95'])} | {_fmt(s['air_used_g_worst'])} | "
                     f"{_fmt(100 * s['within_fraction'])} % | {_fmt(s['peak_pressure_bar'])} | "
                     f"{_fmt(s['supply_margin_bar'])} |")
    ok_peaks = [float(r["peak_pressure_bar"]) for r in rows if r["status"] == "ok" and r.get("peak_pressure_bar")
                is not None]
    if ok_peaks:
        lines += ["", f"Highest PMA pressure of the sweep: {max(ok_peaks):.3f} bar, {PMA_RATING_BAR - max(ok_peaks):.3f} "
                      f"bar below the {PMA_RATING_BAR:g} bar rating (a PMA fills from the supply, so it never exceeds "
                      "the supply pressure)."]
    lines += ["", _events_line(rows, spec.controllers)]
    if spec.answer is not None:
        a = spec.answer
        lines += ["", f"{level} Smallest `{a['axis']}` with {controller_label(a['controller'])} `{a['metric']}` <= "
                      f"{a['at_most']:g}", "", "From this value on, every larger one of the grid meets the threshold "
                      "('-': no value of the grid does).", ""]
        found = answer(rows, spec.keys, a)
        others = [k for k in spec.keys if k != a["axis"]]
        undecided = a.get("combinations", len(found)) - len(found)
        if undecided:
            lines += [f"Partial: {undecided} of {a['combinations']} combinations of the other axes are not decided "
                      f"(not every value of `{a['axis']}` has run for them); they are left out below.", ""]
        lines += ["| " + " | ".join(f"`{k}`" for k in others) + f" | smallest `{a['axis']}` | {a['metric']} there | "
                  "air there, g | peak pressure, bar | supply margin, bar | best of the grid |",
                  "|---" * (len(others) + 6) + "|"]
        for row in found:
            lines.append("| " + " | ".join(_fmt(row[k]) for k in others) + f" | {_fmt(row['smallest'])} | "
                         f"{_fmt(row.get(a['metric']))} | {_fmt(row.get('air_used_g'))} | "
                         f"{_fmt(row.get('peak_pressure_bar'))} | {_fmt(row.get('supply_margin_bar'))} | "
                         f"{_fmt(row['best'])} |")
    return lines


def write_report(out: Path, rows: Sequence[dict[str, Any]], *, spec: SpecSummary,
                 case_data: Mapping[str, Mapping[str, Any]], figures: Mapping[str, Path], command: str = "",
                 elapsed_s: float = 0.0) -> Path:
    """SWEEP.md (and worst/*.toml) in `out`; returns its path. The runs not in `rows` are
    counted as not run yet (a partial sweep says so)."""
    worst = write_worst(out, rows, spec.controllers, spec.worst, case_data, spec.name)
    done = len(rows)
    pending = spec.runs - done
    lines = [f"# Sweep `{spec.name}`" + (" (partial)" if pending else ""), "", spec.description, "",
             f"Base scenario `{Path(spec.base).name}`; {spec.design} design over "
             + ", ".join(f"`{k}`" for k in spec.keys) + f"; {spec.cases} cases x {len(spec.controllers)} controllers "
             f"= {spec.runs} runs: {done} done, {pending} not run yet"
             + (f". **Partial: {done} of {spec.runs} runs**; every figure below is of the runs done only (run the "
                "same command again, without --limit, to run the rest)" if pending else "") + ".",
             "", f"Written {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}"
             + (f" by `{command}`" if command else "") + f"; this invocation took {elapsed_s:.1f} s.", ""]
    lines += summary_lines(rows, spec, "##")
    lines += ["", "## Worst runs", "", "Each file is the case's scenario with that controller: `hurex-mj run "
              "worst/<file>` repeats the run.", "", "| controller | case | swept values | RMSE, deg | status | file |",
              "|---|---|---|---|---|---|"]
    by_case = {(r["case"], r["controller"]): r for r in rows}
    for controller, case, path in worst:
        r = by_case[(case, controller)]
        shown = ", ".join(f"{k} = {_fmt(r[k])}" for k in spec.keys)
        status = "ok" if r["status"] == "ok" else f"{r['error_type']}: {r['error'][:120]}"
        lines.append(f"| {controller_label(controller)} | {case} | {shown} | {_fmt(r.get('rmse_deg'))} | {status} | "
                     f"[{path.name}](worst/{path.name}) |")
    if figures:
        lines += ["", "## Figures", ""]
        lines += [f"![{name}](plots/{Path(p).name})" for name, p in figures.items() if str(p).endswith(".png")]
    lines += ["", "## Files", "", "`results.parquet`, `results.csv`: one row per case x controller; `cases/`: one "
              "JSON file per finished run (what a rerun resumes from); `sweep.json`: the spec.", "",
              "## Spec", "", "```toml", spec.text.strip(), "```", ""]
    return write_text(out / "SWEEP.md", "\n".join(lines))


__all__ = ["SpecSummary", "summary", "answer", "summary_lines", "write_report", "write_worst", "PMA_RATING_BAR"]
