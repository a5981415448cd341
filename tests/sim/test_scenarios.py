"""Scenario files: every shipped one loads and runs; bad files are rejected with the file,
the key and the allowed keys or range in the message; perturbations reach the twin."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hurex_mj.core.fields import MissingInput
from hurex_mj.core.resources import scenario_dir
from hurex_mj.experiments.sets import paper_set
from hurex_mj.physics.params import TwinParams
from hurex_mj.plant import disturbances as dist
from hurex_mj.plant.twin import PhysicallyImpossibleState
from hurex_mj.sim import schema
from hurex_mj.sim.build import build, run_scenario
from hurex_mj.sim.scenario import ScenarioError, load_scenario, resolve, shipped_scenarios

SHIPPED = [p.stem for p in shipped_scenarios()]
SHORT = 0.3  # s, the fast suite's horizon

MINIMAL = """
description = "test"
[reference]
kind = "sine"
amplitude_deg = 10.0
period_s = 20.0
cycles = 3.0
"""


def write(tmp_path: Path, text: str, name: str = "bad.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# ---- shipped files ----
def test_the_paper_set_is_shipped():
    assert {e.scenario for e in paper_set()} <= set(SHIPPED)
    assert (scenario_dir() / "README.md").is_file()


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_scenario_loads_with_a_description_and_both_controllers(name):
    scenario = load_scenario(name)
    assert scenario.name == name
    assert scenario.description
    assert set(scenario.run.controllers) == {"pid", "ff_pid"}


def test_scenarios_by_path_and_by_name_are_the_same():
    by_name = load_scenario("nominal_sine")
    by_path = load_scenario(scenario_dir() / "nominal_sine.toml")
    by_str_path = load_scenario(str(scenario_dir() / "nominal_sine.toml"))
    assert by_name.source == by_path.source == by_str_path.source
    assert by_name.reference_options == by_path.reference_options


def test_unknown_name_points_to_the_shipped_ones():
    """Not the whole list (issue 24): the command that lists them and how many there are."""
    with pytest.raises(FileNotFoundError, match=rf"`hurex-mj scenarios` lists the {len(shipped_scenarios())}\)"):
        resolve("no_such_scenario")
    with pytest.raises(FileNotFoundError, match="missing.toml"):
        resolve("somewhere/missing.toml")


# ---- what the paper scenarios contain ----
def test_plant_changes_leave_the_controllers_on_the_nominal_model():
    heavy = load_scenario("shank_mass_plus50")
    assert heavy.plant.shank_mass == pytest.approx(1.5 * TwinParams().shank_mass)
    assert heavy.nominal == TwinParams()
    setup = build(heavy, "ff_pid", duration=SHORT)
    assert setup.twin.params.shank_mass == pytest.approx(6.0)
    assert setup.controller.nominal.shank_mass == pytest.approx(4.0)
    light = load_scenario("friction_minus50")
    assert light.plant.knee_friction == pytest.approx(0.5 * TwinParams().knee_friction)
    assert light.plant_changes == {"knee_friction": pytest.approx(5.0)}


def test_noise_scenario_sets_half_a_degree_on_the_knee_sensor_only():
    scenario = load_scenario("sine_position_noise")
    assert scenario.sensors.knee.noise_std == pytest.approx(math.radians(0.5))
    assert scenario.sensors.knee_velocity.noise_std == 0.0
    assert scenario.plant == scenario.nominal


def test_noise_is_on_the_measurement_and_reproducible():
    scenario = load_scenario("sine_position_noise")
    first = run_scenario(scenario, "pid", duration=SHORT)
    second = run_scenario(scenario, "pid", duration=SHORT)
    np.testing.assert_array_equal(first.knee_measured, second.knee_measured)
    noise = np.degrees(first.knee_measured - first.knee)[1:]
    assert 0.3 < np.std(noise) < 0.7


def test_torque_disturbance_is_a_spasm_like_pulse_mid_run():
    scenario = load_scenario("torque_disturbance")
    (pulse,) = scenario.disturbances
    assert isinstance(pulse, dist.TorquePulse)
    assert 5.0 <= abs(pulse.peak) <= 10.0 and pulse.duration == pytest.approx(0.3)
    assert 0.0 < pulse.start < 60.0


def test_a_disturbance_reaches_the_twin(tmp_path):
    text = MINIMAL + """
[[disturbance]]
kind = "torque_pulse"
start_s = 0.05
duration_s = 0.2
peak_nm = 8.0
shape = "rectangle"
"""
    pushed = run_scenario(load_scenario(write(tmp_path, text, "pulse.toml")), "pid", duration=SHORT)
    quiet = run_scenario(load_scenario(write(tmp_path, MINIMAL, "quiet.toml")), "pid", duration=SHORT)
    assert np.max(pushed.knee - quiet.knee) > math.radians(0.5)  # + torque flexes the knee


def test_valve_faults_reach_the_twin(tmp_path):
    text = MINIMAL + "[valves]\narea_scale = [0.5, 1.0]\nleak_area_m2 = [0.0, 1e-7]\n"
    setup = build(load_scenario(write(tmp_path, text, "valves.toml")), "pid")
    assert setup.twin.valves.area_scale == (0.5, 1.0)
    assert setup.twin.valves.leak_area == (0.0, 1e-7)


def test_duration_comes_from_override_then_run_then_reference(tmp_path):
    scenario = load_scenario("nominal_sine")
    assert build(scenario, "pid").duration == pytest.approx(60.0)  # 3 cycles of 20 s
    assert build(scenario, "pid", duration=2.0).duration == 2.0
    fixed = load_scenario(write(tmp_path, MINIMAL + "[run]\nduration_s = 7.5\n", "fixed.toml"))
    assert build(fixed, "pid").duration == 7.5


def test_controller_options_reach_the_controller(tmp_path):
    text = MINIMAL + "[controller]\nstiffness = 100.0\n[controller.ff_pid]\nstiffness = 120.0\n"
    scenario = load_scenario(write(tmp_path, text, "gains.toml"))
    assert build(scenario, "pid").controller.stiffness == 100.0
    assert build(scenario, "ff_pid").controller.stiffness == 120.0


def test_physically_impossible_state_names_scenario_controller_and_time(monkeypatch):
    import hurex_mj.sim.runner

    def explode(twin, *args, **kwargs):
        raise PhysicallyImpossibleState("PMA pressure out of range at t = 1.2300 s")

    monkeypatch.setattr(hurex_mj.sim.runner, "run", explode)
    with pytest.raises(PhysicallyImpossibleState, match=r"nominal_sine.*ff_pid.*t = "):
        run_scenario(load_scenario("nominal_sine"), "ff_pid", duration=SHORT)


# ---- bad files: file, key and allowed keys / range in the message ----
BAD = [
    ("unknown top-level key", MINIMAL + "colour = 'red'\n", ["colour", "allowed keys", "reference"]),
    ("unknown plant key", MINIMAL + "[plant]\nshank_mas = 5.0\n", ["plant", "shank_mas", "allowed keys", "shank_mass"]),
    ("plant out of range", MINIMAL + "[plant]\nshank_mass_kg = 80.0\n", ["plant.shank_mass_kg", "80", "(0, 50] kg"]),
    ("plant scale out of range", MINIMAL + "[plant]\nshank_length_scale = 5.0\n",
     ["plant.shank_length_scale", "gives shank_length = 2.25", "(0, 1] m"]),
    ("scale factor out of range", MINIMAL + "[plant]\nknee_friction_scale = -1.0\n",
     ["plant.knee_friction_scale", "(0, 10]"]),
    ("both value and scale", MINIMAL + "[plant]\nshank_mass_kg = 5.0\nshank_mass_scale = 1.5\n",
     ["shank_mass_kg", "shank_mass_scale", "not both"]),
    ("unknown sensor key", MINIMAL + "[sensors]\nknee_noise = 0.5\n", ["sensors", "knee_noise", "knee_noise_deg"]),
    ("sensor noise out of range", MINIMAL + "[sensors]\nknee_noise_deg = 20.0\n",
     ["sensors.knee_noise_deg", "20", "[0, 10] deg"]),
    ("sensor noise of the wrong type", MINIMAL + "[sensors]\nknee_noise_deg = 'lots'\n",
     ["sensors.knee_noise_deg", "[0, 10] deg"]),
    ("unknown run key", MINIMAL + "[run]\nlength = 5.0\n", ["run", "length", "duration_s"]),
    ("duration out of range", MINIMAL + "[run]\nduration_s = -1.0\n", ["run.duration_s", "[0.01, 3600] s"]),
    ("seed not an integer", MINIMAL + "[run]\nseed = 1.5\n", ["run.seed", "integer"]),
    ("unknown controller", MINIMAL + "[run]\ncontrollers = ['pid', 'lqr']\n", ["run.controllers[1]", "lqr", "ff_pid"]),
    ("unknown controller option", MINIMAL + "[controller.pid]\nstifness = 1.0\n",
     ["controller.pid", "stifness", "stiffness"]),
    ("unknown disturbance kind", MINIMAL + "[[disturbance]]\nkind = 'kick'\n",
     ["disturbance[0].kind", "kick", "torque_pulse"]),
    ("disturbance key missing", MINIMAL + "[[disturbance]]\nkind = 'torque_pulse'\nstart_s = 1.0\npeak_nm = 5.0\n",
     ["disturbance[0].duration_s", "required"]),
    ("disturbance out of range", MINIMAL + "[[disturbance]]\nkind = 'torque_pulse'\nstart_s = 1.0\n"
     "duration_s = 0.3\npeak_nm = 500.0\n", ["peak_nm", "500", "[-50, 50] N m"]),
    ("unknown disturbance key", MINIMAL + "[[disturbance]]\nkind = 'torque_pulse'\nstart = 1.0\n",
     ["disturbance[0]", "start", "start_s"]),
    ("bad pulse shape", MINIMAL + "[[disturbance]]\nkind = 'torque_pulse'\nstart_s = 1.0\nduration_s = 0.3\n"
     "peak_nm = 5.0\nshape = 'square'\n", ["shape", "square", "half_sine"]),
    ("unknown reference option", MINIMAL.replace("cycles = 3.0", "cycles = 3.0\nwobble = 1.0"),
     ["reference", "wobble", "amplitude_deg"]),
    ("reference out of range", MINIMAL.replace("amplitude_deg = 10.0", "amplitude_deg = 500.0"),
     ["reference", "amplitude_deg", "500", "[0, 80] deg"]),
    ("unknown reference kind", MINIMAL.replace('kind = "sine"', 'kind = "square"'),
     ["reference.kind", "square", "sine"]),
    ("missing reference", 'description = "no reference"\n', ["[reference]", "required"]),
    ("table given as a value", "sensors = 3\n" + MINIMAL, ["sensors", "table"]),
    ("bad valve pair", MINIMAL + "[valves]\narea_scale = [1.0]\n", ["valves.area_scale", "two numbers"]),
    ("not TOML", "this is = = not toml\n", ["not valid TOML"]),
]


@pytest.mark.parametrize("case, text, fragments", BAD, ids=[b[0] for b in BAD])
def test_bad_scenario_files_are_rejected_with_file_key_and_range(tmp_path, case, text, fragments):
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert message.startswith(str(path)), message
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"


def test_scenario_error_is_a_value_error():
    assert issubclass(ScenarioError, ValueError)


# ---- 0.1 key names: read until 0.3, now an error naming the new key ----
NEW_KEYS = """description = "0.2 names"
[reference]
kind = "step"
amplitude_deg = 5.0
rise_time_s = 0.4
start_s = 0.5
hold_s = 1.0
[plant]
shank_mass_kg = 5.0
knee_limit_deg = 68.75493541569878
"""
OLD_KEYS = [  # (the key as the 0.1 file wrote it, the new key as given, the message's unit note, section)
    ("plant.shank_mass", "shank_mass_kg = 5.0", "plant.shank_mass_kg (in kg)", "[plant]"),
    ("plant.knee_limit", "knee_limit_deg = 68.75493541569878", "plant.knee_limit_deg (in deg, not rad)", "[plant]"),
    ("nominal.timestep", None, "nominal.timestep_s (in s)", "[nominal]"),
    ("reference.rise_time", "rise_time_s = 0.4", "reference.rise_time_s (in s)", "[reference]"),
    ("reference.start_time", "start_s = 0.5", "reference.start_s (in s)", "[reference]"),
    ("reference.hold", "hold_s = 1.0", "reference.hold_s (in s)", "[reference]"),
]


def test_the_new_keys_load(tmp_path):
    new = load_scenario(write(tmp_path, NEW_KEYS, "new.toml"))
    assert new.reference_options == {"amplitude_deg": 5.0, "rise_time_s": 0.4, "start_s": 0.5, "hold_s": 1.0}
    assert new.plant.shank_mass == 5.0
    assert new.plant.knee_limit == pytest.approx(1.2, rel=1e-15)  # 1.2 rad given in degrees


@pytest.mark.parametrize("old, new_line, renamed_to, section", OLD_KEYS, ids=[k[0] for k in OLD_KEYS])
def test_a_0_1_key_is_an_error_naming_its_new_key(tmp_path, old, new_line, renamed_to, section):
    """Whether in place of its new key or beside it, a 0.1 name never loads (no alias)."""
    name = old.split(".")[1]
    texts = [NEW_KEYS.replace(new_line, f"{name} = 1.0"), NEW_KEYS.replace(new_line, f"{new_line}\n{name} = 1.0")] \
        if new_line else [NEW_KEYS + f"{section}\n{name} = 0.001\n"]
    for text in texts:
        path = write(tmp_path, text, "old.toml")
        with pytest.raises(ScenarioError) as info:
            load_scenario(path)
        assert str(info.value) == (f"{path}: {old} was renamed to {renamed_to}; the 0.1 name is no longer read "
                                   "since 0.3 (CHANGELOG.md)")
        assert info.value.key == old and info.value.source == path


def test_the_renamed_keys_table_names_live_keys_and_no_live_key_is_in_it():
    """Each 0.1 name maps to a key the schema reads today, and none of them is read itself."""
    from hurex_mj.tasks.references import REFERENCES

    assert schema.RENAMED_KEYS["nominal"] is schema.RENAMED_KEYS["plant"]
    params = schema.param_keys()
    for old, new in schema.RENAMED_KEYS["plant"].items():
        assert new in params and old not in params and f"{old}_scale" not in params, (old, new)
        assert params[new].attribute == old  # the same TwinParams field, now under its unit-suffixed key
    references = [t for t in schema.RENAMED_KEYS if t.startswith("reference.")]
    assert sorted(t.split(".")[1] for t in references) == sorted(REFERENCES)
    for table in references:
        live = schema.reference_keys(table.split(".")[1])
        for old, new in schema.RENAMED_KEYS[table].items():
            assert new in live and old not in live, (table, old, new)


def test_scenario_errors_carry_the_file_and_the_key(tmp_path):
    path = write(tmp_path, NEW_KEYS.replace("shank_mass_kg = 5.0", "shank_mass_kg = 500.0"), "bad.toml")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.source == path and info.value.key == "plant.shank_mass_kg"


def test_a_scenario_name_must_be_a_plain_folder_name(tmp_path):
    for name in ("../x", "/abs", "a/b", "", ".hidden"):
        with pytest.raises(ScenarioError, match="name"):
            load_scenario(write(tmp_path, f'name = "{name}"\n' + NEW_KEYS, "named.toml"))


def test_a_constant_torque_needs_no_stop(tmp_path):
    text = NEW_KEYS + "[[disturbance]]\nkind = 'constant_torque'\ntorque_nm = 2.0\n"
    (load,) = load_scenario(write(tmp_path, text, "constant.toml")).disturbances
    assert load.stop == math.inf


def test_a_file_name_that_is_no_scenario_name_says_where_the_name_came_from(tmp_path):
    """Issue 26 item 12: `my.case.toml` without a `name` key blamed a `name` the file does not have."""
    path = tmp_path / "my.case.toml"
    path.write_text('[reference]\nkind = "sine"\namplitude_deg = 10.0\nperiod_s = 20.0\n')
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    message = str(caught.value)
    assert "file name" in message and "'my.case'" in message and 'name = "' in message
    named = tmp_path / "other.name.toml"
    named.write_text('name = "fine"\n' + path.read_text())
    assert load_scenario(named).name == "fine"


def test_a_byte_order_mark_before_the_toml_is_read_as_the_same_scenario(tmp_path):
    """Issue 26 item 15: a UTF-8 BOM (some editors write one) was "Invalid statement (line 1, column 1)"."""
    text = '[reference]\nkind = "sine"\namplitude_deg = 10.0\nperiod_s = 20.0\n'
    plain, marked = tmp_path / "plain.toml", tmp_path / "marked.toml"
    plain.write_text(text, encoding="utf-8")
    marked.write_bytes(b"\xef\xbb\xbf" + text.encode("utf-8"))
    a, b = load_scenario(plain), load_scenario(marked)
    assert (a.reference_kind, a.reference_options) == (b.reference_kind, b.reference_options)


def test_a_missing_scenario_given_as_a_path_object_is_named_as_written():
    """Issue 26 item 15: a missing sweep base printed `PosixPath('nope')`."""
    with pytest.raises(MissingInput) as caught:
        resolve(Path("nope"))
    assert "scenario 'nope' not found" in str(caught.value) and "PosixPath" not in str(caught.value)


def test_a_valve_stuck_open_and_closed_at_once_is_refused_naming_both():
    """Issue 26 item 4: both were accepted; the later acted and metrics.json described the other."""
    from hurex_mj.sim.scenario import parse

    def faults(second_start: float) -> dict:
        return {"reference": {"kind": "sine", "amplitude_deg": 10.0, "period_s": 2.0},
                "faults": [{"kind": "valve_stuck_open", "pma": "flexor", "valve": "inlet", "start_s": 0.5,
                            "end_s": 0.7},
                           {"kind": "valve_stuck_closed", "pma": "flexor", "valve": "inlet",
                            "start_s": second_start}]}

    with pytest.raises(ScenarioError) as caught:
        parse(faults(0.6))
    assert "faults[0] (valve_stuck_open) and faults[1] (valve_stuck_closed)" in str(caught.value)
    assert caught.value.key == "faults[1]"
    assert len(parse(faults(0.7)).faults) == 2  # one after the other is two faults, not a contradiction


@pytest.mark.parametrize("typed, meant", [("nominal_sin", "nominal_sine"), ("gait_walkng", "gait_walking"),
                                          ("sine_encoder_dropuot", "sine_encoder_dropout")])
def test_a_mistyped_scenario_name_gets_the_closest_names_not_the_whole_list(typed, meant):
    """Issue 24: all shipped names were printed; now the closest few, and where the list is."""
    with pytest.raises(MissingInput) as caught:
        resolve(typed)
    message = str(caught.value)
    assert "did you mean" in message and repr(meant) in message.split("did you mean")[1].split("?)")[0]
    assert "hurex-mj scenarios" in message and message.count("'") <= 8


def test_a_name_like_none_of_the_shipped_gets_no_guess():
    with pytest.raises(MissingInput) as caught:
        resolve("zzzzqqq")
    assert "did you mean" not in str(caught.value) and "hurex-mj scenarios" in str(caught.value)
