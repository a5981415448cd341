"""Declared user-settable values: the one ``Field`` type (unit, range, source) and the one checker.

Every value a user can set (a twin parameter, a scenario key, a patient property, a
controller gain, a video option, a command-line flag) is declared once as a spec below,
with its unit, allowed range and source, and checked by :func:`check` (every spec's
``check`` method). A bad value raises :class:`FieldError`, a ``ValueError`` that names the
field, the value and the allowed range, and carries them as attributes. The schema tables
of the documentation are generated from the same declarations (:func:`spec_table`).

| spec | accepts |
|---|---|
| :class:`Field` | a finite real number (or a whole number, ``integer=True``) in [low, high], ends open when flagged |
| :class:`Choice` | one string of a fixed set |
| :class:`Text` | any string, or one that matches a pattern |
| :class:`Pair` | two numbers [flexor, extensor], each a :class:`Field` |
| :class:`Names` | a non-empty list of distinct strings of a fixed set |
| :class:`Flag` | true or false |

A dataclass declares its fields with :func:`declare` and checks them all in
``__post_init__`` with :func:`check_declared`.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import re
from collections.abc import Mapping
from collections.abc import Set as AbstractSet
from dataclasses import dataclass
from typing import Any, Iterable, Union


class InputError(ValueError):
    """Bad input from a user (a file, a key, an option, an argument): the command line
    reports it in one line with exit status 2. Any other exception is an internal error."""


class MissingInput(InputError, FileNotFoundError):
    """A file or scenario the user named does not exist (a user error, exit 2; an internal
    FileNotFoundError is not one)."""


class FieldError(InputError):
    """A value outside what its declaration allows. ``field`` is the name as the user wrote
    it (e.g. ``plant.shank_mass_kg``), ``value`` the value given, ``allowed`` the allowed set."""

    def __init__(self, field: str, value: Any, allowed: str, message: str) -> None:
        super().__init__(message)
        self.field = field
        self.value = value
        self.allowed = allowed


def _shown(value: Any) -> str:
    """repr of a value for a message, shortened when huge (a 400-digit integer stays one line)."""
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:12]}...({len(text)} characters)"


def _bound(value: float, inward: float) -> str:
    """`value` in 6 significant digits, rounded toward the inside of the range (`inward` +1 for
    a low end, -1 for a high end) where the nearest would fall outside: a printed bound is accepted."""
    text = f"{value:.6g}"
    if not math.isfinite(value) or value == 0.0 or (float(text) - value) * inward >= 0.0:
        return text
    step = 10.0 ** (math.floor(math.log10(abs(value))) - 5)
    text = f"{(math.ceil(value / step) if inward > 0 else math.floor(value / step)) * step:.6g}"
    return text if (float(text) - value) * inward >= 0.0 else repr(value)


def range_text(low: float, high: float, unit: str = "", *, low_open: bool = False,
               high_open: bool = False) -> str:
    """'[low, high] unit' with open ends as parentheses (infinite ends are always open); each
    end printed so that the printed number itself is inside (a bound in deg from one in rad
    is not rounded outward)."""
    left = "(" if low_open or low == -math.inf else "["
    right = ")" if high_open or high == math.inf else "]"
    return f"{left}{_bound(low, 1.0)}, {_bound(high, -1.0)}{right}" + (f" {unit}" if unit else "")


@dataclass(frozen=True)
class Field:
    """A number in `unit` within [low, high] (open ends when flagged; whole numbers with
    `integer`; `inf` itself allowed with `infinite`, e.g. "never" for an end time).
    `source` says where the range or the default comes from."""

    unit: str = ""
    low: float = -math.inf
    high: float = math.inf
    source: str = ""
    low_open: bool = False
    high_open: bool = False
    integer: bool = False
    infinite: bool = False

    def range_text(self, with_unit: bool = True) -> str:
        unit = self.unit if with_unit else ""
        if self.integer and math.isfinite(self.low) and math.isfinite(self.high):
            return f"[{int(self.low)}, {int(self.high)}]" + (f" {unit}" if unit else "")
        text = range_text(self.low, self.high, unit, low_open=self.low_open, high_open=self.high_open)
        return text.replace("inf)", "inf]") if self.infinite and self.high == math.inf else text

    def check(self, name: str, value: Any) -> float | int:
        """`value` (a float, or an int with `integer`) if allowed, else FieldError."""
        allowed = self.range_text()
        kind = "an integer" if self.integer else "a number"
        if (isinstance(value, bool) or not isinstance(value, numbers.Real)  # numpy scalars are Real
                or (self.integer and not isinstance(value, numbers.Integral))):
            raise FieldError(name, value, allowed, f"{name} must be {kind} in {allowed}, got {value!r}")
        shown_unit = f" {self.unit}" if self.unit else ""
        too_low = value <= self.low if self.low_open else value < self.low
        too_high = value >= self.high if self.high_open else value > self.high
        try:
            number = int(value) if self.integer else float(value)
        except OverflowError:  # an integer beyond any float
            number = math.inf
        infinite_ok = self.infinite and number == math.inf == self.high
        if (not isinstance(number, int) and not math.isfinite(number) and not infinite_ok) or too_low or too_high:
            raise FieldError(name, value, allowed,
                             f"{name} = {_shown(value)}{shown_unit} is outside the allowed range {allowed}")
        return number

    def scaled(self, factor: float, unit: str) -> "Field":
        """The same range in another unit: every bound times `factor` (e.g. rad -> deg)."""
        return dataclasses.replace(self, unit=unit, low=self.low * factor, high=self.high * factor)

    def describe(self) -> str:
        return self.range_text()


@dataclass(frozen=True)
class Choice:
    """One string of `choices`."""

    choices: tuple[str, ...]
    source: str = ""

    def check(self, name: str, value: Any) -> str:
        if not isinstance(value, str):
            raise FieldError(name, value, self.describe(), f"{name} = {value!r} must be a string, one of: "
                                                           f"{', '.join(self.choices)}")
        if value not in self.choices:
            raise FieldError(name, value, self.describe(),
                             f"{name} = {value!r} is not allowed; allowed values: {', '.join(self.choices)}")
        return value

    def describe(self) -> str:
        return "one of " + ", ".join(f"`{c}`" for c in self.choices)


@dataclass(frozen=True)
class Text:
    """A string; with `pattern`, one that matches it in full (`rule` says so in words)."""

    pattern: str = ""
    rule: str = ""
    source: str = ""

    def check(self, name: str, value: Any) -> str:
        if not isinstance(value, str):
            raise FieldError(name, value, self.describe(), f"{name} = {value!r} must be a string")
        if self.pattern and re.fullmatch(self.pattern, value) is None:
            raise FieldError(name, value, self.describe(), f"{name} = {value!r} is not allowed: {self.describe()}")
        return value

    def describe(self) -> str:
        return self.rule or (f"a string matching {self.pattern}" if self.pattern else "a string")


@dataclass(frozen=True)
class Flag:
    """True or false."""

    source: str = ""

    def check(self, name: str, value: Any) -> bool:
        if not isinstance(value, bool):
            raise FieldError(name, value, "true or false", f"{name} = {value!r} must be true or false")
        return value

    def describe(self) -> str:
        return "true or false"


def _is_list_of(value: Any, count: int) -> bool:
    """Whether `value` is an indexable list of `count` items (a list, tuple or array; not a
    string, a mapping or a set, whose length would let a wrong shape through)."""
    if isinstance(value, (str, bytes, Mapping, AbstractSet)) or not hasattr(value, "__len__"):
        return False
    return len(value) == count and hasattr(value, "__getitem__")


class _OfItems:
    """Unit and source of a spec whose values are each checked by one Field, `item`."""

    item: Field

    @property
    def unit(self) -> str:
        return self.item.unit

    @property
    def source(self) -> str:
        return self.item.source


@dataclass(frozen=True)
class Pair(_OfItems):
    """Two numbers [flexor, extensor], each checked by `item`."""

    item: Field

    def check(self, name: str, value: Any) -> tuple[float, float]:
        if not _is_list_of(value, 2):
            raise FieldError(name, value, self.describe(), f"{name} = {value!r} must be two numbers "
                                                           f"[flexor, extensor], each in {self.item.range_text()}")
        return (self.item.check(f"{name}[0]", value[0]), self.item.check(f"{name}[1]", value[1]))

    def describe(self) -> str:
        return f"two values, each in {self.item.range_text(with_unit=False)}"


@dataclass(frozen=True)
class Vector(_OfItems):
    """A fixed list of numbers, one per name of `names`, each checked by `item`."""

    names: tuple[str, ...]
    item: Field

    def check(self, name: str, value: Any) -> tuple[float, ...]:
        if not _is_list_of(value, len(self.names)):
            raise FieldError(name, value, self.describe(), f"{name} = {value!r} must be {len(self.names)} numbers "
                                                           f"[{', '.join(self.names)}], each in "
                                                           f"{self.item.range_text()}")
        return tuple(self.item.check(f"{name}[{k}] ({n})", v) for k, (n, v) in enumerate(zip(self.names, value)))

    def describe(self) -> str:
        return f"{len(self.names)} values [{', '.join(self.names)}], each in {self.item.range_text(with_unit=False)}"


@dataclass(frozen=True)
class Names:
    """A non-empty list of distinct strings, each one of `choices`."""

    choices: tuple[str, ...]
    source: str = ""

    def check(self, name: str, value: Any) -> tuple[str, ...]:
        if (not isinstance(value, (list, tuple)) or not value
                or len(set(map(str, value))) != len(value)):
            raise FieldError(name, value, self.describe(), f"{name} = {value!r} must be a non-empty list of "
                                                           f"distinct names from: {', '.join(self.choices)}")
        return tuple(Choice(self.choices).check(f"{name}[{k}]", v) for k, v in enumerate(value))

    def describe(self) -> str:
        return "a list from " + ", ".join(f"`{c}`" for c in self.choices)


Spec = Union[Field, Choice, Text, Flag, Pair, Vector, Names]


def check(name: str, value: Any, spec: Spec) -> Any:
    """The one checker: `value` as the spec allows it, else FieldError naming `name`."""
    return spec.check(name, value)


def check_number(name: str, value: Any, low: float = -math.inf, high: float = math.inf, unit: str = "", *,
                 low_open: bool = False, high_open: bool = False) -> float:
    """:func:`check` with an ad hoc :class:`Field`, for ranges that depend on other values
    (e.g. a knee angle within this twin's joint limit)."""
    return Field(unit, low, high, low_open=low_open, high_open=high_open).check(name, value)


# ---- declarations on dataclasses ----

def declare(default: Any, spec: Spec, doc: str = "") -> Any:
    """A dataclass field with default `default`, declared by `spec` (kept in its metadata)."""
    if isinstance(default, (list, dict, set)):
        raise TypeError("mutable defaults are not allowed; use a tuple")
    return dataclasses.field(default=default, metadata={"spec": spec, "doc": doc})


def declared(cls_or_obj: Any) -> dict[str, Spec]:
    """Name -> spec of every declared field of a dataclass (in declaration order)."""
    return {f.name: f.metadata["spec"] for f in dataclasses.fields(cls_or_obj) if "spec" in f.metadata}


def declared_docs(cls_or_obj: Any) -> dict[str, str]:
    """Name -> the one-line doc of every declared field of a dataclass (in declaration order)."""
    return {f.name: f.metadata.get("doc", "") for f in dataclasses.fields(cls_or_obj) if "spec" in f.metadata}


def check_declared(obj: Any, prefix: str = "") -> None:
    """Check every declared field of the frozen dataclass `obj` in place (numbers become
    plain floats or ints, so numpy scalars never reach the hot paths)."""
    for f in dataclasses.fields(obj):
        if "spec" not in f.metadata:
            continue
        value = getattr(obj, f.name)
        if value is None and f.default is None:  # optional and not given
            continue
        object.__setattr__(obj, f.name, f.metadata["spec"].check(prefix + f.name, value))


def require(obj: Any, names: Iterable[str]) -> None:
    """FieldError for the first of `names` that the dataclass `obj` leaves unset (None)."""
    specs = declared(obj)
    for name in names:
        if getattr(obj, name) is None:
            spec = specs[name]
            allowed = spec.range_text() if isinstance(spec, Field) else spec.describe()
            raise FieldError(name, None, allowed, f"{name} is missing; it is required ({allowed})")


def defaults(cls: Any) -> dict[str, Any]:
    """Name -> default of every declared field of a dataclass."""
    return {f.name: f.default for f in dataclasses.fields(cls) if "spec" in f.metadata}


def unknown_names(given: Iterable[str], known: Iterable[str]) -> list[str]:
    """The names of `given` that are not in `known`, sorted."""
    return sorted(set(given) - set(known))


# ---- documentation ----

def spec_unit(spec: Spec) -> str:
    return getattr(spec, "unit", "") or "-"


def spec_range(spec: Spec) -> str:
    if isinstance(spec, Field):
        return spec.range_text(with_unit=False) + (", integer" if spec.integer else "")
    return spec.describe()


def format_default(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "inf" if value == math.inf else f"{value:g}"
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(format_default(v) for v in value) + "]"
    if isinstance(value, str):
        return f'"{value}"'
    return str(value)


def spec_table(rows: Iterable[tuple[str, Spec, Any, str]], name_header: str = "key") -> str:
    """Markdown table of (name, spec, default, meaning) rows: name, default, unit, allowed, meaning / source."""
    lines = [f"| {name_header} | default | unit | allowed | meaning / source |", "|---|---|---|---|---|"]
    for name, spec, default, doc in rows:
        source = getattr(spec, "source", "")
        meaning = "; ".join(part for part in (doc, source) if part)
        lines.append(f"| `{name}` | {format_default(default)} | {spec_unit(spec)} | {spec_range(spec)} | {meaning} |")
    return "\n".join(lines)


__all__ = ["InputError", "MissingInput", "Field", "Choice", "Text", "Flag", "Pair", "Vector", "Names", "Spec", "FieldError", "check", "check_number",
           "range_text", "declare", "declared", "check_declared", "require", "defaults", "spec_table", "unknown_names"]
