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

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from hurex_mj.controllers import make_controller as make_named_controller
from hurex_mj.core.fields import Choice, FieldError, InputError, MissingInput, Text, declared, range_text
from hurex_mj.core.resources import scenario_dir
from hurex_mj.core.suggest import did_you_mean
from hurex_mj.core.units import LONGEST_RUN_S
from hurex_mj.physics.params import TwinParams
from hurex_mj.physics.statics import DEFAULT_MEAN_FORCE_N, cable_torque_limits, holding_pressures_bar
from hurex_mj.plant.patient import PatientKnee
from hurex_mj.plant.sensors import SensorSpec
from hurex_mj.sim import schema, tables
from hurex_mj.sim.schema import RunSettings
from hurex_mj.sim.supervisor import SafetySettings
from hurex_mj.sim.tables import ScenarioError
from hurex_mj.tasks.references import make_reference as make_named_reference

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

TOP_LEVEL_KEYS = ("name", "description", "figure", "tags", "order", "reference", "nominal", "plant", "sensors", "valves",
                  "patient", "disturbance", "faults", "safety", "run", "controller")


#: The shipped fault set's folder under the scenario folder (one scenario per fault).
FAULT_FOLDER = "faults"


def _error(exc: FieldError) -> ScenarioError:
    return ScenarioError(str(exc), key=exc.field)


@dataclass(frozen=True)
class Scenario:
    """One validated scenario. Mapping fields are read-only by convention (plain dicts so
    the object pickles for worker processes)."""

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
    order: int = schema.DEFAULT_ORDER
    #: The plant's PMA law (``[plant] muscle``): "eq10" or "physical".
    muscle: str = "eq10"
    faults: tuple[Any, ...] = ()
    safety: SafetySettings = field(default_factory=SafetySettings)

    def options_for(self, controller: str) -> dict[str, Any]:
        """Controller options: the [controller] table's common keys, then [controller.<name>]."""
        return dict(self.controller_options.get(controller, {}))

    @property
    def set_name(self) -> str:
        """"paper" for a scenario tagged `paper`, "faults" for one tagged `faults`, else
        "extended" (beyond the paper)."""
        return "paper" if "paper" in self.tags else ("faults" if "faults" in self.tags else "extended")

    @property
    def role(self) -> str | None:
        """Its role in the paper's targets: the first of its tags in :data:`schema.ROLES`."""
        return next((t for t in schema.ROLES if t in self.tags), None)


# ---- locating and loading ----

def shipped_scenarios() -> list[Path]:
    """The scenario files shipped with the package, sorted by name (the fault set of
    ``faults/`` after the others)."""
    return sorted(scenario_dir().glob("*.toml")) + sorted((scenario_dir() / FAULT_FOLDER).glob("*.toml"))


def tagged(tag: str) -> list[Scenario]:
    """The shipped scenarios carrying `tag` (as dm_control's ``suite.TAGS``), in role order
    (:data:`schema.ROLES`), then by their `order` key, then by name."""
    Choice(tuple(schema.TAGS)).check("tag", tag)
    found = [s for s in (load_scenario(p, check_components=False) for p in shipped_scenarios()) if tag in s.tags]
    rank = {role: k for k, role in enumerate(schema.ROLES)}
    return sorted(found, key=lambda s: (rank.get(s.role, len(rank)), s.order, s.name))


def resolve(spec: str | Path) -> Path:
    """The file of a scenario given by path or by name (file stem of a shipped scenario)."""
    path = Path(spec)
    if path.is_file():
        return path
    looks_like_path = path.suffix == ".toml" or len(path.parts) > 1
    if len(path.parts) == 1:
        for folder in (scenario_dir(), scenario_dir() / FAULT_FOLDER):
            shipped = folder / (path.name if path.suffix == ".toml" else f"{path.name}.toml")
            if shipped.is_file():
                return shipped
    names = [p.stem for p in shipped_scenarios()]
    what = f"scenario file {spec}" if looks_like_path else f"scenario {str(spec)!r}"  # a Path's repr is no name
    hint = "" if looks_like_path else did_you_mean(path.stem, names, n=3)
    raise MissingInput(f"{what} not found{hint}: give a path to a .toml file or a shipped name "
                       f"(`hurex-mj scenarios` lists the {len(names)})")


def load_scenario(spec: str | Path, *, check_components: bool = True) -> Scenario:
    """Load and validate a scenario by name or path.

    With `check_components` the reference and every listed controller are also built once,
    so their own option errors surface now, with the file and key, not mid-run.
    """
    path = resolve(spec)
    try:
        text = path.read_text(encoding="utf-8-sig")  # an editor's byte-order mark is no TOML error
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"not UTF-8 text (byte {exc.start}): a scenario is a TOML text file", source=path) from None
    except OSError as exc:
        raise ScenarioError(f"cannot be read: {exc.strerror or exc}", source=path) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"not valid TOML: {exc}", source=path) from None
    except RecursionError:
        raise ScenarioError("not a scenario: nested too deeply for a TOML parser", source=path) from None
    try:
        scenario = parse(data, name=path.stem, source=path, text=text)
        if check_components:
            check_buildable(scenario)
    except ScenarioError as exc:
        raise exc.in_file(path) from None
    return scenario


def _scenario_name(data: Mapping[str, Any], from_file: str) -> str:
    """The ``name`` key, else the file's name; a file name that is no scenario name says so
    (the file has no ``name`` key to blame)."""
    if "name" in data:
        return schema.NAME.check("name", data["name"])
    try:
        return schema.NAME.check("name", from_file)
    except FieldError as exc:
        raise FieldError("name", from_file, exc.allowed,
                         f"the scenario's name comes from its file name, {from_file!r}, which is not allowed "
                         f"({exc.allowed}): rename the file or set name = \"...\" at the top of it") from None


def parse(data: Mapping[str, Any], *, name: str = "scenario", source: Path | None = None, text: str = "") -> Scenario:
    """Validate a scenario given as a mapping (parsed TOML). Errors name the key, not the file."""
    tables.reject_unknown("top level", data, TOP_LEVEL_KEYS)
    try:
        nominal = tables.params_table("nominal", tables.table(data, "nominal"), TwinParams())
        plant_table = dict(tables.table(data, "plant"))
        muscle = schema.MUSCLE_KEY.read("plant", plant_table.pop("muscle", "eq10"))
        plant = tables.params_table("plant", plant_table, nominal)
        kind, options = tables.reference_table(tables.table(data, "reference", required=True))
        sensors, sensor_settings = tables.sensors_table(tables.table(data, "sensors"))
        valves = tables.read_keys("valves", tables.table(data, "valves"), schema.VALVE_KEYS)
        run = RunSettings(**tables.read_keys("run", tables.table(data, "run"), schema.run_keys()))
        return Scenario(
            name=_scenario_name(data, name),
            description=Text().check("description", data.get("description", "")),
            figure=Text().check("figure", data.get("figure", "")),
            tags=tables.tags_value(data.get("tags", [])),
            order=schema.ORDER.check("order", data.get("order", schema.DEFAULT_ORDER)),
            reference_kind=kind, reference_options=options, nominal=nominal, plant=plant,
            plant_changes=tables.plant_changes(nominal, plant), sensors=sensors, sensor_settings=sensor_settings,
            valve_area_scale=valves.get("area_scale", (1.0, 1.0)), valve_leak_area=valves.get("leak_area", (0.0, 0.0)),
            disturbances=tables.patient_table(data) + tables.disturbance_tables(data.get("disturbance", [])), run=run,
            controller_options=tables.controller_table(tables.table(data, "controller")),
            faults=tables.fault_tables(data.get("faults", [])), safety=tables.safety_table(tables.table(data, "safety")),
            source=source, text=text, muscle=muscle)
    except FieldError as exc:
        raise _error(exc) from None


# ---- the components a scenario names ----

def make_reference(scenario: Scenario) -> Any:
    """The scenario's reference object (``sample(t)``, ``hip``, ``duration``)."""
    try:
        return make_named_reference(scenario.reference_kind, **scenario.reference_options)
    except InputError as exc:
        raise ScenarioError(f"reference (kind {scenario.reference_kind!r}): {exc}",
                            key=f"reference.{getattr(exc, 'field', '')}") from None


def make_controller(scenario: Scenario, name: str) -> Any:
    """Controller `name` built on the scenario's nominal model with its options."""
    try:
        return make_named_controller(name, nominal=scenario.nominal, **scenario.options_for(name))
    except InputError as exc:
        raise ScenarioError(f"controller.{name}: {exc}", key=f"controller.{name}") from None


def run_duration(scenario: Scenario, reference: Any = None, override: float | None = None) -> float:
    """Run length, s: `override`, else [run] duration_s, else the reference's hint, else 60 s."""
    if override is not None:
        return float(schema.DURATION.check("duration", override))
    if scenario.run.duration_s is not None:
        return float(scenario.run.duration_s)
    hint = getattr(reference, "duration", None)
    if isinstance(hint, (int, float)) and math.isfinite(hint) and hint > 0:
        return float(hint)
    return schema.DEFAULT_DURATION_S


def initial_mean_force(scenario: Scenario, controller_name: str) -> float:
    """Mean cable tension of the run's initial rest state, N (see the module docstring)."""
    if scenario.run.initial_mean_force_n is not None:
        return float(scenario.run.initial_mean_force_n)
    options = scenario.options_for(controller_name)
    if "cocontraction_force" in options:
        return float(options["cocontraction_force"])
    return DEFAULT_MEAN_FORCE_N


def check_buildable(scenario: Scenario) -> None:
    """Build the reference and every listed controller once, and check what a run of them
    needs: the plant's timestep divides each controller's period, the run lasts at least
    one tick and at most the longest run, and the supply can hold the initial rest state
    (raises ScenarioError naming the key)."""
    reference = make_reference(scenario)
    duration = run_duration(scenario, reference)
    where = "run.duration_s" if scenario.run.duration_s is not None else f"reference (kind {scenario.reference_kind!r})"
    if duration > LONGEST_RUN_S:
        raise ScenarioError(f"{where}: the run would last {duration:g} s, longer than the longest run, "
                            f"{LONGEST_RUN_S:g} s; set [run] duration_s", key=where)
    for k, fault in enumerate(scenario.faults):
        if fault.start >= duration:
            raise ScenarioError(f"faults[{k}].start_s = {fault.start:g} s is outside the allowed range "
                                f"[0, {duration:g}) s: the run lasts {duration:g} s", key=f"faults[{k}].start_s")
    for k, disturbance in enumerate(scenario.disturbances):
        begins = getattr(disturbance, "start", None)
        if begins is not None and begins >= duration:
            raise ScenarioError(f"disturbance[{k}].start_s = {begins:g} s is outside the allowed range "
                                f"[0, {duration:g}) s: the run lasts {duration:g} s, so it would never act",
                                key=f"disturbance[{k}].start_s")
    start = reference.sample(0.0)
    patients = [d for d in scenario.disturbances if isinstance(d, PatientKnee)]
    if patients:
        # every 10 ms controller tick (at most 20,000 points): a coarser grid can miss a phase
        times = np.linspace(0.0, duration, min(20_000, int(duration / 0.01) + 1))
        path = [(s.angle, s.hip_angle) for s in (reference.sample(float(t)) for t in times)]
        for patient in patients:
            _check_patient(scenario.plant, patient, path)
    for name in scenario.run.controllers:
        controller = make_controller(scenario, name)
        _check_rest_state(scenario, start.angle, start.hip_angle, initial_mean_force(scenario, name))
        period = controller.sample_time
        try:
            scenario.plant.steps_in(period, f"the {name} controller's period")
        except FieldError as exc:
            raise ScenarioError(f"plant.timestep_s: {exc}", key="plant.timestep_s") from None
        if round(duration / period) < 1:
            raise ScenarioError(f"{where}: the run lasts {duration:g} s, less than one {period:g} s tick of the {name} "
                                f"controller", key=where)


def _check_patient(plant: TwinParams, patient: PatientKnee, path: list[tuple[float, float]]) -> None:
    """ScenarioError when, somewhere on the reference's path of (knee, hip) angles, the
    patient's passive knee torque with gravity needs more than the device can hold there
    with a PMA at the supply: no controller can keep such a knee on the path, and with
    the strongest patients it is pushed through the device's end stop."""
    for knee, hip in path:
        low, high = cable_torque_limits(plant, knee)
        patient_torque = patient.passive_torque(knee, 0.0)
        needed = patient.cable_torque_needed(plant, knee, hip)
        if not low <= needed <= high:
            raise ScenarioError(
                f"patient: at the reference's knee angle of {math.degrees(knee):.0f} deg the patient's passive "
                f"torque ({patient_torque:.1f} N m, + = flexion) with gravity needs {needed:.1f} N m from the cables, "
                f"beyond the {low:.1f} to {high:.1f} N m the device can hold there (a PMA at the supply pressure): "
                "lower stiffness_nm_per_rad or move rest_angle_deg", key="patient")


def _check_rest_state(scenario: Scenario, knee: float, hip: float, mean_force: float) -> None:
    """ScenarioError when the plant's supply cannot hold the initial rest state (eq 10):
    the twin would start with the cables slack, a dead device."""
    plant = scenario.plant
    try:
        rest = [float(p) for p in holding_pressures_bar(plant, knee, hip, mean_force, scenario.muscle)]
    except InputError as exc:
        raise ScenarioError(f"run.initial_mean_force_n: {exc}", key="run.initial_mean_force_n") from None
    needed = max(rest)
    if needed > plant.supply_pressure_bar:
        raise ScenarioError(
            f"plant.supply_pressure_bar = {plant.supply_pressure_bar:g} bar cannot hold the initial rest state: "
            f"{mean_force:g} N of mean cable tension at the reference's first angle needs {needed:.2f} bar; "
            "raise the supply or lower the co-contraction ([run] initial_mean_force_n, cocontraction_force)",
            key="plant.supply_pressure_bar")
    if scenario.safety.enabled:
        _check_safety_at_rest(scenario.safety, knee, rest, mean_force)


def _check_safety_at_rest(safety: SafetySettings, knee: float, rest: list[float], mean_force: float) -> None:
    """ScenarioError for [safety] settings that act on the device at rest: a supervisor
    tripped at 0 s latches a safe state before anything happened and, once latched, masks
    what a later fault would trip. The rest state is the plant's (eq 10) holding the
    reference's first angle at the run's initial mean cable tension."""
    ceiling, headroom = safety.pressure_ceiling, safety.ceiling_headroom
    k = int(rest[1] > rest[0])
    lowest = rest[k] + headroom  # no inlet opens within the headroom below the ceiling
    if not ceiling > lowest:
        allowed = range_text(lowest, declared(safety)["pressure_ceiling"].high, "bar", low_open=True)
        raise ScenarioError(
            f"safety.pressure_ceiling_bar = {ceiling:g} bar is outside the allowed range {allowed}: the "
            f"plant's rest state (the reference's first angle, {math.degrees(knee):.1f} deg, held at {mean_force:g} N "
            f"of mean cable tension) has {rest[k]:.4g} bar in the {('flexor', 'extensor')[k]} PMA, and no inlet opens "
            f"within ceiling_headroom_bar = {headroom:g} bar below the ceiling, so it would trip or clamp at rest",
            key="safety.pressure_ceiling_bar")
    if not safety.knee_min <= knee <= safety.knee_max:
        key = "safety.knee_min_deg" if knee < safety.knee_min else "safety.knee_max_deg"
        raise ScenarioError(
            f"{key} = {math.degrees(safety.knee_min if knee < safety.knee_min else safety.knee_max):g} deg puts the "
            f"reference's first angle, {math.degrees(knee):g} deg, where the run starts at rest, outside the soft "
            "knee limits: the supervisor would trip at 0 s", key=key)


__all__ = ["Scenario", "ScenarioError", "RunSettings", "TOP_LEVEL_KEYS", "shipped_scenarios", "resolve",
           "load_scenario", "parse", "tagged", "make_reference", "make_controller", "check_buildable"]
