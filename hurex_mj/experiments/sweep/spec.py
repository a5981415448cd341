"""Sweep specs: TOML files naming a base scenario, the axes to vary, the design and the controllers.

A spec is checked here for its own keys (every one declared below, with unit and range,
and rendered by :func:`sweep_schema_markdown` into ``scenarios/sweeps/README.md``); the
cases it generates are then checked with the scenario's own validation, case by case
(:mod:`hurex_mj.experiments.sweep.design`), before any case runs. Errors are
:class:`SweepError` s naming the file and the key (``axis[1].high``, ``design.cases``).
``load_sweep("robustness")`` finds a shipped spec by name (``scenarios/sweeps/<name>.toml``),
``load_sweep("my.toml")`` by path; a base given as a path is relative to the spec file.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from hurex_mj.analysis.metrics import EVENT_NUMBERS, METRICS
from hurex_mj.controllers import CONTROLLERS
from hurex_mj.core.fields import Choice, Field, FieldError, InputError, MissingInput, Names, Spec, Text, spec_table
from hurex_mj.core.resources import scenario_dir
from hurex_mj.sim import schema, tables
from hurex_mj.sim.scenario import TOP_LEVEL_KEYS, resolve

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

DESIGNS = ("grid", "random", "latin_hypercube")
DISTRIBUTIONS = ("uniform", "log_uniform", "normal", "integer")
SPACINGS = ("linear", "log")
#: Scenario tables an axis may vary (a [[disturbance]] entry is an array: not addressable).
AXIS_TABLES = tuple(t for t in TOP_LEVEL_KEYS if t not in ("name", "description", "figure", "tags", "order",
                                                          "disturbance"))
#: An axis key: dotted scenario key, e.g. plant.shank_mass_scale or controller.pid.force_kp.
AXIS_KEY = Text(r"[a-z][a-z0-9_]*(\.[a-z][a-z0-9_]*){1,2}",
                "a dotted scenario key, `table.key` or `controller.<name>.key`, lower case "
                "(e.g. `plant.shank_mass_scale`); it also names a column and figure files")
#: Number of cases of a design (random and Latin hypercube), and the most of a grid.
CASES = Field("", 1, 100_000, "chosen: a day of runs on a small cluster", integer=True)
COUNT = Field("", 1, 1000, "chosen", integer=True)
WORST = Field("", 0, 20, "chosen", integer=True)
WITHIN = Field("deg", 0.0, 90.0, "paper claim: 0.3 deg for robustness", low_open=True)
THRESHOLD = Field("", -math.inf, math.inf, "in the metric's unit")

SPEC_KEYS: dict[str, tuple[Spec, Any, str]] = {
    "name": (schema.NAME, "the file stem", "the sweep's name (the default output folder, out/sweep/<name>)"),
    "description": (Text(), "", "one line, shown in SWEEP.md"),
    "base": (Text(), "required", "base scenario: a shipped name (`hurex-mj scenarios`) or a .toml path "
             "relative to the spec file"),
    "controllers": (Names(tuple(CONTROLLERS)), "the base's [run] controllers", "controllers run on every case"),
}
DESIGN_KEYS: dict[str, tuple[Spec, Any, str]] = {
    "kind": (Choice(DESIGNS), "required", "`grid`: every combination of the axes' values; `random`: independent "
             "draws; `latin_hypercube`: stratified draws (scipy.stats.qmc), one per stratum of each axis"),
    "cases": (CASES, "required for random designs", "number of cases (random and latin_hypercube)"),
    "seed": (schema.SEED, 0, "numpy.random.Generator seed of the draws (random and latin_hypercube)"),
}
AXIS_KEYS: dict[str, tuple[Spec, Any, str]] = {
    "key": (AXIS_KEY, "required", "the scenario key varied; each case is the base with this key set, checked as a "
            "scenario file is (`scenarios/README.md`); for a two-number key ([valves] area_scale) both get the value"),
    "values": (Text(rule="a list of distinct numbers, strings or booleans"), "-", "grid: the values"),
    "low": (Field(), "-", "grid: first value; uniform, log_uniform, integer: lower bound; normal: optional truncation"),
    "high": (Field(), "-", "grid: last value; uniform, log_uniform, integer: upper bound; normal: optional truncation"),
    "count": (COUNT, "-", "grid: number of values from low to high"),
    "spacing": (Choice(SPACINGS), "linear", "grid: linear or log (geometric) spacing from low to high"),
    "distribution": (Choice(DISTRIBUTIONS), "uniform", "random designs: how the axis is drawn (integer: whole "
                     "numbers in [low, high], e.g. seeds)"),
    "mean": (Field(), "-", "normal: mean"),
    "std": (Field("", 0.0, math.inf, low_open=True), "-", "normal: standard deviation"),
}
REPORT_KEYS: dict[str, tuple[Spec, Any, str]] = {
    "within_deg": (WITHIN, 0.3, "SWEEP.md gives the fraction of runs with rmse_deg at most this"),
    "worst": (WORST, 3, "worst runs per controller written out as scenario files (worst/)"),
}
ANSWER_KEYS: dict[str, tuple[Spec, Any, str]] = {
    "axis": (AXIS_KEY, "required", "grid axis to size: its smallest value that meets the threshold, for each "
             "combination of the other axes' values"),
    "controller": (Choice(tuple(CONTROLLERS)), "required", "the controller whose runs must meet it"),
    "metric": (Text(r"[a-z][a-z0-9_]*", "a metric name (a column of the table)"), "rmse_deg", "the metric"),
    "at_most": (THRESHOLD, "required", "the threshold, in the metric's unit"),
}
#: What an [answer] can hold to a threshold: every number a run's metrics give.
ANSWER_METRICS = METRICS + EVENT_NUMBERS
SPEC_TOP_LEVEL = tuple(SPEC_KEYS) + ("scenario", "design", "axis", "report", "answer")


class SweepError(InputError):
    """A sweep spec is invalid; ``key`` names the offending key as written (e.g. ``axis[0].low``)."""

    def __init__(self, message: str, *, source: Path | None = None, key: str | None = None) -> None:
        super().__init__(f"{source}: {message}" if source is not None else message)
        self.source, self.key, self.reason = source, key, message

    def in_file(self, source: Path) -> "SweepError":
        return SweepError(self.reason, source=source, key=self.key)


@dataclass(frozen=True)
class Axis:
    """One swept key: grid `values` (already expanded), or a distribution with its parameters."""

    key: str
    values: tuple[Any, ...] = ()
    distribution: str = "uniform"
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = None

    @property
    def bounds(self) -> tuple[Any, ...]:
        """The values that bound what the axis can give: its grid's, or the distribution's ends."""
        if self.values:
            return self.values
        return tuple(v for v in (self.low, self.high) if v is not None)


@dataclass(frozen=True)
class Answer:
    """[answer]: the smallest value of `axis` at which `controller`'s `metric` <= `at_most`."""

    axis: str
    controller: str
    at_most: float
    metric: str = "rmse_deg"


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep spec (mappings are plain dicts, read-only by convention, so it pickles)."""

    name: str
    base: Path
    base_data: dict[str, Any]
    controllers: tuple[str, ...]
    design: str
    axes: tuple[Axis, ...]
    cases: int | None = None
    seed: int = 0
    description: str = ""
    overrides: dict[str, Any] = field(default_factory=dict)
    within_deg: float = 0.3
    worst: int = 3
    answer: Answer | None = None
    source: Path | None = None
    text: str = ""

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(a.key for a in self.axes)


def sweep_dir() -> Path:
    """Folder of the shipped sweep specs."""
    return scenario_dir() / "sweeps"


def resolve_sweep(spec: str | Path) -> Path:
    """The file of a sweep spec given by path or by name (file stem of a shipped spec)."""
    path = Path(spec)
    if path.is_file():
        return path
    if len(path.parts) == 1:
        shipped = sweep_dir() / (path.name if path.suffix == ".toml" else f"{path.name}.toml")
        if shipped.is_file():
            return shipped
    names = ", ".join(p.stem for p in sorted(sweep_dir().glob("*.toml")))
    raise MissingInput(f"sweep spec {spec} not found: give a path to a .toml file or one of the shipped names: {names}")


def load_sweep(spec: str | Path) -> SweepSpec:
    """Load and check a sweep spec by name or path (its own keys; the cases are checked by
    :func:`hurex_mj.experiments.sweep.design.build_cases`)."""
    path = resolve_sweep(spec)
    try:
        text = path.read_text(encoding="utf-8")
        data = tomllib.loads(text)
    except UnicodeDecodeError as exc:
        raise SweepError(f"not UTF-8 text (byte {exc.start}): a sweep spec is a TOML text file", source=path) from None
    except OSError as exc:
        raise SweepError(f"cannot be read: {exc.strerror or exc}", source=path) from None
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"not valid TOML: {exc}", source=path) from None
    try:
        return parse_sweep(data, name=path.stem, source=path, text=text)
    except SweepError as exc:
        raise exc.in_file(path) from None


def _check(keys: Mapping[str, tuple[Spec, Any, str]], where: str, key: str, value: Any) -> Any:
    try:
        return keys[key][0].check(f"{where}{key}", value)
    except FieldError as exc:
        raise SweepError(str(exc), key=exc.field) from None


def _reject_unknown(where: str, table: Mapping[str, Any], allowed: tuple[str, ...]) -> None:
    try:
        tables.reject_unknown(where, table, allowed)
    except tables.ScenarioError as exc:
        raise SweepError(exc.reason, key=exc.key) from None


def _table(data: Mapping[str, Any], key: str) -> dict[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise SweepError(f"{key} must be a table ([{key}]), got {value!r}", key=key)
    return value


def _overrides(data: Mapping[str, Any]) -> dict[str, Any]:
    """[scenario]: scenario tables ([[scenario.faults]] an array of them), as a scenario file has them."""
    overrides = _table(data, "scenario")
    _reject_unknown("scenario", overrides, AXIS_TABLES)
    for name, value in overrides.items():
        array = name == "faults"  # [[faults]], the one array of tables among them
        if not (isinstance(value, list) and all(isinstance(v, dict) for v in value) if array
                else isinstance(value, dict)):
            shape = f"[[scenario.{name}]] tables" if array else f"a table ([scenario.{name}])"
            raise SweepError(f"scenario.{name} must be {shape}, got {value!r}", key=f"scenario.{name}")
    return overrides


def _base(data: Mapping[str, Any], source: Path | None) -> tuple[Path, dict[str, Any]]:
    if "base" not in data:
        raise SweepError("base is missing; it is required: a shipped scenario name or a .toml path relative to the "
                         "spec file", key="base")
    given = _check(SPEC_KEYS, "", "base", data["base"])
    as_path = Path(given)
    if source is not None and (as_path.suffix == ".toml" or len(as_path.parts) > 1) and not as_path.is_absolute():
        as_path = source.parent / as_path
    try:
        path = resolve(as_path)
    except MissingInput as exc:
        raise SweepError(f"base: {exc}", key="base") from None
    try:
        return path, tomllib.loads(path.read_text(encoding="utf-8-sig"))  # as a scenario file is read
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise SweepError(f"base = {given!r}: {path} cannot be read as TOML: {exc}", key="base") from None


def _axis(k: int, entry: Any, design: str) -> Axis:
    where = f"axis[{k}]."
    if not isinstance(entry, dict):
        raise SweepError(f"axis[{k}] must be a table ([[axis]]), got {entry!r}", key=f"axis[{k}]")
    _reject_unknown(f"axis[{k}]", entry, tuple(AXIS_KEYS))
    if "key" not in entry:
        raise SweepError(f"axis[{k}].key is missing; it is required ({AXIS_KEY.describe()})", key=f"{where}key")
    key = _check(AXIS_KEYS, where, "key", entry["key"])
    if key.split(".")[0] not in AXIS_TABLES:
        raise SweepError(f"axis[{k}].key = {key!r}: the table {key.split('.')[0]!r} cannot be swept; allowed tables: "
                         f"{', '.join(AXIS_TABLES)}", key=f"{where}key")
    numbers = {n: _check(AXIS_KEYS, where, n, entry[n]) for n in ("low", "high", "mean", "std", "count")
               if n in entry}
    if design == "grid":
        for bad in ("distribution", "mean", "std"):
            if bad in entry:
                raise SweepError(f"axis[{k}].{bad}: a grid axis takes values, or low, high and count", key=where + bad)
        return Axis(key, values=_grid_values(k, entry, numbers))
    for bad in ("values", "count", "spacing"):
        if bad in entry:
            raise SweepError(f"axis[{k}].{bad}: a {design} design draws its values; give distribution with low and "
                             "high (or mean and std)", key=where + bad)
    dist = _check(AXIS_KEYS, where, "distribution", entry.get("distribution", "uniform"))
    need = ("mean", "std") if dist == "normal" else ("low", "high")
    for n in need:
        if n not in numbers:
            raise SweepError(f"axis[{k}].{n} is missing; a {dist} axis needs {' and '.join(need)}", key=where + n)
    low, high = numbers.get("low"), numbers.get("high")
    if low is not None and high is not None and not low < high:
        raise SweepError(f"axis[{k}].high = {high!r} must exceed low = {low!r}", key=f"{where}high")
    if dist == "log_uniform" and not low > 0.0:
        raise SweepError(f"axis[{k}].low = {low!r} is outside the allowed range (0, inf) of a log_uniform axis",
                         key=f"{where}low")
    if dist == "integer" and not all(float(v).is_integer() for v in (low, high)):
        raise SweepError(f"axis[{k}]: an integer axis needs whole low and high, got {low!r} and {high!r}",
                         key=f"{where}low")
    if dist == "integer":
        low, high = int(low), int(high)
    if dist != "normal" and ("mean" in numbers or "std" in numbers):
        raise SweepError(f"axis[{k}]: mean and std are for a normal axis, not {dist}", key=f"{where}mean")
    return Axis(key, distribution=dist, low=low, high=high, mean=numbers.get("mean"), std=numbers.get("std"))


def _grid_values(k: int, entry: Mapping[str, Any], numbers: Mapping[str, Any]) -> tuple[Any, ...]:
    where = f"axis[{k}]."
    if "values" in entry:
        values = entry["values"]
        if any(n in entry for n in ("low", "high", "count", "spacing")):
            raise SweepError(f"axis[{k}]: give values, or low, high and count, not both", key=where + "values")
        if not isinstance(values, list) or not values or len(values) > COUNT.high:
            raise SweepError(f"axis[{k}].values = {values!r} must be a non-empty list of at most {COUNT.high:g} "
                             "values", key=where + "values")
        if any(isinstance(v, (dict, list)) for v in values) or len({repr(v) for v in values}) != len(values):
            raise SweepError(f"axis[{k}].values = {values!r} must be distinct numbers, strings or booleans",
                             key=where + "values")
        return tuple(values)
    for n in ("low", "high", "count"):
        if n not in numbers:
            raise SweepError(f"axis[{k}].{n} is missing; a grid axis needs values, or low, high and count",
                             key=where + n)
    low, high, count = numbers["low"], numbers["high"], numbers["count"]
    spacing = _check(AXIS_KEYS, where, "spacing", entry.get("spacing", "linear"))
    if count > 1 and not low < high:
        raise SweepError(f"axis[{k}].high = {high!r} must exceed low = {low!r}", key=where + "high")
    if spacing == "log" and not low > 0.0:
        raise SweepError(f"axis[{k}].low = {low!r} is outside the allowed range (0, inf) of a log spacing",
                         key=where + "low")
    if count == 1:
        return (float(low),)
    if spacing == "log":
        ratio = math.log(high / low)
        return tuple(float(low * math.exp(ratio * j / (count - 1))) for j in range(count - 1)) + (float(high),)
    return tuple(float(low + (high - low) * j / (count - 1)) for j in range(count - 1)) + (float(high),)


def parse_sweep(data: Mapping[str, Any], *, name: str = "sweep", source: Path | None = None,
                text: str = "") -> SweepSpec:
    """Check a sweep spec given as a mapping (parsed TOML); errors name the key."""
    _reject_unknown("top level", data, SPEC_TOP_LEVEL)
    base, base_data = _base(data, source)
    design_table = _table(data, "design")
    _reject_unknown("design", design_table, tuple(DESIGN_KEYS))
    if "kind" not in design_table:
        raise SweepError(f"design.kind is missing; allowed values: {', '.join(DESIGNS)}", key="design.kind")
    design = _check(DESIGN_KEYS, "design.", "kind", design_table["kind"])
    cases = None
    if design == "grid":
        if "cases" in design_table or "seed" in design_table:
            raise SweepError("design: a grid has no cases or seed (its size is the product of the axes' values)",
                             key="design.cases")
    else:
        if "cases" not in design_table:
            raise SweepError(f"design.cases is missing; a {design} design needs it ({CASES.range_text()})",
                             key="design.cases")
        cases = _check(DESIGN_KEYS, "design.", "cases", design_table["cases"])
    seed = _check(DESIGN_KEYS, "design.", "seed", design_table.get("seed", 0))
    entries = data.get("axis", [])
    if not isinstance(entries, list) or not entries:
        raise SweepError("axis is missing: give at least one [[axis]] table with a key", key="axis")
    axes = tuple(_axis(k, entry, design) for k, entry in enumerate(entries))
    keys = [a.key for a in axes]
    if len(set(keys)) != len(keys):
        raise SweepError(f"axis: a key is swept twice ({', '.join(keys)})", key="axis")
    if design == "grid":
        size = math.prod(len(a.values) for a in axes)
        if size > CASES.high:
            raise SweepError(f"axis: the grid has {size} cases, more than {CASES.high:g}", key="axis")
    overrides = _overrides(data)
    base_controllers = base_data.get("run", {}).get("controllers", list(schema.DEFAULT_CONTROLLERS))
    controllers = _check(SPEC_KEYS, "", "controllers", data.get("controllers", base_controllers))
    report = _table(data, "report")
    _reject_unknown("report", report, tuple(REPORT_KEYS))
    return SweepSpec(
        name=_check(SPEC_KEYS, "", "name", data.get("name", name)), base=base, base_data=base_data,
        controllers=controllers, design=design, axes=axes, cases=cases, seed=seed,
        description=_check(SPEC_KEYS, "", "description", data.get("description", "")), overrides=overrides,
        within_deg=_check(REPORT_KEYS, "report.", "within_deg", report.get("within_deg", 0.3)),
        worst=_check(REPORT_KEYS, "report.", "worst", report.get("worst", 3)),
        answer=_answer(_table(data, "answer"), design, axes, controllers) if "answer" in data else None,
        source=source, text=text)


def _answer(table: Mapping[str, Any], design: str, axes: tuple[Axis, ...], controllers: tuple[str, ...]) -> Answer:
    _reject_unknown("answer", table, tuple(ANSWER_KEYS))
    for n in ("axis", "controller", "at_most"):
        if n not in table:
            raise SweepError(f"answer.{n} is missing; it is required", key=f"answer.{n}")
    values = {n: _check(ANSWER_KEYS, "answer.", n, table[n]) for n in table}
    if design != "grid":
        raise SweepError("answer: only a grid design has a smallest value per combination", key="answer")
    if values["axis"] not in [a.key for a in axes]:
        raise SweepError(f"answer.axis = {values['axis']!r} is not an axis; axes: {', '.join(a.key for a in axes)}",
                         key="answer.axis")
    if values["controller"] not in controllers:
        raise SweepError(f"answer.controller = {values['controller']!r} is not run; controllers: "
                         f"{', '.join(controllers)}", key="answer.controller")
    if values.get("metric", "rmse_deg") not in ANSWER_METRICS:
        raise SweepError(f"answer.metric = {values['metric']!r} is not a metric of a run; metrics: "
                         f"{', '.join(ANSWER_METRICS)}", key="answer.metric")
    return Answer(values["axis"], values["controller"], float(values["at_most"]), values.get("metric", "rmse_deg"))


def sweep_schema_markdown() -> str:
    """The generated tables of scenarios/sweeps/README.md (between its schema markers)."""
    def rows(keys: Mapping[str, tuple[Spec, Any, str]]) -> list[tuple[str, Spec, Any, str]]:
        return [(k, spec, None if default == "-" else default, doc) for k, (spec, default, doc) in keys.items()]
    return "\n\n".join([
        "### Top level", spec_table(rows(SPEC_KEYS)),
        "Tables: `[design]` (required), `[[axis]]` (at least one), `[scenario]`, `[report]`, `[answer]`, below.",
        "### `[design]`", spec_table(rows(DESIGN_KEYS)),
        "### `[[axis]]`", spec_table(rows(AXIS_KEYS)),
        "### `[scenario]`", "Fixed changes to the base scenario for every case, as scenario tables "
        f"(`[scenario.reference]`, `[scenario.plant]`, ...; allowed: {', '.join(f'`{t}`' for t in AXIS_TABLES)}), "
        "with the keys and ranges of `scenarios/README.md`. `--duration` sets `run.duration_s` of every case.",
        "### `[report]`", spec_table(rows(REPORT_KEYS)),
        "### `[answer]`", "Grid designs: for each combination of the other axes' values, the smallest value of "
        "`axis` from which on every larger value meets the threshold.", spec_table(rows(ANSWER_KEYS)),
    ]) + "\n"


__all__ = ["SweepSpec", "Axis", "Answer", "SweepError", "load_sweep", "parse_sweep", "resolve_sweep", "sweep_dir",
           "sweep_schema_markdown", "DESIGNS", "DISTRIBUTIONS", "AXIS_TABLES"]
