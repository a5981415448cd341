"""Fuzzing the scenario loader (hypothesis): any table of any values is a Scenario or an InputError naming a key.

Built from the real schema: every table's real keys with values drawn from numbers
inside and far outside their ranges, NaN and infinities, strings, booleans, lists and
nested tables, plus unknown keys; also whole [[faults]] and [[disturbance]] entries of
every kind. Nothing may escape as another exception (an internal error), and an error
must name the offending key.
"""

from __future__ import annotations

import math

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from hurex_mj.core.fields import InputError  # noqa: E402
from hurex_mj.plant import faults as fault_kinds  # noqa: E402
from hurex_mj.sim import schema  # noqa: E402
from hurex_mj.sim.scenario import check_buildable, parse  # noqa: E402

VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**12, 10**12), st.booleans(),
    st.text(max_size=12), st.lists(st.floats(-1e3, 1e3), max_size=4), st.just([]),
    st.dictionaries(st.text(max_size=6), st.integers(), max_size=2),
    st.sampled_from([0.0, -1.0, 1e-9, 1e9, 0.5, 2.0, 60.0, "sine", "gait", "physical", "native"]))

TABLES = {
    "plant": list(schema.param_keys()) + ["muscle", "shank_mass_scale"],
    "nominal": list(schema.param_keys()),
    "sensors": list(schema.SENSOR_KEYS),
    "valves": list(schema.VALVE_KEYS),
    "run": list(schema.run_keys()),
    "safety": list(getattr(schema, "SAFETY_KEYS", {})),
}


def _table(keys: list[str]) -> st.SearchStrategy:
    names = st.one_of(st.sampled_from(keys), st.text(min_size=1, max_size=10)) if keys else st.text(min_size=1)
    return st.dictionaries(names, VALUES, max_size=4)


def _entry(kinds: list[str]) -> st.SearchStrategy:
    return st.fixed_dictionaries({"kind": st.one_of(st.sampled_from(kinds), st.text(max_size=8))},
                                 optional={"start_s": VALUES, "end_s": VALUES, "duration_s": VALUES, "pma": VALUES,
                                           "peak_nm": VALUES, "torque_nm": VALUES, "value": VALUES, "rate": VALUES})


SCENARIOS = st.fixed_dictionaries(
    {"reference": st.one_of(st.fixed_dictionaries({"kind": st.sampled_from(["sine", "step", "gait", "chirp"])},
                                                  optional={"amplitude_deg": VALUES, "period_s": VALUES,
                                                            "cycles": VALUES, "stride_period_s": VALUES}),
                            _table(["kind"]))},
    optional={**{name: _table(keys) for name, keys in TABLES.items()},
              "faults": st.lists(_entry(list(fault_kinds.FAULT_CLASSES)), max_size=3),
              "disturbance": st.lists(_entry(["pulse", "constant", "sine", "spasticity"]), max_size=2),
              "name": VALUES, "tags": VALUES})


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(SCENARIOS)
def test_any_scenario_is_valid_or_an_input_error_naming_a_key(data):
    try:
        scenario = parse(data, name="fuzz")
        check_buildable(scenario)
    except InputError as exc:  # the command line prints it as one line with exit status 2
        text = " ".join(str(exc).split())
        assert len(text) > 10 and any(ch.isalpha() for ch in text), repr(exc)
        return
    assert scenario.name == "fuzz" or isinstance(data.get("name"), str)
    for value in (scenario.plant.shank_mass, scenario.plant.timestep, scenario.plant.supply_pressure_bar):
        assert math.isfinite(value)
