"""Sweep designs: the cases of a spec (grid, random or Latin hypercube), each built and checked as a scenario.

:func:`design_points` gives the swept values of every case: the product of the grid
axes' values (the last axis fastest), or `cases` draws from a seeded
``numpy.random.Generator``: independent uniforms (``random``) or one point per stratum of
every axis (``latin_hypercube``, :class:`scipy.stats.qmc.LatinHypercube`), mapped to each
axis' distribution by its inverse CDF. :func:`build_cases` applies them to the base
scenario's TOML data (with the spec's ``[scenario]`` changes) and checks every case with
the scenario's own validation (:func:`hurex_mj.sim.scenario.parse` and
:func:`~hurex_mj.sim.scenario.check_buildable`) before anything runs; the axis bounds
first, so an axis that leaves a key's range is named with its bound. Case ids are
generated (``case-00042``): nothing a user writes becomes a path.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

import hurex_mj
from hurex_mj.core.extras import install_hint
from hurex_mj.core.fields import Pair
from hurex_mj.experiments.sweep.spec import Axis, SweepError, SweepSpec
from hurex_mj.sim import schema
from hurex_mj.sim.scenario import Scenario, check_buildable, parse
from hurex_mj.sim.tables import ScenarioError

#: Top-level keys of a base scenario a case does not keep (a case is not in the paper set).
DROPPED = ("name", "description", "figure", "tags", "order")


@dataclass(frozen=True)
class Case:
    """One case: its generated id, swept values (axis key -> value), resolved scenario data
    (the TOML mapping it was built from) and the checked Scenario."""

    case_id: str
    values: dict[str, Any]
    data: dict[str, Any]
    scenario: Scenario

    def identity(self, controller: str) -> str:
        """Hash of what decides the run: the resolved scenario (without its name and
        description), the controller and the package version; 16 hex digits."""
        physical = {k: v for k, v in self.data.items() if k not in ("name", "description")}
        text = json.dumps({"scenario": physical, "controller": controller, "version": hurex_mj.__version__},
                          sort_keys=True, default=repr)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def case_id(index: int) -> str:
    return f"case-{index:05d}"


def _plain(value: Any) -> Any:
    """numpy scalars -> Python numbers (JSON, TOML and the scenario checks see plain values)."""
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


def _inverse_cdf(axis: Axis, u: np.ndarray) -> list[Any]:
    """The axis' values at the quantiles `u` in [0, 1)."""
    if axis.distribution == "uniform":
        values = axis.low + (axis.high - axis.low) * u
    elif axis.distribution == "log_uniform":
        values = np.exp(math.log(axis.low) + (math.log(axis.high) - math.log(axis.low)) * u)
    elif axis.distribution == "integer":
        span = int(axis.high) - int(axis.low) + 1
        values = np.minimum(int(axis.low) + np.floor(u * span).astype(np.int64), int(axis.high))
    else:  # normal, truncated to [low, high] when given
        try:
            from scipy import stats
        except ImportError:  # pragma: no cover - scipy comes with dm-control
            raise SweepError(f"a normal axis needs scipy: {install_hint('sweep')}") from None
        low = -math.inf if axis.low is None else (axis.low - axis.mean) / axis.std
        high = math.inf if axis.high is None else (axis.high - axis.mean) / axis.std
        values = stats.truncnorm.ppf(u, low, high, loc=axis.mean, scale=axis.std)
    return [_plain(v) for v in values]


def design_points(spec: SweepSpec) -> list[dict[str, Any]]:
    """Axis key -> value of every case, in case order (see the module docstring)."""
    if spec.design == "grid":
        grids = np.meshgrid(*[np.arange(len(a.values)) for a in spec.axes], indexing="ij")
        flat = [g.ravel() for g in grids]
        return [{a.key: a.values[int(f[n])] for a, f in zip(spec.axes, flat)} for n in range(flat[0].size)]
    rng = np.random.default_rng(spec.seed)
    if spec.design == "latin_hypercube":
        try:
            from scipy.stats import qmc
        except ImportError:  # pragma: no cover - scipy comes with dm-control
            raise SweepError(f"a latin_hypercube design needs scipy: {install_hint('sweep')}") from None
        quantiles = qmc.LatinHypercube(d=len(spec.axes), seed=rng).random(spec.cases)
    else:
        quantiles = rng.random((spec.cases, len(spec.axes)))
    columns = [_inverse_cdf(a, quantiles[:, j]) for j, a in enumerate(spec.axes)]
    return [{a.key: columns[j][n] for j, a in enumerate(spec.axes)} for n in range(spec.cases)]


def _merge(into: dict[str, Any], changes: Mapping[str, Any]) -> None:
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(into.get(key), dict):
            _merge(into[key], value)
        else:
            into[key] = copy.deepcopy(value)


def _is_pair(key: str) -> bool:
    table, _, name = key.partition(".")
    return table == "valves" and isinstance(getattr(schema.VALVE_KEYS.get(name), "spec", None), Pair)


def case_data(spec: SweepSpec, values: Mapping[str, Any], name: str, duration: float | None = None) -> dict[str, Any]:
    """The scenario mapping of one case: the base, the spec's [scenario] changes, the swept
    values, the spec's controllers and, with `duration`, that run length."""
    data = {k: copy.deepcopy(v) for k, v in spec.base_data.items() if k not in DROPPED}
    _merge(data, spec.overrides)
    for key, value in values.items():
        parts = key.split(".")
        table = data
        for part in parts[:-1]:
            if not isinstance(table.setdefault(part, {}), dict):
                raise SweepError(f"axis key {key}: {part} is not a table in the base scenario", key=key)
            table = table[part]
        table[parts[-1]] = [value, value] if _is_pair(key) else value
    run = data.setdefault("run", {})
    run["controllers"] = list(spec.controllers)
    if duration is not None:
        run["duration_s"] = float(duration)
    shown = ", ".join(f"{k} = {v!r}" for k, v in values.items())
    data["name"] = name
    data["description"] = f"sweep {spec.name}, {name}: {shown}"[:400]
    return data


def _scenario(spec: SweepSpec, values: Mapping[str, Any], name: str, duration: float | None) -> tuple[dict, Scenario]:
    data = case_data(spec, values, name, duration)
    try:
        scenario = parse(data, name=name)
        check_buildable(scenario)
    except ScenarioError as exc:
        raise SweepError(exc.reason, key=exc.key) from None
    return data, scenario


def check_axis_bounds(spec: SweepSpec, duration: float | None = None) -> None:
    """Build the base with each axis at each of its bounds (the others unset): an axis that
    leaves its key's range is named with the bound and the allowed range."""
    for k, axis in enumerate(spec.axes):
        for value in axis.bounds:
            try:
                _scenario(spec, {axis.key: value}, "bounds", duration)
            except SweepError as exc:
                raise SweepError(f"axis[{k}] ({axis.key}) at {value!r}: {exc.reason}", key=axis.key) from None


def build_cases(spec: SweepSpec, duration: float | None = None, limit: int | None = None) -> list[Case]:
    """Every case of the spec (the first `limit` with a limit), each checked as a scenario
    (SweepError naming the spec file, the case, its values and the scenario key otherwise)."""
    try:
        return _build_cases(spec, duration, limit)
    except SweepError as exc:
        raise (exc.in_file(spec.source) if spec.source is not None else exc) from None


def _build_cases(spec: SweepSpec, duration: float | None, limit: int | None) -> list[Case]:
    check_axis_bounds(spec, duration)
    points = design_points(spec)
    if limit is not None:
        points = points[:limit]
    cases = []
    for n, values in enumerate(points):
        name = case_id(n)
        try:
            data, scenario = _scenario(spec, values, name, duration)
        except SweepError as exc:
            shown = ", ".join(f"{k} = {v!r}" for k, v in values.items())
            raise SweepError(f"{name} ({shown}): {exc.reason}", key=exc.key) from None
        cases.append(Case(name, dict(values), data, scenario))
    return cases


def tasks_of(cases: Sequence[Case], controllers: Sequence[str]) -> list[tuple[Case, str]]:
    """(case, controller) of every run, case by case."""
    return [(case, controller) for case in cases for controller in controllers]


__all__ = ["Case", "case_id", "design_points", "case_data", "check_axis_bounds", "build_cases", "tasks_of"]
