"""Readers of the scenario tables: each checks one table against the schema and builds what it sets.

Used by :func:`hurex_mj.sim.scenario.parse`; every error is a :class:`ScenarioError`
naming the key as written.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Mapping, Sequence

from hurex_mj.controllers import CONTROLLERS, controller_options
from hurex_mj.core.fields import Choice, FieldError, InputError, Names, declared
from hurex_mj.core.suggest import did_you_mean
from hurex_mj.physics.params import TwinParams
from hurex_mj.plant.faults import FAULT_CLASSES
from hurex_mj.plant.patient import PatientKnee
from hurex_mj.plant.sensors import ChannelSpec, SensorSpec
from hurex_mj.sim import schema
from hurex_mj.sim.supervisor import SafetySettings
from hurex_mj.tasks.references import REFERENCES


class ScenarioError(InputError):
    """A scenario file is invalid. ``source`` is the file (None for a mapping), ``key`` the
    offending key as written (e.g. ``plant.shank_mass_kg``, None when not one key)."""

    def __init__(self, message: str, *, source: Path | None = None, key: str | None = None) -> None:
        super().__init__(f"{source}: {message}" if source is not None else message)
        self.source = source
        self.key = key
        self.reason = message

    def in_file(self, source: Path) -> "ScenarioError":
        return ScenarioError(self.reason, source=source, key=self.key)


def table(data: Mapping[str, Any], key: str, required: bool = False) -> dict[str, Any]:
    if key not in data:
        if required:
            raise ScenarioError(f"[{key}] is missing; it is required", key=key)
        return {}
    value = data[key]
    if not isinstance(value, dict):
        raise ScenarioError(f"{key} must be a table ([{key}]), got {value!r}", key=key)
    return value


def reject_unknown(where: str, table: Mapping[str, Any], allowed: Sequence[str], listing: str | None = None,
                   suggest: Sequence[str] | None = None) -> None:
    """Raise for the first key of `table` not in `allowed`, listing them (or `listing`) and
    the closest match among `suggest` (default: `allowed`)."""
    unknown = [k for k in table if k not in allowed]
    if unknown:
        hint = did_you_mean(unknown[0], suggest if suggest is not None else allowed)
        raise ScenarioError(f"{where}: unknown key {unknown[0]!r}{hint}; allowed keys: {listing or ', '.join(allowed)}",
                            key=f"{where}.{unknown[0]}")


def reject_renamed(where: str, table: Mapping[str, Any], renamed: Mapping[str, str],
                   units: Mapping[str, tuple[str, str]]) -> None:
    """Raise for the first key of `table` that is a 0.1 name in `renamed` (a table of
    :data:`schema.RENAMED_KEYS`), naming the key it became. `units`: new key -> (its unit,
    the 0.1 key's unit), to say when the value must be converted."""
    old = next((k for k in table if k in renamed), None)
    if old is None:
        return
    new = renamed[old]
    unit, old_unit = units.get(new, ("", ""))
    in_unit = f" (in {unit}, not {old_unit})" if unit != old_unit else (f" (in {unit})" if unit else "")
    raise ScenarioError(f"{where}.{old} was renamed to {where}.{new}{in_unit}; the 0.1 name is no longer read "
                        "since 0.3 (CHANGELOG.md)", key=f"{where}.{old}")


def read_keys(where: str, table: Mapping[str, Any], keys: Mapping[str, schema.Key]) -> dict[str, Any]:
    """Attribute -> checked value of every key of `table` (unknown keys rejected)."""
    reject_unknown(where, table, tuple(keys))
    return {keys[k].attribute: keys[k].read(where, v) for k, v in table.items()}


def tags_value(value: Any) -> tuple[str, ...]:
    return () if value == [] else Names(tuple(schema.TAGS)).check("tags", value)


# ---- [nominal] / [plant] ----

def params_table(where: str, table: Mapping[str, Any], base: TwinParams) -> TwinParams:
    keys = schema.param_keys()
    key_of = {k.attribute: toml for toml, k in keys.items()}
    scales = {f"{attribute}_scale": attribute for attribute in key_of}
    native = declared(TwinParams)
    reject_renamed(where, table, schema.RENAMED_KEYS[where],
                   {toml: (k.spec.unit, native[k.attribute].unit) for toml, k in keys.items()})
    listing = ", ".join(keys) + ", or <field>_scale (a factor of the nominal value) for any field: " + ", ".join(scales)
    reject_unknown(where, table, tuple(keys) + tuple(scales), listing)
    changes: dict[str, float] = {}
    for given, value in table.items():
        if given in scales:
            attribute = scales[given]
            if key_of[attribute] in table:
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
        else:
            changes[keys[given].attribute] = float(keys[given].read(where, value))
    try:
        return base.replace(**changes)
    except FieldError as exc:  # a cross-field check of TwinParams, in the field's own unit
        key = key_of.get(exc.field, exc.field)
        raise ScenarioError(f"{where}.{key}: {exc}", key=f"{where}.{key}") from None


def plant_changes(nominal: TwinParams, plant: TwinParams) -> dict[str, float]:
    return {f.name: getattr(plant, f.name) for f in dataclasses.fields(TwinParams)
            if getattr(plant, f.name) != getattr(nominal, f.name)}


# ---- [reference] ----

def reference_table(table: Mapping[str, Any]) -> tuple[str, dict[str, Any]]:
    kinds = tuple(REFERENCES)
    if "kind" not in table:
        raise ScenarioError(f"reference.kind is missing; allowed values: {', '.join(kinds)}", key="reference.kind")
    kind = Choice(kinds).check("reference.kind", table["kind"])
    options = {k: v for k, v in table.items() if k != "kind"}
    keys = schema.reference_keys(kind)
    reject_renamed("reference", options, schema.RENAMED_KEYS.get(f"reference.{kind}", {}),
                   {name: (getattr(k.spec, "unit", ""),) * 2 for name, k in keys.items()})
    reject_unknown(f"reference (kind {kind!r})", options, ("kind",) + tuple(keys))
    return kind, options


# ---- [sensors] ----

def sensors_table(table: Mapping[str, Any]) -> tuple[SensorSpec, dict[str, Any]]:
    reject_unknown("sensors", table, tuple(schema.SENSOR_KEYS))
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

def patient_table(data: Mapping[str, Any]) -> tuple[Any, ...]:
    """The scenario's PatientKnee: none without a [patient] table; an empty table is the
    default patient (every key has a default), not no patient."""
    if "patient" not in data:
        return ()
    values = read_keys("patient", table(data, "patient"), schema.PATIENT_KEYS)
    spastic = {k: values.pop(f"{k}") for k in ("gain", "threshold") if k in values}
    spasticity = None
    if spastic.get("gain", 0.0) > 0.0:
        spasticity = schema.DISTURBANCE_CLASSES["spasticity"](**spastic)
    try:
        return (PatientKnee(**values, spasticity=spasticity),)
    except FieldError as exc:
        raise ScenarioError(f"patient: {exc}", key=f"patient.{exc.field}") from None


def disturbance_tables(entries: Any) -> tuple[Any, ...]:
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
    values = read_keys(f"{where} (kind {kind!r})", {k: v for k, v in entry.items() if k != "kind"}, keys)
    for key in keys.values():
        if key.required and key.attribute not in values:
            raise ScenarioError(f"{where}.{key.toml} is missing; it is required for kind {kind!r} "
                                f"(range {key.spec.range_text()})", key=f"{where}.{key.toml}")
    try:
        return schema.DISTURBANCE_CLASSES[kind](**values)
    except FieldError as exc:
        raise ScenarioError(f"{where}: {exc}", key=f"{where}.{exc.field}") from None


# ---- [controller] ----

def controller_table(table: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    controllers = tuple(CONTROLLERS)
    common = {k: v for k, v in table.items() if not isinstance(v, dict)}
    specific = {k: v for k, v in table.items() if isinstance(v, dict)}
    reject_unknown("controller", specific, controllers)
    merged = {}
    for name in controllers:
        allowed = tuple(controller_options(name))
        reject_unknown(f"controller (common to every controller, checked for {name})", common, allowed)
        reject_unknown(f"controller.{name}", specific.get(name, {}), allowed)
        merged[name] = {**common, **specific.get(name, {})}
    return merged




# ---- [[faults]], [safety] ----

def fault_tables(entries: Any) -> tuple[Any, ...]:
    if isinstance(entries, dict):
        entries = [entries]
    if not isinstance(entries, list):
        raise ScenarioError(f"faults must be an array of tables ([[faults]]), got {entries!r}", key="faults")
    faults = tuple(_fault(f"faults[{k}]", entry) for k, entry in enumerate(entries))
    _reject_contradictions(faults)
    return faults


def _reject_contradictions(faults: tuple[Any, ...]) -> None:
    """Two faults that set one valve's stuck state two ways at once (stuck open and stuck
    closed over overlapping windows): only one could act, and the record would describe the other."""
    for i, a in enumerate(faults):
        for j in range(i + 1, len(faults)):
            b = faults[j]
            same_valve = (hasattr(a, "stuck_word") and hasattr(b, "stuck_word") and a.kind != b.kind
                          and (a.pma, a.valve) == (b.pma, b.valve))
            if same_valve and a.start < b.end and b.start < a.end:
                raise ScenarioError(f"faults[{i}] ({a.kind}) and faults[{j}] ({b.kind}) act on the {a.pma} {a.valve} "
                                    f"at once (from {max(a.start, b.start):g} s): a valve cannot be stuck open and "
                                    "closed; give them windows that do not overlap", key=f"faults[{j}]")


def _fault(where: str, entry: Any) -> Any:
    if not isinstance(entry, dict):
        raise ScenarioError(f"{where} must be a table, got {entry!r}", key=where)
    kinds = tuple(FAULT_CLASSES)
    if "kind" not in entry:
        raise ScenarioError(f"{where}.kind is missing; allowed values: {', '.join(kinds)}", key=f"{where}.kind")
    kind = Choice(kinds).check(f"{where}.kind", entry["kind"])
    keys = schema.fault_keys(kind)
    values = read_keys(f"{where} (kind {kind!r})", {k: v for k, v in entry.items() if k != "kind"}, keys)
    for key in keys.values():
        if key.required and key.attribute not in values:
            raise ScenarioError(f"{where}.{key.toml} is missing; it is required for kind {kind!r} "
                                f"({key.spec.describe()})", key=f"{where}.{key.toml}")
    try:
        return FAULT_CLASSES[kind](**values)
    except FieldError as exc:
        toml = next((k.toml for k in keys.values() if k.attribute == exc.field), exc.field)
        raise ScenarioError(f"{where}.{toml}: {exc}", key=f"{where}.{toml}") from None


def safety_table(table: Mapping[str, Any]) -> SafetySettings:
    values = read_keys("safety", table, schema.SAFETY_KEYS)
    try:
        settings = SafetySettings(**values)
    except FieldError as exc:
        raise ScenarioError(str(exc), key=exc.field) from None
    if not settings.knee_min < settings.knee_max:
        raise ScenarioError("safety.knee_min_deg must be below safety.knee_max_deg", key="safety.knee_min_deg")
    return settings
