"""The one validation helper of mmpc.plan: finite vectors and positive scalars, or ParameterError."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from mmpc.errors import ParameterError


def finite_vector(name: str, value: npt.ArrayLike, size: int | tuple[int, ...] | None = None) -> np.ndarray:
    """``value`` as a float array of one of the given sizes with finite entries (a fresh copy)."""
    try:
        arr = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r} is not a numeric vector") from None
    sizes = (size,) if isinstance(size, int) else size
    if sizes is not None and arr.size not in sizes:
        want = " or ".join(str(s) for s in sizes)
        raise ParameterError(f"{name} has {arr.size} entries, expected {want}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} = {arr.tolist()} must be finite (no NaN/inf)")
    return arr


def positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """``value`` as a finite float > 0 (or >= 0 with ``allow_zero``)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r} is not a number") from None
    if not np.isfinite(x) or x < 0.0 or (x == 0.0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ParameterError(f"{name} = {x} must be finite and {bound}")
    return x


def positive_vector(name: str, value: npt.ArrayLike, size: int) -> np.ndarray:
    """A scalar (broadcast) or ``size`` entries, each finite and > 0; the message names the entry."""
    try:
        arr = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r} is not numeric") from None
    if arr.size == 1:
        arr = np.full(size, arr[0])
    if arr.size != size:
        raise ParameterError(f"{name} has {arr.size} entries, expected 1 or {size}")
    for i, x in enumerate(arr):
        if not np.isfinite(x) or x <= 0.0:
            raise ParameterError(f"{name}[{i}] = {x} must be finite and > 0")
    return arr
