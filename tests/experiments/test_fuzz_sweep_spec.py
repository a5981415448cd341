"""Fuzzing the sweep spec loader (hypothesis): any spec is a SweepSpec whose first cases build, or a SweepError naming a key.

Built from the real spec schema: every table's real keys (top level, [design], [[axis]],
[scenario], [report], [answer]) with values drawn from numbers inside and far outside
their ranges, NaN and infinities, strings, booleans, lists and nested tables, plus
unknown keys; axis keys drawn from real scenario keys of every table, controllers' gains
and made-up ones. Nothing may escape as another exception (an internal error), and a
SweepError must name the offending key (``key``, shown in the message).
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from hurex_mj.core.fields import InputError  # noqa: E402
from hurex_mj.experiments.sweep import spec as spec_module  # noqa: E402
from hurex_mj.experiments.sweep.design import build_cases  # noqa: E402
from hurex_mj.experiments.sweep.spec import SweepError, load_sweep, parse_sweep  # noqa: E402

NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**20, 10**20),
                    st.sampled_from([0, 1, 2, 3, -1, 0.5, 1.5, 1e-6, 5e-5, 1e9, 4294967295, 2**63]))
VALUES = st.one_of(
    NUMBERS, st.booleans(), st.text(max_size=12), st.lists(NUMBERS, max_size=4), st.just([]),
    st.lists(st.one_of(st.text(max_size=4), st.booleans(), NUMBERS), max_size=4),
    st.dictionaries(st.text(max_size=6), st.integers(), max_size=2),
    st.sampled_from(["grid", "random", "latin_hypercube", "uniform", "log_uniform", "normal", "integer", "linear",
                     "log", "pid", "ff_pid", "nominal_sine", "gait_patient", "rmse_deg"]))
AXIS_NAMES = ["plant.shank_mass_scale", "plant.knee_friction_scale", "plant.shank_mass_kg", "sensors.knee_noise_deg",
              "run.seed", "run.duration_s", "reference.period_s", "reference.amplitude_deg",
              "reference.stride_period_s", "nominal.valve_area_max_m2", "valves.area_scale", "safety.enabled",
              "safety.torque_limit_nm", "controller.pid.force_kp", "controller.ff_pid.stiffness", "patient.stiffness",
              "disturbance.peak_nm", "faults.start_s", "name.x", "plant", "Plant.x", "plant.no_such_key", "a.b.c.d"]
AXIS_KEYS = st.one_of(st.sampled_from(AXIS_NAMES), st.text(max_size=20))


def _table(keys, values=VALUES) -> st.SearchStrategy:
    names = st.one_of(st.sampled_from(list(keys)), st.text(min_size=1, max_size=10))
    return st.dictionaries(names, values, max_size=5)


GOOD_NUMBERS = st.one_of(st.floats(0.0, 2.0), st.integers(0, 20), st.sampled_from([1e-6, 5e-5, 0.5, 1.5, 16.0]))
#: Axes a valid spec may sweep, with values inside their ranges.
GOOD_AXES = {"plant.shank_mass_scale": (0.5, 1.5), "plant.knee_friction_scale": (0.5, 1.5),
             "sensors.knee_noise_deg": (0.0, 1.0), "run.seed": (0, 1000), "nominal.valve_area_max_m2": (1e-6, 5e-5),
             "controller.pid.force_kp": (0.5, 2.0), "plant.shank_mass_kg": (2.0, 6.0)}


@st.composite
def _valid_axis(draw, design: str) -> dict:
    key = draw(st.sampled_from(sorted(GOOD_AXES)))
    low, high = GOOD_AXES[key]
    if key == "run.seed":
        return ({"key": key, "values": draw(st.lists(st.integers(0, 99), min_size=1, max_size=3, unique=True))}
                if design == "grid" else {"key": key, "distribution": "integer", "low": low, "high": high})
    if design == "grid":
        if draw(st.booleans()):
            return {"key": key, "values": draw(st.lists(st.floats(low, high), min_size=1, max_size=3, unique=True))}
        return {"key": key, "low": low, "high": high, "count": draw(st.integers(1, 4)),
                "spacing": draw(st.sampled_from(["linear", "log"])) if low > 0 else "linear"}
    dist = draw(st.sampled_from(["uniform", "log_uniform", "normal"] if low > 0 else ["uniform"]))
    if dist == "normal":
        return {"key": key, "distribution": dist, "mean": (low + high) / 2, "std": (high - low) / 8, "low": low,
                "high": high}
    return {"key": key, "distribution": dist, "low": low, "high": high}


@st.composite
def _valid_spec(draw) -> dict:
    design = draw(st.sampled_from(list(spec_module.DESIGNS)))
    spec = {"base": draw(st.sampled_from(["nominal_sine", "gait_patient", "step_response"])),
            "design": {"kind": design} if design == "grid" else {"kind": design, "cases": draw(st.integers(1, 5)),
                                                                  "seed": draw(st.integers(0, 99))}}
    axes = draw(st.lists(_valid_axis(design), min_size=1, max_size=3, unique_by=lambda a: a["key"]))
    spec["axis"] = axes
    if draw(st.booleans()):
        spec["controllers"] = draw(st.lists(st.sampled_from(["pid", "ff_pid"]), min_size=1, max_size=2, unique=True))
    if draw(st.booleans()):
        spec["report"] = {"within_deg": draw(st.floats(0.01, 5.0)), "worst": draw(st.integers(0, 5))}
    if draw(st.booleans()):
        spec["scenario"] = {"run": {"duration_s": draw(st.floats(0.5, 5.0))}}
    if design == "grid" and draw(st.booleans()):
        spec["answer"] = {"axis": axes[0]["key"], "controller": spec.get("controllers", ["pid"])[0],
                          "at_most": draw(st.floats(0.1, 5.0))}
    return spec


def _paths(node, prefix=()):
    """Every (path to a table or list, key or index) in a nested spec."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield prefix, k
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield prefix, i
            yield from _paths(v, prefix + (i,))


@st.composite
def _mutated(draw) -> dict:
    """A valid spec with 0-3 mutations: a value replaced by anything, a key deleted, or a
    key added (a real key of that table or made up)."""
    spec = draw(_valid_spec())
    for _ in range(draw(st.integers(0, 3))):
        places = list(_paths(spec))
        path, key = draw(st.sampled_from(places))
        parent = spec
        for step in path:
            parent = parent[step]
        action = draw(st.sampled_from(["replace", "replace", "delete", "add"]))
        if action == "replace":
            parent[key] = draw(VALUES | AXIS_KEYS)
        elif action == "delete" and isinstance(parent, dict):
            del parent[key]
        elif isinstance(parent, dict):
            real = list(spec_module.AXIS_KEYS) + list(spec_module.DESIGN_KEYS) + list(spec_module.SPEC_KEYS) + \
                list(spec_module.REPORT_KEYS) + list(spec_module.ANSWER_KEYS) + list(spec_module.SPEC_TOP_LEVEL)
            parent[draw(st.sampled_from(real) | st.text(min_size=1, max_size=8))] = draw(VALUES)
    return spec


SPECS = _mutated()
#: Cases built per valid spec: enough to exercise the design and the scenario checks, quick.
CASES_BUILT = 2


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(SPECS)
@example({"base": "nominal_sine", "design": {"kind": "grid"}, "axis": [{"key": "plant.shank_mass_scale", "values": [1.0]}],
          "scenario": {"run": "fast"}})  # found by this test: an internal TypeError before the fix
def test_any_sweep_spec_is_valid_or_a_sweep_error_naming_a_key(data):
    try:
        spec = parse_sweep(data, name="fuzz")
        cases = build_cases(spec, limit=CASES_BUILT)
    except SweepError as exc:  # the command line prints it as one line with exit status 2
        text = " ".join(str(exc).split())
        assert exc.key, f"no key named: {text}"
        assert exc.key.split("[")[0].split(".")[0] in text or exc.key in text, (exc.key, text)
        return
    except InputError as exc:  # only a SweepError may come out: it names the key
        raise AssertionError(f"an InputError that is not a SweepError naming a key: {exc!r}") from exc
    assert spec.axes and cases and len(cases) <= CASES_BUILT
    for case in cases:
        assert math.isfinite(case.scenario.plant.shank_mass)


SPEC_TEXT = ('base = "nominal_sine"\n[design]\nkind = "grid"\n[[axis]]\nkey = "plant.shank_mass_scale"\n'
             'values = [0.5, 1.5]\n')


@settings(max_examples=100, deadline=None)
@given(st.one_of(st.binary(max_size=200),
                 st.tuples(st.integers(0, len(SPEC_TEXT)), st.text(max_size=20)).map(
                     lambda cut: (SPEC_TEXT[:cut[0]] + cut[1] + SPEC_TEXT[cut[0]:]).encode("utf-8", "surrogatepass"))))
def test_any_file_is_a_spec_or_a_sweep_error_naming_the_file(content):
    """Bytes that are not UTF-8, not TOML or a spec with text spliced in: a SweepError naming the file."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzz.toml"
        path.write_bytes(content)
        try:
            spec = load_sweep(path)
        except SweepError as exc:
            assert str(path) in str(exc)
            return
        assert spec.base.is_file() and spec.axes
