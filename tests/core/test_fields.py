"""The one checker: every spec accepts exactly its declared set and names the field, value and range."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hurex_mj.core.fields import Choice, Field, FieldError, Flag, Names, Pair, Text, Vector, check, range_text


@pytest.mark.parametrize("spec, good, bad", [
    (Field("s", 0.0, 1.0), [0.0, 0.5, 1.0, np.float64(0.25), 1], [-1e-12, 1.0 + 1e-12, math.nan, math.inf]),
    (Field("s", 0.0, 1.0, low_open=True, high_open=True), [1e-12, 0.999], [0.0, 1.0]),
    (Field("", 1, 9, integer=True), [1, 9, np.int64(3)], [0, 10, 2.5, 3.0]),
])
def test_numbers_inside_the_range_pass_and_outside_fail(spec, good, bad):
    for value in good:
        assert check("x", value, spec) == value
        assert type(check("x", value, spec)) is (int if spec.integer else float)
    for value in bad:
        with pytest.raises(FieldError) as info:
            check("x", value, spec)
        assert info.value.field == "x" and info.value.allowed == spec.range_text() and info.value.value is value
        assert isinstance(info.value, ValueError)
        assert "x" in str(info.value) and spec.range_text() in str(info.value)


@pytest.mark.parametrize("value", [True, "1.0", None, [1.0]])
def test_non_numbers_are_not_numbers(value):
    with pytest.raises(FieldError, match="must be a number"):
        Field("s", 0.0, 1.0).check("x", value)


def test_range_text_writes_open_ends_as_parentheses():
    assert range_text(0.0, 1.0, "s", low_open=True) == "(0, 1] s"
    assert range_text(-math.inf, math.inf) == "(-inf, inf)"
    assert Field("", 0, 2 ** 32 - 1, integer=True).range_text() == "[0, 4294967295]"


def test_scaled_converts_the_bounds_not_the_openness():
    deg = Field("rad", 0.0, math.pi, low_open=True).scaled(180.0 / math.pi, "deg")
    assert (deg.unit, deg.low, deg.high, deg.low_open) == ("deg", 0.0, 180.0, True)


def test_the_other_specs():
    assert Choice(("a", "b")).check("c", "b") == "b"
    with pytest.raises(FieldError, match="allowed values: a, b"):
        Choice(("a", "b")).check("c", "z")
    assert Pair(Field("", 0.0, 4.0)).check("p", [1, 2.5]) == (1.0, 2.5)
    with pytest.raises(FieldError, match=r"p\[1\]"):
        Pair(Field("", 0.0, 4.0)).check("p", [1.0, 5.0])
    with pytest.raises(FieldError, match="two numbers"):
        Pair(Field("", 0.0, 4.0)).check("p", "12")
    assert Names(("pid", "ff_pid")).check("n", ["ff_pid"]) == ("ff_pid",)
    for bad in ([], ["pid", "pid"], ["lqr"], "pid"):
        with pytest.raises(FieldError):
            Names(("pid", "ff_pid")).check("n", bad)
    assert Flag().check("f", False) is False
    with pytest.raises(FieldError):
        Flag().check("f", 1)
    name = Text(r"[a-z]+", "lower-case letters")
    assert name.check("name", "abc") == "abc"
    with pytest.raises(FieldError, match="lower-case letters"):
        name.check("name", "../abc")


@pytest.mark.parametrize("value", [{"": 0, "0": 0}, {1.0, 2.0}, "ab", b"ab", 3.0, [1.0], (1.0, 2.0, 3.0)])
def test_pair_and_vector_reject_anything_but_a_list_of_the_right_length(value):
    """A mapping or a set of the right length once raised KeyError/TypeError (found by hypothesis)."""
    with pytest.raises(FieldError, match="must be"):
        Pair(Field("-", 0.0, 2.0)).check("area_scale", value)
    with pytest.raises(FieldError, match="must be"):
        Vector(("a", "b"), Field("-", 0.0, 2.0)).check("v", value)


def test_every_printed_bound_of_a_scenario_key_is_itself_accepted():
    """Issue 26 item 11: a bound in deg from one in rad was printed rounded outward
    (`rate_deg_s = 57.2958 deg/s is outside the allowed range [-57.2958, 57.2958] deg/s`)."""
    import re

    from hurex_mj.core.fields import Field
    from hurex_mj.plant import faults
    from hurex_mj.sim import schema
    from hurex_mj.tasks.references import REFERENCES

    tables = [schema.param_keys(), schema.run_keys()]
    tables += [schema.reference_keys(kind) for kind in REFERENCES]
    tables += [schema.fault_keys(kind) for kind in faults.FAULT_CLASSES]
    tables += [schema.disturbance_keys(kind) for kind in schema.DISTURBANCE_CLASSES]
    checked = 0
    for keys in tables:
        for key in keys.values():
            spec = key.spec
            if not isinstance(spec, Field) or spec.integer:
                continue
            low, high = re.match(r"^[\[(](\S+), (\S+?)[\])]", spec.range_text()).groups()
            for text, is_open in ((low, spec.low_open), (high, spec.high_open)):
                if "inf" not in text and not is_open:
                    spec.check(key.toml, float(text))  # raises if the printed bound is outside
                    checked += 1
    assert checked > 50
