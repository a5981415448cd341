"""Scenarios: declarative TOML files describing one experiment, and how to run them.

A scenario names a reference motion, the plant (the twin's parameters, possibly off the
nominal model the controllers are built with), the sensors, the valves, external knee
torques and run settings. ``load_scenario("nominal_sine")`` finds a shipped file by name
(file stem in :func:`hurex_mj.core.resources.scenario_dir`), ``load_scenario("my.toml")`` by
path. Every table rejects unknown keys (listing the allowed ones) and every value outside
its range (stating the range), always naming the file and the key; the errors are
:class:`ScenarioError`, a ``ValueError``.

Schema (full reference with every key, unit and range: ``scenarios/README.md``)::

    name = "nominal_sine"          # optional, default: the file stem
    description = "..."            # one line, shown by `hurex-mj scenarios`
    figure = "Figs 6-7"            # optional: what it reproduces

    [reference]                    # make_reference(kind, **options)
    kind = "sine"
    amplitude_deg = 10.0           # the other keys are the reference kind's options

    [nominal]                      # the model the controllers are built with (default: the paper's)
    [plant]                        # the twin: nominal with changes; any TwinParams field,
    shank_mass_scale = 1.5         # or <field>_scale relative to the nominal value

    [sensors]                      # preset = "ideal" | "realistic", then per-channel overrides
    knee_noise_deg = 0.5

    [valves]                       # area_scale = [flexor, extensor], leak_area_m2 = [.., ..]

    [[disturbance]]                # zero or more external knee torques (+ = flexion)
    kind = "torque_pulse"
    start_s = 30.0
    duration_s = 0.3
    peak_nm = -8.0
    shape = "half_sine"

    [run]
    duration_s = 60.0              # default: the reference's duration hint, else 60 s
    seed = 0                       # sensor-noise seed (same for every controller)
    controllers = ["pid", "ff_pid"]

    [controller]                   # options passed to every controller
    [controller.ff_pid]            # options for one controller only

:func:`build` turns a scenario and a controller name into a twin, a controller and a
reference; :func:`run_scenario` runs it with :func:`hurex_mj.sim.runner.run`.
"""

from __future__ import annotations

import dataclasses
import difflib
import inspect
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from hurex_mj.plant.disturbances import PULSE_SHAPES, ConstantTorque, SineTorque, Spasticity, TorquePulse
from hurex_mj.physics.params import TwinParams
from hurex_mj.core.resources import scenario_dir
from hurex_mj.plant.sensors import ChannelSpec, SensorSpec
from hurex_mj.core.units import rad
from hurex_mj.core.fields import range_text

#: Mean cable tension of the initial state when the controller declares none, N
#: (the same default as hurex_mj.sim.runner.DEFAULT_MEAN_FORCE_N, without importing MuJoCo).
DEFAULT_MEAN_FORCE_N = 300.0

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

#: Controllers a scenario may list when the registry does not say otherwise.
DEFAULT_CONTROLLERS = ("pid", "ff_pid")
#: Run length when neither the scenario nor the reference gives one, s.
DEFAULT_DURATION_S = 60.0
MAX_DURATION_S = 3600.0


class ScenarioError(ValueError):
    """A scenario file is invalid; the message names the file, the key and the allowed values."""


# ---------------------------------------------------------------------------------------------
# A tiny declarative schema: each key's type, unit and allowed range.
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Number:
    """A number in [low, high] (open ends when flagged) in `unit`; `integer` for whole numbers."""

    unit: str = ""
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False
    integer: bool = False

    def range_text(self) -> str:
        return range_text(self.low, self.high, self.unit, low_open=self.low_open, high_open=self.high_open)

    def check(self, where: str, value: Any) -> float:
        kind = "an integer" if self.integer else "a number"
        if isinstance(value, bool) or not isinstance(value, (int, float)) or (self.integer and not isinstance(value, int)):
            raise ScenarioError(f"{where} = {value!r} must be {kind} in {self.range_text()}")
        low_bad = value <= self.low if self.low_open else value < self.low
        high_bad = value >= self.high if self.high_open else value > self.high
        if not math.isfinite(value) or low_bad or high_bad:
            raise ScenarioError(f"{where} = {value!r} is outside the allowed range {self.range_text()}")
        return value


@dataclass(frozen=True)
class Text:
    """A string, one of `choices` when given."""

    choices: tuple[str, ...] = ()

    def check(self, where: str, value: Any) -> str:
        if not isinstance(value, str):
            raise ScenarioError(f"{where} = {value!r} must be a string")
        if self.choices and value not in self.choices:
            raise ScenarioError(f"{where} = {value!r} is not allowed; allowed values: {', '.join(self.choices)}")
        return value


@dataclass(frozen=True)
class Pair:
    """Two numbers [flexor, extensor], each checked by `item`."""

    item: Number

    def check(self, where: str, value: Any) -> tuple[float, float]:
        if not isinstance(value, list) or len(value) != 2:
            raise ScenarioError(f"{where} = {value!r} must be two numbers [flexor, extensor], "
                                f"each in {self.item.range_text()}")
        return (self.item.check(f"{where}[0]", value[0]), self.item.check(f"{where}[1]", value[1]))


@dataclass(frozen=True)
class TextList:
    """A non-empty list of distinct strings, each one of `choices`."""

    choices: tuple[str, ...]

    def check(self, where: str, value: Any) -> tuple[str, ...]:
        if not isinstance(value, list) or not value or len(set(map(str, value))) != len(value):
            raise ScenarioError(f"{where} = {value!r} must be a non-empty list of distinct names from: "
                                f"{', '.join(self.choices)}")
        return tuple(Text(self.choices).check(f"{where}[{k}]", v) for k, v in enumerate(value))


Spec = Number | Text | Pair | TextList

TOP_LEVEL_KEYS = ("name", "description", "figure", "reference", "nominal", "plant", "sensors", "valves",
                  "patient", "disturbance", "run", "controller")

SENSOR_KEYS: dict[str, Spec] = {
    "preset": Text(("ideal", "realistic")),
    "knee_noise_deg": Number("deg", 0.0, 10.0),
    "knee_velocity_noise_deg_s": Number("deg/s", 0.0, 100.0),
    "hip_noise_deg": Number("deg", 0.0, 10.0),
    "cable_force_noise_n": Number("N", 0.0, 100.0),
    "pressure_noise_bar": Number("bar", 0.0, 1.0),
    "knee_resolution_deg": Number("deg", 0.0, 5.0),
    "delay_s": Number("s", 0.0, 0.1),
}

VALVE_KEYS: dict[str, Spec] = {
    "area_scale": Pair(Number("", 0.0, 4.0)),
    "leak_area_m2": Pair(Number("m^2", 0.0, 1.0e-5)),
}

_START = Number("s", 0.0, MAX_DURATION_S)
_TORQUE = Number("N m", -50.0, 50.0)
DISTURBANCE_KEYS: dict[str, dict[str, Spec]] = {
    "torque_pulse": {"start_s": _START, "duration_s": Number("s", 0.0, 60.0, low_open=True),
                     "peak_nm": _TORQUE, "shape": Text(PULSE_SHAPES)},
    "constant_torque": {"torque_nm": _TORQUE, "start_s": _START, "stop_s": Number("s", 0.0, math.inf, low_open=True)},
    "sine_torque": {"amplitude_nm": _TORQUE, "period_s": Number("s", 0.0, 100.0, low_open=True), "start_s": _START},
    "spasticity": {"gain_nm_s_per_rad": Number("N m s/rad", 0.0, 100.0), "threshold_deg_s": Number("deg/s", 0.0, 1000.0)},
}
#: Keys each disturbance kind must give (the rest have defaults).
DISTURBANCE_REQUIRED = {"torque_pulse": ("start_s", "duration_s", "peak_nm"), "constant_torque": ("torque_nm",),
                        "sine_torque": ("amplitude_nm", "period_s"), "spasticity": ("gain_nm_s_per_rad",)}

#: [patient]: hurex_mj.plant.patient.PatientKnee fields, in scenario units (degrees for angles).
PATIENT_KEYS: dict[str, Spec] = {
    "stiffness_nm_per_rad": Number("N m/rad", 0.0, 500.0),
    "rest_angle_deg": Number("deg", -28.0, 143.0),
    "damping_nm_s_per_rad": Number("N m s/rad", 0.0, 50.0),
    "extension_stop_torque_nm": Number("N m", 0.0, 100.0),
    "extension_stop_scale_deg": Number("deg", 0.0, 57.0, low_open=True),
    "flexion_stop_angle_deg": Number("deg", 29.0, 171.0),
    "flexion_stop_torque_nm": Number("N m", 0.0, 100.0),
    "flexion_stop_scale_deg": Number("deg", 0.0, 57.0, low_open=True),
    "spasticity_gain_nm_s_per_rad": Number("N m s/rad", 0.0, 100.0),
    "spasticity_threshold_deg_s": Number("deg/s", 0.0, 1000.0),
}

#: Scale factors <field>_scale in [plant] / [nominal].
SCALE = Number("x nominal", 0.0, 10.0, low_open=True)


def run_keys(controllers: tuple[str, ...]) -> dict[str, Spec]:
    return {"duration_s": Number("s", 0.01, MAX_DURATION_S),
            "seed": Number("", 0, 2 ** 32 - 1, integer=True),
            "controllers": TextList(controllers),
            "initial_mean_force_n": Number("N", 0.0, 5000.0, low_open=True)}


# ---------------------------------------------------------------------------------------------
# The parsed scenario
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RunSettings:
    """[run]: duration (None = the reference's hint or 60 s), noise seed, controllers to run,
    mean cable tension of the initial rest state (None = the controller's co-contraction)."""

    duration_s: float | None = None
    seed: int = 0
    controllers: tuple[str, ...] = DEFAULT_CONTROLLERS
    initial_mean_force_n: float | None = None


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

    def options_for(self, controller: str) -> dict[str, Any]:
        """Controller options: the [controller] table's common keys, then [controller.<name>]."""
        return dict(self.controller_options.get(controller, {}))


# ---------------------------------------------------------------------------------------------
# Locating and loading
# ---------------------------------------------------------------------------------------------

def shipped_scenarios() -> list[Path]:
    """The scenario files shipped with the package, sorted by name."""
    return sorted(scenario_dir().glob("*.toml"))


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
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    try:
        scenario = parse(data, name=path.stem, source=path, text=text)
        if check_components:
            check_buildable(scenario)
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from None
    return scenario


def parse(data: Mapping[str, Any], *, name: str = "scenario", source: Path | None = None, text: str = "") -> Scenario:
    """Validate a scenario given as a mapping (parsed TOML). Errors name the key, not the file."""
    _reject_unknown("top level", data, TOP_LEVEL_KEYS)
    controllers = available_controllers()
    nominal = _params("nominal", _table(data, "nominal"), TwinParams())
    plant_table = _table(data, "plant")
    plant = _params("plant", plant_table, nominal)
    kind, options = _reference(_table(data, "reference", required=True))
    sensors, sensor_settings = _sensors(_table(data, "sensors"))
    valves = _checked("valves", _table(data, "valves"), VALVE_KEYS)
    run = _run(_table(data, "run"), controllers)
    return Scenario(
        name=Text().check("name", data.get("name", name)),
        description=Text().check("description", data.get("description", "")),
        figure=Text().check("figure", data.get("figure", "")),
        reference_kind=kind, reference_options=options, nominal=nominal, plant=plant,
        plant_changes=_changes(nominal, plant), sensors=sensors, sensor_settings=sensor_settings,
        valve_area_scale=valves.get("area_scale", (1.0, 1.0)), valve_leak_area=valves.get("leak_area_m2", (0.0, 0.0)),
        disturbances=_patient(_table(data, "patient")) + _disturbances(data.get("disturbance", [])), run=run,
        controller_options=_controller_options(_table(data, "controller"), controllers),
        source=source, text=text)


def _table(data: Mapping[str, Any], key: str, required: bool = False) -> dict[str, Any]:
    if key not in data:
        if required:
            raise ScenarioError(f"[{key}] is missing; it is required")
        return {}
    value = data[key]
    if not isinstance(value, dict):
        raise ScenarioError(f"{key} must be a table ([{key}]), got {value!r}")
    return value


def _reject_unknown(where: str, table: Mapping[str, Any], allowed: Sequence[str], listing: str | None = None) -> None:
    """Raise for the first key of `table` not in `allowed`, listing them (or `listing`) and the closest match."""
    unknown = [k for k in table if k not in allowed]
    if unknown:
        close = difflib.get_close_matches(unknown[0], allowed, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ScenarioError(f"{where}: unknown key {unknown[0]!r}{hint}; allowed keys: {listing or ', '.join(allowed)}")


def _checked(where: str, table: Mapping[str, Any], specs: Mapping[str, Spec]) -> dict[str, Any]:
    _reject_unknown(where, table, tuple(specs))
    return {key: specs[key].check(f"{where}.{key}", value) for key, value in table.items()}


# ---- [nominal] / [plant] ----
def _param_specs() -> dict[str, Number]:
    specs = {}
    for f in dataclasses.fields(TwinParams):
        meta = f.metadata
        specs[f.name] = Number(meta["unit"], meta["low"], meta["high"], meta["low_open"], meta["high_open"])
    return specs


def _params(where: str, table: Mapping[str, Any], base: TwinParams) -> TwinParams:
    specs = _param_specs()
    allowed = list(specs) + [f"{name}_scale" for name in specs]
    _reject_unknown(where, table, allowed, ", ".join(specs) + ", or any of them + '_scale' (factor of the nominal value)")
    changes: dict[str, float] = {}
    for key, value in table.items():
        if key.endswith("_scale") and key[: -len("_scale")] in specs:
            target = key[: -len("_scale")]
            if target in table:
                raise ScenarioError(f"{where}: give either {target} or {key}, not both")
            factor = SCALE.check(f"{where}.{key}", value)
            changes[target] = float(getattr(base, target)) * factor
            try:
                specs[target].check(target, changes[target])
            except ScenarioError:
                raise ScenarioError(f"{where}.{key} = {factor!r} gives {target} = {changes[target]:g}, outside "
                                    f"its allowed range {specs[target].range_text()}") from None
        else:
            changes[key] = float(specs[key].check(f"{where}.{key}", value))
    try:
        return base.replace(**changes)
    except ValueError as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def _changes(nominal: TwinParams, plant: TwinParams) -> dict[str, float]:
    return {f.name: getattr(plant, f.name) for f in dataclasses.fields(TwinParams)
            if getattr(plant, f.name) != getattr(nominal, f.name)}


# ---- [reference] ----
def _reference(table: Mapping[str, Any]) -> tuple[str, dict[str, Any]]:
    kinds = available_reference_kinds()
    if "kind" not in table:
        raise ScenarioError(f"reference.kind is missing; allowed values: {', '.join(kinds)}")
    kind = Text(kinds).check("reference.kind", table["kind"])
    options = {k: v for k, v in table.items() if k != "kind"}
    allowed = reference_option_names(kind)
    if allowed is not None:
        _reject_unknown(f"reference (kind {kind!r})", options, ("kind",) + tuple(allowed))
    return kind, options


# ---- [sensors] ----
def _sensors(table: Mapping[str, Any]) -> tuple[SensorSpec, dict[str, Any]]:
    settings = _checked("sensors", table, SENSOR_KEYS)
    spec = SensorSpec.realistic() if settings.get("preset") == "realistic" else SensorSpec.ideal()
    channel_changes = {
        "knee_noise_deg": ("knee", "noise_std", rad), "knee_velocity_noise_deg_s": ("knee_velocity", "noise_std", rad),
        "hip_noise_deg": ("hip", "noise_std", rad), "cable_force_noise_n": ("cable_forces", "noise_std", float),
        "pressure_noise_bar": ("pressures_bar", "noise_std", float), "knee_resolution_deg": ("knee", "resolution", rad),
    }
    for key, (channel, attribute, convert) in channel_changes.items():
        if key in settings:
            spec = _replace_channel(spec, channel, **{attribute: float(convert(settings[key]))})
    if "delay_s" in settings:
        for channel in ("knee", "knee_velocity", "hip", "cable_forces", "pressures_bar"):
            spec = _replace_channel(spec, channel, delay=float(settings["delay_s"]))
    return spec, settings


def _replace_channel(spec: SensorSpec, channel: str, **changes: float) -> SensorSpec:
    current: ChannelSpec = getattr(spec, channel)
    return dataclasses.replace(spec, **{channel: dataclasses.replace(current, **changes)})


# ---- [[disturbance]] ----
def _disturbances(entries: Any) -> tuple[Any, ...]:
    if isinstance(entries, dict):
        entries = [entries]
    if not isinstance(entries, list):
        raise ScenarioError(f"disturbance must be an array of tables ([[disturbance]]), got {entries!r}")
    return tuple(_disturbance(f"disturbance[{k}]", entry) for k, entry in enumerate(entries))


def _disturbance(where: str, entry: Any) -> Any:
    if not isinstance(entry, dict):
        raise ScenarioError(f"{where} must be a table, got {entry!r}")
    kinds = tuple(DISTURBANCE_KEYS)
    if "kind" not in entry:
        raise ScenarioError(f"{where}.kind is missing; allowed values: {', '.join(kinds)}")
    kind = Text(kinds).check(f"{where}.kind", entry["kind"])
    values = _checked(f"{where} (kind {kind!r})", {k: v for k, v in entry.items() if k != "kind"}, DISTURBANCE_KEYS[kind])
    for key in DISTURBANCE_REQUIRED[kind]:
        if key not in values:
            raise ScenarioError(f"{where}.{key} is missing; it is required for kind {kind!r} "
                                f"(range {DISTURBANCE_KEYS[kind][key].range_text()})")
    try:
        return _make_disturbance(kind, values)
    except ValueError as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def _make_disturbance(kind: str, v: dict[str, Any]) -> Any:
    if kind == "torque_pulse":
        return TorquePulse(float(v["start_s"]), float(v["duration_s"]), float(v["peak_nm"]), v.get("shape", "half_sine"))
    if kind == "constant_torque":
        return ConstantTorque(float(v["torque_nm"]), float(v.get("start_s", 0.0)), float(v.get("stop_s", math.inf)))
    if kind == "sine_torque":
        return SineTorque(float(v["amplitude_nm"]), float(v["period_s"]), float(v.get("start_s", 0.0)))
    return Spasticity(float(v["gain_nm_s_per_rad"]), float(rad(v.get("threshold_deg_s", 0.0))))


# ---- [patient] ----
def _patient(table: Mapping[str, Any]) -> tuple[Any, ...]:
    """A PatientKnee from the [patient] table (none if the table is absent)."""
    if not table:
        return ()
    from hurex_mj.plant.patient import PatientKnee

    v = _checked("patient", table, PATIENT_KEYS)
    defaults = PatientKnee()
    spasticity = None
    if v.get("spasticity_gain_nm_s_per_rad", 0.0) > 0.0:
        spasticity = Spasticity(float(v["spasticity_gain_nm_s_per_rad"]),
                                float(rad(v.get("spasticity_threshold_deg_s", 0.0))))
    try:
        return (PatientKnee(
            stiffness=float(v.get("stiffness_nm_per_rad", defaults.stiffness)),
            rest_angle=float(rad(v["rest_angle_deg"])) if "rest_angle_deg" in v else defaults.rest_angle,
            damping=float(v.get("damping_nm_s_per_rad", defaults.damping)),
            extension_stop_torque=float(v.get("extension_stop_torque_nm", defaults.extension_stop_torque)),
            extension_stop_scale=(float(rad(v["extension_stop_scale_deg"])) if "extension_stop_scale_deg" in v
                                  else defaults.extension_stop_scale),
            flexion_stop_angle=(float(rad(v["flexion_stop_angle_deg"])) if "flexion_stop_angle_deg" in v
                                else defaults.flexion_stop_angle),
            flexion_stop_torque=float(v.get("flexion_stop_torque_nm", defaults.flexion_stop_torque)),
            flexion_stop_scale=(float(rad(v["flexion_stop_scale_deg"])) if "flexion_stop_scale_deg" in v
                                else defaults.flexion_stop_scale),
            spasticity=spasticity),)
    except ValueError as exc:
        raise ScenarioError(f"patient: {exc}") from None


# ---- [run] / [controller] ----
def _run(table: Mapping[str, Any], controllers: tuple[str, ...]) -> RunSettings:
    values = _checked("run", table, run_keys(controllers))
    return RunSettings(duration_s=values.get("duration_s"), seed=int(values.get("seed", 0)),
                       controllers=values.get("controllers", tuple(c for c in DEFAULT_CONTROLLERS if c in controllers)),
                       initial_mean_force_n=values.get("initial_mean_force_n"))


def _controller_options(table: Mapping[str, Any], controllers: tuple[str, ...]) -> dict[str, dict[str, Any]]:
    common = {k: v for k, v in table.items() if not isinstance(v, dict)}
    specific = {k: v for k, v in table.items() if isinstance(v, dict)}
    _reject_unknown("controller", specific, controllers)
    merged = {}
    for name in controllers:
        allowed = controller_option_names(name)
        _reject_unknown(f"controller (common to every controller, checked for {name})", common, allowed)
        _reject_unknown(f"controller.{name}", specific.get(name, {}), allowed)
        options = dict(common)
        options.update(specific.get(name, {}))
        merged[name] = options
    return merged


# ---------------------------------------------------------------------------------------------
# The controller and reference registries (written by other modules; looked up lazily)
# ---------------------------------------------------------------------------------------------

def available_controllers() -> tuple[str, ...]:
    """Names in the controller registry (``hurex_mj.controllers.CONTROLLERS``)."""
    from hurex_mj.controllers import CONTROLLERS

    return tuple(CONTROLLERS)


def controller_option_names(name: str) -> tuple[str, ...]:
    """Keyword options of controller `name` (``hurex_mj.controllers.controller_options``)."""
    from hurex_mj.controllers import controller_options

    return tuple(controller_options(name))


def available_reference_kinds() -> tuple[str, ...]:
    """Kinds in the reference registry (``hurex_mj.tasks.references.REFERENCES``)."""
    from hurex_mj.tasks.references import REFERENCES

    return tuple(REFERENCES)


def reference_option_names(kind: str) -> tuple[str, ...] | None:
    """The option names of a reference kind, from its factory's signature (None if unknown)."""
    factory = _reference_factory(kind)
    if factory is None:
        return None
    parameters = inspect.signature(factory).parameters.values()
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters):
        return None
    return tuple(p.name for p in parameters if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD) and p.name != "self")


def _reference_factory(kind: str) -> Callable[..., Any] | None:
    from hurex_mj.tasks.references import REFERENCES

    return REFERENCES.get(kind)


def make_reference(scenario: Scenario) -> Any:
    """The scenario's reference object (``sample(t)``, ``hip``, maybe ``duration``)."""
    from hurex_mj.tasks.references import make_reference as factory
    try:
        return factory(scenario.reference_kind, **scenario.reference_options)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"reference (kind {scenario.reference_kind!r}): {exc}") from None


def make_controller(scenario: Scenario, name: str) -> Any:
    """Controller `name` built on the scenario's nominal model with its options."""
    from hurex_mj.controllers import make_controller as factory
    if name not in available_controllers():
        raise ScenarioError(f"controller {name!r} is not known; allowed values: {', '.join(available_controllers())}")
    try:
        return factory(name, nominal=scenario.nominal, **scenario.options_for(name))
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"controller.{name}: {exc}") from None


def check_buildable(scenario: Scenario) -> None:
    """Build the reference and every listed controller once (raises ScenarioError)."""
    make_reference(scenario)
    for name in scenario.run.controllers:
        make_controller(scenario, name)


# ---------------------------------------------------------------------------------------------
# Building and running
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Setup:
    """Everything one run needs: the objects are fresh and owned by this run."""

    scenario: Scenario
    controller_name: str
    twin: Any
    controller: Any
    reference: Any
    duration: float
    initial_mean_force: float


def run_duration(scenario: Scenario, reference: Any = None, override: float | None = None) -> float:
    """Run length, s: `override`, else [run] duration_s, else the reference's hint, else 60 s."""
    if override is not None:
        return float(Number("s", 0.0, MAX_DURATION_S, low_open=True).check("duration", override))
    if scenario.run.duration_s is not None:
        return float(scenario.run.duration_s)
    hint = getattr(reference, "duration", None)
    if isinstance(hint, (int, float)) and math.isfinite(hint) and hint > 0:
        return float(hint)
    return DEFAULT_DURATION_S


def build(scenario: Scenario, controller_name: str, *, duration: float | None = None) -> Setup:
    """A fresh twin (the plant, sensors, valves, loads, hip of the reference), controller and reference."""
    from hurex_mj.plant.twin import KneeTwin
    from hurex_mj.plant.valves import ProportionalValves

    reference = make_reference(scenario)
    controller = make_controller(scenario, controller_name)
    valves = ProportionalValves(scenario.plant.valve_area_max, scenario.valve_area_scale, scenario.valve_leak_area)
    twin = KneeTwin(scenario.plant, hip=getattr(reference, "hip", None), valves=valves, sensors=scenario.sensors,
                    knee_loads=scenario.disturbances, seed=scenario.run.seed)
    mean_force = scenario.run.initial_mean_force_n
    if mean_force is None:
        mean_force = float(getattr(controller, "cocontraction_force", DEFAULT_MEAN_FORCE_N))
    return Setup(scenario, controller_name, twin, controller, reference,
                 run_duration(scenario, reference, duration), float(mean_force))


def run_scenario(scenario: Scenario, controller_name: str, *, duration: float | None = None,
                 progress: Callable[[float], None] | None = None) -> Any:
    """Build and run one scenario with one controller; returns the RunLog.

    A PhysicallyImpossibleState is re-raised with the scenario, the controller and the
    simulated time in its message.
    """
    from hurex_mj.sim.runner import run
    from hurex_mj.plant.twin import PhysicallyImpossibleState

    setup = build(scenario, controller_name, duration=duration)
    try:
        return run(setup.twin, setup.controller, setup.reference, setup.duration,
                   initial_mean_force=setup.initial_mean_force, progress=progress)
    except PhysicallyImpossibleState as exc:
        raise PhysicallyImpossibleState(
            f"scenario {scenario.name!r}, controller {controller_name!r}, t = {setup.twin.time:.3f} s: {exc}") from exc
