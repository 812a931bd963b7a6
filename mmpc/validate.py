"""The one validation module of mmpc: checks for constructors and public functions.

Every helper raises an :mod:`mmpc.errors` type (``ParameterError`` unless told otherwise through ``error``)
with a one-line message that names the parameter, its value and what it must be, and returns the value
converted (a float, an int, a fresh float array), so a constructor validates and normalises in one call::

    dt = positive("sim.dt", dt)                      # finite float > 0
    kp = vector("kp", kp, n)                         # a scalar broadcast to n entries, or n entries, finite
    steps = integer("pso.particles", particles, 1)   # an int >= 1 (not a bool)
    mode = one_of("camera", camera, CAMERA_MODES)
    require(model.existFrame(name), RobotLoadError, f"{path}: frame '{name}' does not exist")
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TypeVar

import numpy as np
import numpy.typing as npt

from mmpc.errors import MmpcError, ParameterError

__all__ = [
    "finite",
    "finite_vector",
    "integer",
    "nonnegative",
    "one_of",
    "positive",
    "positive_vector",
    "require",
    "vector",
]

T = TypeVar("T")


def require(ok: bool | np.bool_, error: type[MmpcError], message: str) -> None:
    """Raise ``error(message)`` unless ``ok``: the check behind every other helper, for the ones they do not cover."""
    if not ok:
        raise error(message)


def _number(name: str, value: object, error: type[MmpcError]) -> float:
    if isinstance(value, bool | str | bytes):
        raise error(f"{name} = {value!r} is not a number")
    try:
        return float(value)  # type: ignore[arg-type]  # any number-like object; anything else is the error below
    except (TypeError, ValueError):
        raise error(f"{name} = {value!r} is not a number") from None


def finite(name: str, value: object, *, error: type[MmpcError] = ParameterError) -> float:
    """``value`` as a finite float."""
    x = _number(name, value, error)
    require(math.isfinite(x), error, f"{name} = {x} must be finite (no NaN/inf)")
    return x


def positive(name: str, value: object, *, allow_zero: bool = False, error: type[MmpcError] = ParameterError) -> float:
    """``value`` as a finite float > 0 (or >= 0 with ``allow_zero``)."""
    x = _number(name, value, error)
    if not math.isfinite(x) or x < 0.0 or (x == 0.0 and not allow_zero):
        raise error(f"{name} = {x} must be finite and {'>= 0' if allow_zero else '> 0'}")
    return x


def nonnegative(name: str, value: object, *, error: type[MmpcError] = ParameterError) -> float:
    """``value`` as a finite float >= 0."""
    return positive(name, value, allow_zero=True, error=error)


def integer(name: str, value: object, minimum: int = 0, *, error: type[MmpcError] = ParameterError) -> int:
    """``value`` as an int >= ``minimum`` (an ``int`` or a NumPy integer; not a bool, not a float)."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise error(f"{name} = {value!r} must be an integer >= {minimum}")
    return int(value)


def one_of(name: str, value: object, choices: Sequence[T], *, error: type[MmpcError] = ParameterError) -> T:
    """``value``, which must equal one of ``choices`` (returned as that choice, so its type narrows)."""
    for choice in choices:
        if value == choice:
            return choice
    raise error(f"{name} = {value!r} must be one of {', '.join(map(str, choices))}")


def _array(name: str, value: npt.ArrayLike, error: type[MmpcError]) -> np.ndarray:
    try:
        return np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise error(f"{name} = {value!r} is not a numeric vector") from None


def finite_vector(
    name: str,
    value: npt.ArrayLike,
    size: int | tuple[int, ...] | None = None,
    *,
    error: type[MmpcError] = ParameterError,
) -> np.ndarray:
    """``value`` as a float array (a fresh copy) of one of the given sizes (None: any), with finite entries."""
    arr = _array(name, value, error)
    sizes = (size,) if isinstance(size, int) else size
    if sizes is not None and arr.size not in sizes:
        raise error(f"{name} has {arr.size} entries, expected {' or '.join(str(s) for s in sizes)}")
    require(bool(np.all(np.isfinite(arr))), error, f"{name} = {arr.tolist()} must be finite (no NaN/inf)")
    return arr


def vector(
    name: str,
    value: npt.ArrayLike,
    n: int,
    *,
    positive: bool = False,
    error: type[MmpcError] = ParameterError,
) -> np.ndarray:
    """``n`` finite floats (a fresh array): a scalar is broadcast; with ``positive`` each entry must be > 0
    (the message names the entry)."""
    arr = _array(name, value, error)
    if arr.size == 1:
        arr = np.full(n, arr[0])
    require(arr.size == n, error, f"{name} has {arr.size} entries, expected 1 or {n}")
    for i, x in enumerate(arr):
        if not np.isfinite(x) or (positive and x <= 0.0):
            raise error(f"{name}[{i}] = {x} must be finite{' and > 0' if positive else ''}")
    return arr


def positive_vector(
    name: str, value: npt.ArrayLike, size: int, *, error: type[MmpcError] = ParameterError
) -> np.ndarray:
    """A scalar (broadcast) or ``size`` entries, each finite and > 0; the message names the entry."""
    return vector(name, value, size, positive=True, error=error)
