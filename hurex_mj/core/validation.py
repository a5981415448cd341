"""The one range check behind every "field = value unit is outside the allowed range" error."""

from __future__ import annotations

import math
import numbers
from typing import Any


def range_text(low: float, high: float, unit: str = "", *, low_open: bool = False,
               high_open: bool = False) -> str:
    """'[low, high] unit' with open ends as parentheses (infinite ends are always open)."""
    left = "(" if low_open or low == -math.inf else "["
    right = ")" if high_open or high == math.inf else "]"
    return f"{left}{low:g}, {high:g}{right}" + (f" {unit}" if unit else "")


def check_number(name: str, value: Any, low: float = -math.inf, high: float = math.inf, unit: str = "", *,
                 low_open: bool = False, high_open: bool = False) -> float:
    """`value` as a float if it is a finite real number in the range, else ValueError naming
    `name`, the value, the allowed range and the unit."""
    allowed = range_text(low, high, unit, low_open=low_open, high_open=high_open)
    shown_unit = f" {unit}" if unit else ""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):  # numpy scalars are Real
        raise ValueError(f"{name} must be a number in {allowed}, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} = {value!r}{shown_unit} is outside the allowed range {allowed}")
    too_low = value <= low if low_open else value < low
    too_high = value >= high if high_open else value > high
    if too_low or too_high:
        raise ValueError(f"{name} = {value!r}{shown_unit} is outside the allowed range {allowed}")
    return float(value)
