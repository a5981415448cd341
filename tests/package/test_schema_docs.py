"""The documentation tables are generated from the declarations, and the shipped copies are up to date."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from hurex_mj.cli.info import SCHEMA_BEGIN, SCHEMA_END, with_parameters, with_schema
from hurex_mj.core.fields import declared, range_text
from hurex_mj.core.resources import scenario_dir
from hurex_mj.physics.params import TwinParams, parameter_table
from hurex_mj.plant.patient import PatientKnee
from hurex_mj.sim import schema


def test_scenarios_readme_holds_the_generated_schema() -> None:
    readme = (scenario_dir() / "README.md").read_text(encoding="utf-8")
    assert with_schema(readme) == readme, "scenarios/README.md is out of date: run `make docs`"


def test_schema_tables_name_every_declared_key_with_its_range() -> None:
    text = schema.schema_markdown()
    for key in list(schema.param_keys()) + list(schema.PATIENT_KEYS) + list(schema.SENSOR_KEYS):
        assert f"`{key}`" in text, key
    # the patient's rest angle is declared once, in rad, and shown in degrees from that declaration
    rest = declared(PatientKnee)["rest_angle"]
    row = next(line for line in text.splitlines() if line.startswith("| `rest_angle_deg`"))
    assert range_text(math.degrees(rest.low), math.degrees(rest.high)) in row


def test_params_table_is_generated_from_the_declarations() -> None:
    table = parameter_table()
    for name, spec in declared(TwinParams).items():
        row = next(line for line in table.splitlines() if line.startswith(f"| `{name}` |"))
        assert spec.unit in row and spec.source in row


def test_the_generated_part_is_between_the_markers_only() -> None:
    readme = (scenario_dir() / "README.md").read_text(encoding="utf-8")
    assert readme.count(SCHEMA_BEGIN) == 1 and readme.count(SCHEMA_END) == 1
    before = readme.split(SCHEMA_BEGIN)[0]
    assert re.search(r"^## Shipped scenarios", before, re.M), "the hand-written part was lost"


def test_the_parameters_page_holds_the_generated_parameter_table() -> None:
    readme = Path(__file__).resolve().parents[2] / "docs" / "parameters.md"
    if not readme.is_file():
        pytest.skip("not run from a source checkout")
    text = readme.read_text(encoding="utf-8")
    assert with_parameters(text) == text, "docs/parameters.md is out of date: run `make docs`"
