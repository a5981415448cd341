"""Scenarios: TOML files describing one experiment, located, parsed and validated against the schema.

A scenario names a reference motion, the plant (the twin's parameters, possibly off the
nominal model the controllers are built with), the sensors, the valves, a patient,
external knee torques, run settings and controller options.
``load_scenario("nominal_sine")`` finds a shipped file by name (file stem in
:func:`hurex_mj.core.resources.scenario_dir`), ``load_scenario("my.toml")`` by path. Every
key is declared in :mod:`hurex_mj.sim.schema` (from the declarations of the objects it
sets); unknown keys (with the closest match) and values outside their range are
:class:`ScenarioError` s naming the file and the key. The schema with every key, unit and
range: ``scenarios/README.md``. Building and running a scenario: :mod:`hurex_mj.sim.build`.
"""

from __future__ import annotations

import dataclasses
import difflib
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from hurex_mj.controllers import CONTROLLERS, controller_options
from hurex_mj.controllers import make_controller as make_named_controller
from hurex_mj.core.fields import Choice, FieldError, Names, Text, declared
from hurex_mj.core.resources import scenario_dir
from hurex_mj.physics.params import TwinParams
from hurex_mj.plant.patient import PatientKnee
from hurex_mj.plant.sensors import ChannelSpec, SensorSpec
from hurex_mj.sim import schema
from hurex_mj.sim.schema import RunSettings
from hurex_mj.tasks.references import DEPRECATED_OPTIONS, REFERENCES
from hurex_mj.tasks.references import make_reference as make_named_reference

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

TOP_LEVEL_KEYS = ("name", "description", "figure", "tags", "reference", "nominal", "plant", "sensors", "valves",
                  "patient", "disturbance", "run", "controller")


class ScenarioError(ValueError):
    """A scenario file is invalid. ``source`` is the file (None for a mapping), ``key`` the
    offending key as written (e.g. ``plant.shank_mass_kg``, None when not one key)."""

    def __init__(self, message: str, *, source: Path | None = None, key: str | None = None) -> None:
        super().__init__(f"{source}: {message}" if source is not None else message)
        self.source = source
        self.key = key
        self.reason = message

    def in_file(self, source: Path) -> "ScenarioError":
        return ScenarioError(self.reason, source=source, key=self.key)


def _error(exc: FieldError, where: str = "") -> ScenarioError:
    key = exc.field
    return ScenarioError(f"{where}: {exc}" if where else str(exc), key=key)


@dataclass(frozen=True)
class Scenario:
    """One validated scenario. Mapping fields are read-only by convention (plain dicts so
    the object pickles for worker processes). `deprecations` lists the 0.1 keys the file
    used, with their new names."""

    name: str
    description: str
    figure: str
    reference_kind: str
    reference_options: dict[str, Any]
    nominal: TwinParams
    plant: TwinParams
    plant_changes: dict[str, float]
    sensors: SensorSpec
    sensor_settings: dict[str, Any]
    valve_area_scale: tuple[float, float] = (1.0, 1.0)
    valve_leak_area: tuple[float, float] = (0.0, 0.0)
    disturbances: tuple[Any, ...] = ()
    run: RunSettings = field(default_factory=RunSettings)
    controller_options: dict[str, dict[str, Any]] = field(default_factory=dict)
    source: Path | None = None
    text: str = ""
    tags: tuple[str, ...] = ()
    deprecations: tuple[str, ...] = ()

    def options_for(self, controller: str) -> dict[str, Any]:
        """Controller options: the [controller] table's common keys, then [controller.<name>]."""
        return dict(self.controller_options.get(controller, {}))

    @property
    def set_name(self) -> str:
        """"paper" for a scenario tagged `paper`, else "extended" (beyond the paper)."""
        return "paper" if "paper" in self.tags else "extended"

    @property
    def role(self) -> str | None:
        """Its role in the paper's targets: the first of its tags in :data:`schema.ROLES`."""
        return next((t for t in schema.ROLES if t in self.tags), None)


# ---- locating and loading ----

def shipped_scenarios() -> list[Path]:
    """The scenario files shipped with the package, sorted by name."""
    return sorted(scenario_dir().glob("*.toml"))


def tagged(tag: str) -> list[Scenario]:
    """The shipped scenarios carrying `tag` (as dm_control's ``suite.TAGS``), in role order
    (:data:`schema.ROLES`), then by name."""
    Choice(tuple(schema.TAGS)).check("tag", tag)
    found = [s for s in (load_scenario(p, check_components=False) for p in shipped_scenarios()) if tag in s.tags]
    rank = {role: k for k, role in enumerate(schema.ROLES)}
    return sorted(found, key=lambda s: (rank.get(s.role, len(rank)), s.name))


def resolve(spec: str | Path) -> Path:
    """The file of a scenario given by path or by name (file stem of a shipped scenario)."""
    path = Path(spec)
    if path.is_file():
        return path
    looks_like_path = path.suffix == ".toml" or len(path.parts) > 1
    if len(path.parts) == 1:
        shipped = scenario_dir() / (path.name if path.suffix == ".toml" else f"{path.name}.toml")
        if shipped.is_file():
            return shipped
    names = ", ".join(p.stem for p in shipped_scenarios())
    what = f"scenario file {spec}" if looks_like_path else f"scenario {spec!r}"
    raise FileNotFoundError(f"{what} not found: give a path to a .toml file or one of the shipped names: {names}")


def load_scenario(spec: str | Path, *, check_components: bool = True) -> Scenario:
    """Load and validate a scenario by name or path.

    With `check_components` the reference and every listed controller are also built once,
    so their own option errors surface now, with the file and key, not mid-run.
    """
    path = resolve(spec)
    text = path.read_text(encoding="utf-8")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"not valid TOML: {exc}", source=path) from None
    try:
        scenario = parse(data, name=path.stem, source=path, text=text)
        if check_components:
            check_buildable(scenario)
    except ScenarioError as exc:
        raise exc.in_file(path) from None
    return scenario


def parse(data: Mapping[str, Any], *, name: str = "scenario", source: Path | None = None, text: str = "") -> Scenario:
    """Validate a scenario given as a mapping (parsed TOML). Errors name the key, not the file."""
    _reject_unknown("top level", data, TOP_LEVEL_KEYS)
    notes: list[str] = []
    try:
        nominal = _params("nominal", _table(data, "nominal"), TwinParams(), notes)
        plant = _params("plant", _table(data, "plant"), nominal, notes)
        kind, options = _reference(_table(data, "reference", required=True), notes)
        sensors, sensor_settings = _sensors(_table(data, "sensors"))
        valves = _read("valves", _table(data, "valves"), schema.VALVE_KEYS)
        run = RunSettings(**_read("run", _table(data, "run"), schema.run_keys()))
        return Scenario(
            name=schema.NAME.check("name", data.get("name", name)),
            description=Text().check("description", data.get("description", "")),
            figure=Text().check("figure", data.get("figure", "")),
            tags=_tags(data.get("tags", [])),
            reference_kind=kind, reference_options=options, nominal=nominal, plant=plant,
            plant_changes=_changes(nominal, plant), sensors=sensors, sensor_settings=sensor_settings,
            valve_area_scale=valves.get("area_scale", (1.0, 1.0)), valve_leak_area=valves.get("leak_area", (0.0, 0.0)),
            disturbances=_patient(_table(data, "patient")) + _disturbances(data.get("disturbance", [])), run=run,
            controller_options=_controller_options(_table(data, "controller")),
            source=source, text=text, deprecations=tuple(notes))
    except FieldError as exc:
        raise _error(exc) from None


def _table(data: Mapping[str, Any], key: str, required: bool = False) -> dict[str, Any]:
    if key not in data:
        if required:
            raise ScenarioError(f"[{key}] is missing; it is required", key=key)
        return {}
    value = data[key]
    if not isinstance(value, dict):
        raise ScenarioError(f"{key} must be a table ([{key}]), got {value!r}", key=key)
    return value


def _reject_unknown(where: str, table: Mapping[str, Any], allowed: Sequence[str], listing: str | None = None) -> None:
    """Raise for the first key of `table` not in `allowed`, listing them (or `listing`) and the closest match."""
    unknown = [k for k in table if k not in allowed]
    if unknown:
        close = difflib.get_close_matches(unknown[0], allowed, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ScenarioError(f"{where}: unknown key {unknown[0]!r}{hint}; allowed keys: {listing or ', '.join(allowed)}",
                            key=f"{where}.{unknown[0]}")


def _read(where: str, table: Mapping[str, Any], keys: Mapping[str, schema.Key]) -> dict[str, Any]:
    """Attribute -> checked value of every key of `table` (unknown keys rejected)."""
    _reject_unknown(where, table, tuple(keys))
    return {keys[k].attribute: keys[k].read(where, v) for k, v in table.items()}


def _tags(value: Any) -> tuple[str, ...]:
    return () if value == [] else Names(tuple(schema.TAGS)).check("tags", value)


# ---- [nominal] / [plant] ----

def _params(where: str, table: Mapping[str, Any], base: TwinParams, notes: list[str]) -> TwinParams:
    keys = schema.param_keys()
    key_of = {k.attribute: toml for toml, k in keys.items()}
    old_names = schema.deprecated_param_names()
    scales = {f"{attribute}_scale": attribute for attribute in key_of}
    native = declared(TwinParams)
    listing = ", ".join(keys) + ", or <field>_scale (a factor of the nominal value) for any field: " + ", ".join(scales)
    _reject_unknown(where, table, tuple(keys) + tuple(scales) + tuple(old_names), listing)
    changes: dict[str, float] = {}
    for given, value in table.items():
        if given in scales:
            attribute = scales[given]
            if key_of[attribute] in table or attribute in table:
                raise ScenarioError(f"{where}: give either {key_of[attribute]} or {given}, not both",
                                    key=f"{where}.{given}")
            factor = schema.SCALE.check(f"{where}.{given}", value)
            changes[attribute] = float(getattr(base, attribute)) * factor
            try:
                native[attribute].check(attribute, changes[attribute])
            except FieldError:
                raise ScenarioError(f"{where}.{given} = {factor!r} gives {attribute} = {changes[attribute]:g}, "
                                    f"outside its allowed range {native[attribute].range_text()}",
                                    key=f"{where}.{given}") from None
        elif given in old_names:  # 0.1 name: the value is in the field's own (SI) unit
            if old_names[given] in table:
                raise ScenarioError(f"{where}: give either {old_names[given]} or its deprecated name {given}, "
                                    "not both", key=f"{where}.{given}")
            notes.append(f"{where}.{given} is deprecated; use {where}.{old_names[given]} (in "
                         f"{keys[old_names[given]].spec.unit})")
            changes[given] = native[given].check(f"{where}.{given}", value)
        else:
            changes[keys[given].attribute] = float(keys[given].read(where, value))
    try:
        return base.replace(**changes)
    except ValueError as exc:  # a cross-field check of TwinParams
        raise ScenarioError(f"{where}: {exc}", key=f"{where}.{getattr(exc, 'field', '')}") from None


def _changes(nominal: TwinParams, plant: TwinParams) -> dict[str, float]:
    return {f.name: getattr(plant, f.name) for f in dataclasses.fields(TwinParams)
            if getattr(plant, f.name) != getattr(nominal, f.name)}


# ---- [reference] ----

def _reference(table: Mapping[str, Any], notes: list[str]) -> tuple[str, dict[str, Any]]:
    kinds = tuple(REFERENCES)
    if "kind" not in table:
        raise ScenarioError(f"reference.kind is missing; allowed values: {', '.join(kinds)}", key="reference.kind")
    kind = Choice(kinds).check("reference.kind", table["kind"])
    options = {}
    renames = DEPRECATED_OPTIONS.get(kind, {})
    for name, value in table.items():
        if name == "kind":
            continue
        if name in renames:
            notes.append(f"reference.{name} is deprecated; use reference.{renames[name]}")
            if renames[name] in table:
                raise ScenarioError(f"reference: give either {renames[name]} or its deprecated name {name}, not both")
            name = renames[name]
        options[name] = value
    allowed = tuple(schema.reference_keys(kind))
    _reject_unknown(f"reference (kind {kind!r})", options, ("kind",) + allowed)
    return kind, options


# ---- [sensors] ----

def _sensors(table: Mapping[str, Any]) -> tuple[SensorSpec, dict[str, Any]]:
    _reject_unknown("sensors", table, tuple(schema.SENSOR_KEYS))
    settings = {k: schema.SENSOR_KEYS[k].spec.check(f"sensors.{k}", v) for k, v in table.items()}
    spec = SensorSpec.realistic() if settings.get("preset") == "realistic" else SensorSpec.ideal()
    for toml, value in settings.items():
        key = schema.SENSOR_KEYS[toml]
        if toml == "preset":
            continue
        channel, attribute = key.attribute.split(".")
        channels = ("knee", "knee_velocity", "hip", "cable_forces", "pressures_bar") if channel == "*" else (channel,)
        for name in channels:
            spec = _replace_channel(spec, name, **{attribute: key.to_attribute(value)})
    return spec, settings


def _replace_channel(spec: SensorSpec, channel: str, **changes: float) -> SensorSpec:
    current: ChannelSpec = getattr(spec, channel)
    return dataclasses.replace(spec, **{channel: dataclasses.replace(current, **changes)})


# ---- [patient], [[disturbance]] ----

def _patient(table: Mapping[str, Any]) -> tuple[Any, ...]:
    """A PatientKnee from the [patient] table (none if the table is absent)."""
    if not table:
        return ()
    values = _read("patient", table, schema.PATIENT_KEYS)
    spastic = {k: values.pop(f"{k}") for k in ("gain", "threshold") if k in values}
    spasticity = None
    if spastic.get("gain", 0.0) > 0.0:
        spasticity = schema.DISTURBANCE_CLASSES["spasticity"](**spastic)
    try:
        return (PatientKnee(**values, spasticity=spasticity),)
    except FieldError as exc:
        raise ScenarioError(f"patient: {exc}", key=f"patient.{exc.field}") from None


def _disturbances(entries: Any) -> tuple[Any, ...]:
    if isinstance(entries, dict):
        entries = [entries]
    if not isinstance(entries, list):
        raise ScenarioError(f"disturbance must be an array of tables ([[disturbance]]), got {entries!r}",
                            key="disturbance")
    return tuple(_disturbance(f"disturbance[{k}]", entry) for k, entry in enumerate(entries))


def _disturbance(where: str, entry: Any) -> Any:
    if not isinstance(entry, dict):
        raise ScenarioError(f"{where} must be a table, got {entry!r}", key=where)
    kinds = tuple(schema.DISTURBANCE_CLASSES)
    if "kind" not in entry:
        raise ScenarioError(f"{where}.kind is missing; allowed values: {', '.join(kinds)}", key=f"{where}.kind")
    kind = Choice(kinds).check(f"{where}.kind", entry["kind"])
    keys = schema.disturbance_keys(kind)
    values = _read(f"{where} (kind {kind!r})", {k: v for k, v in entry.items() if k != "kind"}, keys)
    for key in keys.values():
        if key.required and key.attribute not in values:
            raise ScenarioError(f"{where}.{key.toml} is missing; it is required for kind {kind!r} "
                                f"(range {key.spec.range_text()})", key=f"{where}.{key.toml}")
    try:
        return schema.DISTURBANCE_CLASSES[kind](**values)
    except FieldError as exc:
        raise ScenarioError(f"{where}: {exc}", key=f"{where}.{exc.field}") from None


# ---- [controller] ----

def _controller_options(table: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    controllers = tuple(CONTROLLERS)
    common = {k: v for k, v in table.items() if not isinstance(v, dict)}
    specific = {k: v for k, v in table.items() if isinstance(v, dict)}
    _reject_unknown("controller", specific, controllers)
    merged = {}
    for name in controllers:
        allowed = tuple(controller_options(name))
        _reject_unknown(f"controller (common to every controller, checked for {name})", common, allowed)
        _reject_unknown(f"controller.{name}", specific.get(name, {}), allowed)
        merged[name] = {**common, **specific.get(name, {})}
    return merged


# ---- the components a scenario names ----

def make_reference(scenario: Scenario) -> Any:
    """The scenario's reference object (``sample(t)``, ``hip``, ``duration``)."""
    try:
        return make_named_reference(scenario.reference_kind, **scenario.reference_options)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"reference (kind {scenario.reference_kind!r}): {exc}",
                            key=f"reference.{getattr(exc, 'field', '')}") from None


def make_controller(scenario: Scenario, name: str) -> Any:
    """Controller `name` built on the scenario's nominal model with its options."""
    try:
        return make_named_controller(name, nominal=scenario.nominal, **scenario.options_for(name))
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"controller.{name}: {exc}", key=f"controller.{name}") from None


def check_buildable(scenario: Scenario) -> None:
    """Build the reference and every listed controller once (raises ScenarioError)."""
    make_reference(scenario)
    for name in scenario.run.controllers:
        make_controller(scenario, name)


#: 0.1 names of this module that moved to :mod:`hurex_mj.sim.build` (aliases until 0.3).
_MOVED_TO_BUILD = ("Setup", "build", "run_scenario", "run_duration")


def __getattr__(name: str) -> Any:
    if name in _MOVED_TO_BUILD:
        from hurex_mj.sim import build  # deferred: build imports this module

        return getattr(build, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["Scenario", "ScenarioError", "RunSettings", "TOP_LEVEL_KEYS", "shipped_scenarios", "resolve",
           "load_scenario", "parse", "tagged", "make_reference", "make_controller", "check_buildable"]
