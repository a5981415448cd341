"""The twin's acceptance targets on the paper set (the paper's section 6 claims as numbers), checked against run records.

A record is the dict of :func:`hurex_mj.analysis.metrics.compute_metrics` plus the run's
labels; the paper set and each scenario's role come from the scenario files' tags
(:func:`hurex_mj.sim.scenario.tagged`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from hurex_mj.analysis.records import index_runs
from hurex_mj.sim.scenario import tagged
from hurex_mj.sim.schema import DEFAULT_CONTROLLERS

#: The controllers the paper compares (the scenarios' default ones).
PAPER_CONTROLLERS = DEFAULT_CONTROLLERS


@dataclass(frozen=True)
class TargetResult:
    """One target: what is required, what was measured, and whether it holds (None: no data).

    ``benchmark`` marks a figure that depends on the machine and its load (the controller's
    compute time): the report shows its verdict, but on a shared machine it is a benchmark
    figure, not a property of the twin, so tests do not take it as pass/fail.
    """

    target: str
    required: str
    measured: str
    passed: bool | None
    benchmark: bool = False


def paper_roles() -> dict[str, str]:
    """Scenario name -> role of the shipped paper set (the scenario files' tags)."""
    return {s.name: s.role for s in tagged("paper")}


def evaluate_targets(records: Sequence[dict[str, Any]], roles: Mapping[str, str | None] | None = None,
                     tick_limit_us: float = 100.0) -> list[TargetResult]:
    """The acceptance targets, checked against the records of the scenarios in `roles`
    (name -> role tag; default: the shipped paper set, :func:`paper_roles`); records of
    other scenarios, e.g. the extended set, are ignored; missing runs give passed=None."""
    if roles is None:
        roles = paper_roles()
    elif not isinstance(roles, Mapping):
        raise TypeError(f"roles must be a mapping scenario name -> role tag (e.g. paper_roles() or part of it), got "
                        f"a {type(roles).__name__}: the 0.1 list of names is no longer read since 0.3 (CHANGELOG.md)")
    roles = dict(roles)
    names = list(roles)
    records = [r for r in records if r["scenario"] in names]
    by = index_runs(records)
    nominal = next((s for s in names if roles[s] == "nominal"), "nominal_sine")
    noise = next((s for s in names if roles[s] == "noise"), "sine_position_noise")
    results = [_beats(by, s) for s in names]
    results.append(_rmse_limit(by, nominal, 0.05))
    results += [_rmse_limit(by, s, 0.3) for s in names if roles[s] == "robustness"]
    results.append(_rmse_limit(by, noise, 0.15))
    results.append(_pid_ratio(by, nominal))
    results += [_air_le(by, s) for s in names]
    results.append(_noise_air(by, noise, nominal))
    results += [_tick(records, c, tick_limit_us) for c in PAPER_CONTROLLERS]
    return results


def _get(by: dict, scenario: str, controller: str, key: str) -> float | None:
    value = by.get((scenario, controller), {}).get(key)
    return None if value is None or (isinstance(value, float) and not math.isfinite(value)) else float(value)


def _beats(by: dict, s: str) -> TargetResult:
    pid, ff = _get(by, s, "pid", "rmse_deg"), _get(by, s, "ff_pid", "rmse_deg")
    ok = None if pid is None or ff is None else ff < pid
    measured = "missing" if ok is None else f"FF+PID {ff:.4f} vs PID {pid:.4f} deg"
    return TargetResult(f"{s}: FF+PID beats PID on RMSE", "FF+PID < PID", measured, ok)


def _rmse_limit(by: dict, s: str, limit: float) -> TargetResult:
    ff = _get(by, s, "ff_pid", "rmse_deg")
    return TargetResult(f"{s}: FF+PID RMSE", f"<= {limit:g} deg",
                        "missing" if ff is None else f"{ff:.4f} deg", None if ff is None else ff <= limit)


def _pid_ratio(by: dict, nominal: str) -> TargetResult:
    pid, ff = _get(by, nominal, "pid", "rmse_deg"), _get(by, nominal, "ff_pid", "rmse_deg")
    if pid is None or ff is None:
        return TargetResult(f"{nominal}: PID RMSE / FF+PID RMSE", ">= 3", "missing", None)
    ratio = pid / ff if ff > 0 else math.inf
    return TargetResult(f"{nominal}: PID RMSE / FF+PID RMSE (same feedback gains)", ">= 3", f"{ratio:.1f}",
                        ratio >= 3.0)


def _air_le(by: dict, s: str) -> TargetResult:
    pid, ff = _get(by, s, "pid", "air_used_g"), _get(by, s, "ff_pid", "air_used_g")
    ok = None if pid is None or ff is None else ff <= pid
    measured = "missing" if ok is None else f"FF+PID {ff:.3f} g vs PID {pid:.3f} g"
    return TargetResult(f"{s}: FF+PID air <= PID air", "FF+PID <= PID", measured, ok)


def _noise_air(by: dict, noise: str, nominal: str) -> TargetResult:
    noisy, clean = _get(by, noise, "ff_pid", "air_used_g"), _get(by, nominal, "ff_pid", "air_used_g")
    if noisy is None or clean is None:
        return TargetResult(f"{noise}: FF+PID air / its noiseless run", "<= 2", "missing", None)
    ratio = noisy / clean if clean > 0 else math.inf
    return TargetResult(f"{noise}: FF+PID air / its noiseless run ({nominal})", "<= 2",
                        f"{ratio:.2f} ({noisy:.3f} g / {clean:.3f} g)", ratio <= 2.0)


def _tick(records: Sequence[dict[str, Any]], controller: str, limit: float) -> TargetResult:
    ticks = [r["tick_mean_us"] for r in records if r["controller"] == controller]
    if not ticks:
        return TargetResult(f"{controller}: controller tick (mean per run, worst run)", f"<= {limit:g} us", "missing", None,
                            benchmark=True)
    worst = max(ticks)
    own = [r for r in records if r["controller"] == controller]
    median = max((r["tick_median_us"] for r in own if "tick_median_us" in r), default=math.nan)
    p99 = max(r["tick_p99_us"] for r in own)
    return TargetResult(f"{controller}: controller tick (mean per run, worst run)", f"<= {limit:g} us",
                        f"{worst:.1f} us (worst run median {median:.1f} us, p99 {p99:.1f} us)", worst <= limit,
                        benchmark=True)
