"""Keys of a spec section as typed dataclass fields: accepted TOML types, doc, default, check.

A config dataclass declares its keys with :func:`key`; :func:`fields_of` reads them back as :class:`Field`
objects, :func:`check_value` validates one TOML value against its field (one-line :class:`SpecError`), and
:func:`parse` turns a validated table into the frozen dataclass. Shared keys (the gains ``kp``/``kd``, the
reference limits) are one :class:`Field` object reused by every dataclass that reads them.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from mmpc.errors import SpecError

__all__ = [
    "NUM",
    "NUM_OR_VEC",
    "VEC",
    "Check",
    "Field",
    "check_value",
    "fields_of",
    "finite_vector",
    "finite_vector_or_number",
    "key",
    "nonneg",
    "one_of",
    "parse",
    "positive",
    "type_name",
]

Check = Callable[[Any], str | None]  # returns the cause when the value is bad
NUM = (int, float)
VEC = (list,)
NUM_OR_VEC = (int, float, list)
T = TypeVar("T")


@dataclass(frozen=True)
class Field:
    """One key of a section: accepted types, whether it is required, what it means, its check."""

    types: tuple[type, ...]
    doc: str
    required: bool = False
    check: Check | None = None
    names: bool = False  # an array of names (strings), not of numbers
    tables: bool = False  # an array of tables (``[[section.key]]``), checked by ``check``
    rows: bool = False  # an array of arrays of numbers (waypoints), not of numbers


def key(field: Field, default: Any = None) -> Any:
    """A dataclass field reading the spec key ``field`` (default ``default`` when the spec omits it)."""
    if isinstance(default, list | dict):
        raise TypeError("use a tuple or None as the default of a spec key")
    return dataclasses.field(default=default, metadata={"spec": field})


def fields_of(cls: type) -> dict[str, Field]:
    """The spec keys a config dataclass reads, in declaration order."""
    return {f.name: f.metadata["spec"] for f in dataclasses.fields(cls) if "spec" in f.metadata}


def positive(v: Any) -> str | None:
    for x in v if isinstance(v, list) else [v]:
        if not math.isfinite(x) or x <= 0:
            return f"must be > 0 (got {x})"
    return None


def nonneg(v: Any) -> str | None:
    for x in v if isinstance(v, list) else [v]:
        if not math.isfinite(x) or x < 0:
            return f"must be >= 0 (got {x})"
    return None


def finite_vector(v: Any) -> str | None:
    for x in v:
        if not math.isfinite(x):
            return f"contains {x}: NaN and inf are not allowed"
    return None


def finite_vector_or_number(v: Any) -> str | None:
    return finite_vector(v if isinstance(v, list) else [v])


def one_of(*options: str) -> Check:
    def check(v: Any) -> str | None:
        return None if v in options else f"must be one of {', '.join(map(repr, options))} (got {v!r})"

    return check


def type_name(types: tuple[type, ...]) -> str:
    names = {int: "integer", float: "number", str: "string", list: "array", dict: "table", bool: "boolean"}
    return " or ".join(dict.fromkeys(names[t] for t in types))


def check_value(where: str, field: Field, value: Any) -> Any:
    """``value`` checked against ``field`` (ints become floats where numbers are accepted); ``where`` names
    the key in the error (``"<file>: [section] key"``)."""
    if (isinstance(value, bool) and bool not in field.types) or not isinstance(value, field.types):
        raise SpecError(f"{where}: expected {type_name(field.types)}, got {type(value).__name__} {value!r}")
    if isinstance(value, int) and not -(2**63) <= value < 2**63:
        raise SpecError(f"{where}: integer {value} is out of range")
    if isinstance(value, int) and float in field.types and int in field.types:
        value = float(value)
    if isinstance(value, list) and field.rows:
        if not value or not all(
            isinstance(r, list) and r and all(isinstance(x, int | float) and not isinstance(x, bool) for x in r)
            for r in value
        ):
            raise SpecError(f"{where}: expected an array of arrays of numbers (one row per point), got {value!r}")
        value = [[float(x) for x in r] for r in value]
    elif isinstance(value, list):
        if field.tables:
            if not all(isinstance(x, dict) for x in value):
                raise SpecError(f"{where}: expected an array of tables, got {value!r}")
        elif field.names:
            if not all(isinstance(x, str) for x in value):
                raise SpecError(f"{where}: expected an array of joint names, got {value!r}")
        elif all(isinstance(x, int | float) and not isinstance(x, bool) for x in value):
            if any(isinstance(x, int) and not -(2**63) <= x < 2**63 for x in value):
                raise SpecError(f"{where}: an integer of {value!r} is out of range")
            value = [float(x) for x in value]
        else:
            raise SpecError(f"{where}: expected an array of numbers, got {value!r}")
    if field.check is not None:
        cause = field.check(value)
        if cause:
            raise SpecError(f"{where}: {cause}")
    return value


def _frozen(value: Any) -> Any:
    if isinstance(value, list):
        return tuple(_frozen(v) for v in value)
    if isinstance(value, dict):
        return {k: _frozen(v) for k, v in value.items()}
    return value


def parse(cls: type[T], table: Mapping[str, Any]) -> T:
    """The config dataclass ``cls`` of an already validated table (keys ``cls`` does not read are skipped)."""
    known = fields_of(cls)
    return cls(**{k: _frozen(v) for k, v in table.items() if k in known})


def where_of(path: Path, section: str, name: str | None = None) -> str:
    return f"{path}: [{section}]" + (f" {name}" if name else "")
