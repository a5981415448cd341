"""The scenario schema: every TOML key, derived from the declarations of the objects it sets.

No range is written here twice: a key of ``[plant]`` is a :class:`~hurex_mj.physics.params.TwinParams`
field, one of ``[patient]`` a :class:`~hurex_mj.plant.patient.PatientKnee` field, one of a
``[[disturbance]]`` a field of its load class, and so on; this module only names them in
the file's units. The one suffix rule: a key with a physical unit ends in that unit
(``_s``, ``_deg``, ``_nm``, ``_kg`` ... see :data:`SUFFIXES`), and angles and angular
speeds are written in degrees in files (rad in the objects). A key renamed by that rule is
in :data:`RENAMED_KEYS`, so that its 0.1 name is an error naming the new key.
:func:`schema_markdown` renders the tables of ``scenarios/README.md``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable

from hurex_mj.controllers import CONTROLLERS, controller_fields
from hurex_mj.core import units
from hurex_mj.core.fields import (
    Choice,
    Field,
    Names,
    Pair,
    Spec,
    Text,
    declared,
    declared_docs,
    defaults,
    format_default,
    spec_table,
)
from hurex_mj.physics.muscle_laws import MUSCLE_LAWS
from hurex_mj.physics.params import TwinParams
from hurex_mj.physics.statics import MEAN_FORCE
from hurex_mj.plant import disturbances, faults
from hurex_mj.plant.layout import BACKENDS
from hurex_mj.plant.patient import PatientKnee
from hurex_mj.plant.valves import ProportionalValves
from hurex_mj.sim.supervisor import SAFE_STATE_BY_CAUSE, SafetySettings
from hurex_mj.tasks.references import REFERENCES, reference_defaults, reference_options

#: Unit of a declared field -> (the key's suffix, factor from the field's unit to the key's).
SUFFIXES: dict[str, tuple[str, float]] = {
    "rad": ("deg", 180.0 / math.pi), "rad/s": ("deg_s", 180.0 / math.pi), "deg": ("deg", 1.0),
    "deg/s": ("deg_s", 1.0), "s": ("s", 1.0), "Hz": ("hz", 1.0), "N": ("n", 1.0), "N m": ("nm", 1.0),
    "N m/rad": ("nm_per_rad", 1.0), "N m s/rad": ("nm_s_per_rad", 1.0), "kg": ("kg", 1.0), "m": ("m", 1.0),
    "m^2": ("m2", 1.0), "m/s^2": ("m_s2", 1.0), "bar gauge": ("bar", 1.0), "bar": ("bar", 1.0),
    "Pa abs": ("pa", 1.0), "K": ("k", 1.0), "J/(kg K)": ("j_per_kg_k", 1.0),
}

#: Scenario name: a plain folder name (it names the run's output folder).
NAME = Text(r"[A-Za-z0-9][A-Za-z0-9_-]{0,63}", "letters, digits, '_' and '-', starting with a letter or digit, "
            "at most 64 characters (it names the output folder; no '.', so it never names an output file)")
#: Tags a scenario file may carry, as dm_control tags its tasks.
TAGS: dict[str, str] = {
    "paper": "in the paper set (`hurex-mj paper --set paper`)",
    "extended": "in the extended set, beyond the paper (`--set extended`)",
    "nominal": "paper set: the nominal run the other targets compare with",
    "noise": "paper set: the sensor-noise run",
    "robustness": "paper set: a modelling error (the FF+PID RMSE target applies)",
    "disturbance": "paper set: an external torque",
    "faults": "in the fault set (`--set faults`, `scenarios/faults/`): one fault each, with the supervisor",
}
#: The tags that give a paper-set scenario its role in the targets, in report order.
ROLES = ("nominal", "noise", "robustness", "disturbance")
#: A scenario's place in its set's tables: by role, then by this, then by name.
ORDER = Field("", 0, 1000, "ties by name", integer=True)
DEFAULT_ORDER = 500
#: [plant] / [nominal] factor of the nominal value.
SCALE = Field("x nominal", 0.0, 10.0, "chosen: up to ten times the nominal value", low_open=True)
#: [run] duration_s: at least one 10 ms controller tick, an hour at most.
DURATION = Field("s", 0.01, units.LONGEST_RUN_S, "at least one 10 ms controller tick; at most the longest run")
SEED = Field("", 0, 2 ** 32 - 1, "numpy.random.Generator seeds", integer=True)
DEFAULT_DURATION_S = 60.0
#: The controllers a scenario runs when its [run] table names none: the paper's two.
DEFAULT_CONTROLLERS = ("pid", "ff_pid")


@dataclass(frozen=True)
class Key:
    """One scenario key: the TOML name, the attribute it sets, its spec in the file's unit,
    the conversion to the attribute's unit, its default (file unit) and meaning."""

    toml: str
    attribute: str
    spec: Spec
    default: Any = None
    doc: str = ""
    required: bool = False
    to_attribute: Callable[[Any], Any] | None = None

    def read(self, where: str, value: Any) -> Any:
        """The checked value, in the attribute's unit."""
        checked = self.spec.check(f"{where}.{self.toml}" if where else self.toml, value)
        return self.to_attribute(checked) if self.to_attribute is not None else checked


def _to_rad(value: float) -> float:
    return float(units.rad(value))


def key_for(name: str, spec: Spec, default: Any = None, doc: str = "", required: bool = False,
            prefix: str = "") -> Key:
    """The key of a declared field under the suffix rule (degrees for rad and rad/s)."""
    unit = getattr(spec, "unit", "")
    suffix, factor = SUFFIXES.get(unit, ("", 1.0))
    toml = prefix + name
    if suffix and not toml.endswith("_" + suffix):
        toml = f"{toml}_{suffix}"
    if factor == 1.0:
        return Key(toml, name, spec, default, doc, required)
    if isinstance(spec, Pair):
        raise TypeError(f"{name}: pairs in converted units are not supported")
    shown = None if default is None else (default * factor if math.isfinite(default) else default)
    return Key(toml, name, spec.scaled(factor, suffix.replace("_", "/")), shown, doc, required, _to_rad)


def keys_of(cls: Any, *, exclude: tuple[str, ...] = (), prefix: str = "",
            required: tuple[str, ...] = ()) -> dict[str, Key]:
    """TOML key -> Key for every declared field of the dataclass `cls`."""
    docs = declared_docs(cls)
    values = defaults(cls)
    result = {}
    for name, spec in declared(cls).items():
        if name in exclude:
            continue
        key = key_for(name, spec, values[name], docs[name], name in required, prefix)
        result[key.toml] = key
    return result


# ---- the tables ----

SENSOR_PRESETS = ("ideal", "realistic")
SENSOR_KEYS: dict[str, Key] = {k.toml: k for k in (
    Key("preset", "preset", Choice(SENSOR_PRESETS), "ideal", "starting point (`SensorSpec.ideal()` / `.realistic()`); "
        "the keys below override it"),
    Key("knee_noise_deg", "knee.noise_std", Field("deg", 0.0, 10.0, "chosen"), 0.0,
        "Gaussian noise (1 sigma) of the knee position sensor", to_attribute=_to_rad),
    Key("knee_velocity_noise_deg_s", "knee_velocity.noise_std", Field("deg/s", 0.0, 100.0, "chosen"), 0.0,
        "of the knee velocity channel", to_attribute=_to_rad),
    Key("hip_noise_deg", "hip.noise_std", Field("deg", 0.0, 10.0, "chosen"), 0.0, "of the hip encoder",
        to_attribute=_to_rad),
    Key("cable_force_noise_n", "cable_forces.noise_std", Field("N", 0.0, 100.0, "chosen"), 0.0, "of each load cell",
        to_attribute=float),
    Key("pressure_noise_bar", "pressures_bar.noise_std", Field("bar", 0.0, 1.0, "chosen"), 0.0,
        "of each pressure sensor", to_attribute=float),
    Key("knee_resolution_deg", "knee.resolution", Field("deg", 0.0, 5.0, "chosen"), 0.0,
        "quantisation step of the knee encoder (0 = none)", to_attribute=_to_rad),
    Key("delay_s", "*.delay", Field("s", 0.0, 0.1, "chosen: up to ten controller ticks"), 0.0,
        "pure delay of every channel", to_attribute=float),
)}

VALVE_KEYS = keys_of(ProportionalValves, exclude=("max_area",))

PATIENT_KEYS = {**keys_of(PatientKnee), **keys_of(disturbances.Spasticity, prefix="spasticity_")}
# In [patient] the catch is optional: a gain of 0 (the default) adds none.
PATIENT_KEYS["spasticity_gain_nm_s_per_rad"] = dataclasses.replace(
    PATIENT_KEYS["spasticity_gain_nm_s_per_rad"], default=0.0,
    doc="spastic catch: viscous gain above the threshold speed (0 = none; Lance 1980)")

#: [[disturbance]] kind -> its load class.
DISTURBANCE_CLASSES: dict[str, type] = {
    "torque_pulse": disturbances.TorquePulse, "constant_torque": disturbances.ConstantTorque,
    "sine_torque": disturbances.SineTorque, "spasticity": disturbances.Spasticity,
}


def disturbance_keys(kind: str) -> dict[str, Key]:
    cls = DISTURBANCE_CLASSES[kind]
    return keys_of(cls, required=tuple(n for n, v in defaults(cls).items() if v is None))


def fault_keys(kind: str) -> dict[str, Key]:
    """The keys of one [[faults]] kind (start_s, end_s and its own)."""
    cls = faults.FAULT_CLASSES[kind]
    return keys_of(cls, required=tuple(n for n, v in defaults(cls).items() if v is None))


SAFETY_KEYS = keys_of(SafetySettings)


@dataclass(frozen=True)
class RunSettings:
    """[run]: duration (None = the reference's hint or 60 s), noise seed, controllers to run,
    mean cable tension of the initial rest state (None = the controllers' co-contraction)."""

    duration_s: float | None = None
    seed: int = 0
    controllers: tuple[str, ...] = DEFAULT_CONTROLLERS
    initial_mean_force_n: float | None = None
    backend: str = "native"


#: [plant] muscle: the PMA law of the twin.
class RegisteredMuscle:
    """A muscle law's name: one of the registry's (:data:`hurex_mj.physics.muscle_laws.MUSCLE_LAWS`)
    when the value is checked, so a law registered later is accepted."""

    source = ""

    @property
    def choices(self) -> tuple[str, ...]:
        return tuple(MUSCLE_LAWS)

    def check(self, name: str, value: Any) -> str:
        return Choice(self.choices).check(name, value)

    def describe(self) -> str:
        return Choice(self.choices).describe()


MUSCLE_KEY = Key("muscle", "muscle", RegisteredMuscle(), "eq10",
                 "the plant's PMA law: " + " or ".join(f"`{law.name}` ({law.description})"
                                                       for law in MUSCLE_LAWS.values()))


def run_keys() -> dict[str, Key]:
    names = tuple(CONTROLLERS)
    return {k.toml: k for k in (
        Key("duration_s", "duration_s", DURATION, None, "run length (default: the reference's duration, else "
            f"{DEFAULT_DURATION_S:g} s); `--duration` on the command line overrides it"),
        Key("seed", "seed", SEED, 0, "sensor-noise seed (the same for every controller)"),
        Key("controllers", "controllers", Names(names), tuple(c for c in DEFAULT_CONTROLLERS if c in names),
            "controllers `hurex-mj run` uses when `--controller` is not given"),
        Key("initial_mean_force_n", "initial_mean_force_n", MEAN_FORCE, None,
            "mean cable tension of the initial rest state (default: the controllers' `cocontraction_force`)"),
        Key("backend", "backend", Choice(BACKENDS), "native",
            "physics callbacks: `native` (numba-compiled) or `python` (the reference: the same results, slower); "
            "`--backend` on the command line overrides it"),
    )}


def param_keys() -> dict[str, Key]:
    """[nominal] / [plant]: every TwinParams field under the suffix rule."""
    docs = declared_docs(TwinParams)
    return {k.toml: k for k in (key_for(n, s, getattr(TwinParams(), n), docs[n]) for n, s in declared(TwinParams).items())}


#: [nominal] and [plant] keys of 0.1 (the bare TwinParams field, in the field's own unit) -> the key
#: they became in 0.2.
_RENAMED_PARAMS = {
    "shank_mass": "shank_mass_kg", "shank_length": "shank_length_m", "knee_friction": "knee_friction_nm_s_per_rad",
    "gravity": "gravity_m_s2", "thigh_mass": "thigh_mass_kg", "thigh_length": "thigh_length_m",
    "pulley_radius": "pulley_radius_m", "initial_contraction": "initial_contraction_m", "knee_limit": "knee_limit_deg",
    "valve_area_max": "valve_area_max_m2", "gas_constant": "gas_constant_j_per_kg_k", "temperature": "temperature_k",
    "timestep": "timestep_s",
}
#: The keys renamed in 0.2 by the suffix rule: table (for [reference], with its kind:
#: "reference.step") -> 0.1 name -> its key. The 0.1 names were read, with a warning, until
#: 0.3; now they are errors that name the new key (CHANGELOG.md). Not an alias: an old name
#: never loads.
RENAMED_KEYS: dict[str, dict[str, str]] = {
    "nominal": _RENAMED_PARAMS, "plant": _RENAMED_PARAMS,
    "reference.sine": {"period": "period_s"},
    "reference.step": {"rise_time": "rise_time_s", "start_time": "start_s", "hold": "hold_s"},
    "reference.chirp": {"start_frequency": "start_frequency_hz", "end_frequency": "end_frequency_hz",
                        "duration": "duration_s"},
    "reference.gait": {"stride_period": "stride_period_s"},
}


def reference_keys(kind: str) -> dict[str, Key]:
    values = reference_defaults(kind)
    docs = declared_docs(REFERENCES[kind])
    return {name: Key(name, name, spec, values[name], docs.get(name, "")) for name, spec in reference_options(kind).items()}


# ---- documentation ----

def _key_rows(keys: dict[str, Key]) -> list[tuple[str, Spec, Any, str]]:
    return [(k.toml, k.spec, "required" if k.required else k.default, k.doc) for k in keys.values()]


def _options_cell(keys: dict[str, Key]) -> str:
    parts = []
    for k in keys.values():
        unit = getattr(k.spec, "unit", "")
        allowed = k.spec.range_text(with_unit=False) if isinstance(k.spec, Field) else k.spec.describe()
        default = "required" if k.required else format_default(k.default)
        parts.append(f"`{k.toml}` ({unit + ', ' if unit and unit not in ('-', '') else ''}{allowed}; {default})")
    return ", ".join(parts)


def schema_markdown() -> str:
    """The generated tables of scenarios/README.md (between its schema markers)."""
    sections = ["### Top level", spec_table([
        ("name", NAME, "the file stem", "the scenario's name in outputs"),
        ("description", Text(), "", "one line, shown by `hurex-mj scenarios` and in REPORT.md"),
        ("figure", Text(), "", "what it reproduces (e.g. \"Figs 6-7\")"),
        ("tags", Names(tuple(TAGS)), (), "; ".join(f"`{t}`: {m}" for t, m in TAGS.items())),
        ("order", ORDER, DEFAULT_ORDER, "place in its set's tables and runs, after the role (lower first)"),
    ]), "Tables: `[reference]` (required), `[nominal]`, `[plant]`, `[sensors]`, `[valves]`, `[patient]`, "
        "`[[disturbance]]`, `[[faults]]`, `[safety]`, `[run]`, `[controller]`, below."]
    rows = ["| kind | options (unit, allowed; default) |", "|---|---|"]
    rows += [f"| `{kind}` | {_options_cell(reference_keys(kind))} |" for kind in REFERENCES]
    sections += ["### `[reference]`", "`kind` (required) selects the reference; every other key is an option of "
                 "that kind. Angles relative to the hanging position.", "\n".join(rows)]
    sections += ["### `[nominal]` and `[plant]`", "Every field of `hurex_mj.TwinParams` as an absolute value under "
                 "its unit-suffixed key, or as a factor of the nominal value, `<field>_scale` "
                 f"({SCALE.range_text()}), e.g. `knee_friction_scale = 1.5`; not both for one field. `[nominal]` "
                 "changes the model the controllers are built with; `[plant]` is applied on top and changes only "
                 "the twin (modelling error). "
                 "`[plant]` also takes `muscle`, the plant's PMA law (the controllers always assume eq 10):",
                 spec_table(_key_rows({MUSCLE_KEY.toml: MUSCLE_KEY})), spec_table(_key_rows(param_keys()))]
    sections += ["### `[sensors]`", spec_table(_key_rows(SENSOR_KEYS))]
    sections += ["### `[valves]`", spec_table(_key_rows(VALVE_KEYS))]
    sections += ["### `[patient]`", "A human knee inside the device, unknown to the controllers "
                 "(`hurex_mj.plant.patient.PatientKnee`; every default is a stated assumption). Absent table: no "
                 "patient. A spastic catch is added when `spasticity_gain_nm_s_per_rad` > 0.",
                 spec_table(_key_rows(PATIENT_KEYS))]
    rows = ["| kind | keys (unit, allowed; default) |", "|---|---|"]
    rows += [f"| `{kind}` | {_options_cell(disturbance_keys(kind))} |" for kind in DISTURBANCE_CLASSES]
    sections += ["### `[[disturbance]]`", "Each entry is one external knee torque (`hurex_mj.plant.disturbances`); "
                 "+ = flexion, so a spasm of the extensors is a negative peak.", "\n".join(rows)]
    rows = ["| kind | acts on | keys (unit, allowed; default) |", "|---|---|---|"]
    rows += [f"| `{kind}` | {cls.where} | {_options_cell(fault_keys(kind))} |" for kind, cls in faults.FAULT_CLASSES.items()]
    sections += ["### `[[faults]]`", "Each entry is one fault (`hurex_mj.plant.faults`), active from `start_s` until "
                 "`end_s` (default: never cleared); `pma` is `flexor` or `extensor`. Plant faults act inside the "
                 "physics (both callback backends), sensor faults on what the controller and the supervisor read, "
                 "controller faults on the controller's answer.", "\n".join(rows)]
    causes = ", ".join(f"`{c}` -> `{v}`" for c, v in SAFE_STATE_BY_CAUSE.items())
    sections += ["### `[safety]`", "The safety supervisor between the controller and the valves "
                 "(`hurex_mj.sim.supervisor`); on by default. The safe state of each cause (`safe_state = \"auto\"`): "
                 f"{causes}.", spec_table(_key_rows(SAFETY_KEYS))]
    sections += ["### `[run]`", spec_table(_key_rows(run_keys()))]
    rows = []
    for name in CONTROLLERS:
        for option, declaration in controller_fields(name).items():
            if not any(r[0] == option for r in rows):
                rows.append((option, declaration.metadata["spec"], declaration.default, declaration.metadata.get("doc", "")))
    sections += ["### `[controller]`", "Plain keys are options of every controller; a sub-table "
                 "`[controller.pid]` or `[controller.ff_pid]` holds options of one (they win over the plain keys). "
                 "The keys are the controllers' option names (`hurex_mj.controllers.controller_options`), "
                 "passed through unchanged; `hip_coupling`, `lead` and `eq10_coefficients` are `ff_pid` only.", spec_table(rows, "option")]
    return "\n\n".join(sections) + "\n"


__all__ = ["Key", "SUFFIXES", "NAME", "TAGS", "ROLES", "ORDER", "DEFAULT_ORDER", "SCALE", "DURATION", "SEED", "SENSOR_KEYS", "VALVE_KEYS",
           "PATIENT_KEYS", "DISTURBANCE_CLASSES", "RunSettings", "run_keys", "param_keys", "reference_keys",
           "disturbance_keys", "fault_keys", "SAFETY_KEYS", "RENAMED_KEYS", "schema_markdown", "key_for", "keys_of",
           "DEFAULT_DURATION_S"]
