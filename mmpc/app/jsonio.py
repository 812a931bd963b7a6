"""JSON output of mmpc: NaN/inf become null, numpy arrays and scalars become lists and floats."""

from __future__ import annotations

import json
import math
from typing import Any


def jsonable(x: Any) -> Any:
    """``x`` with every non-finite float replaced by None and numpy values turned into Python ones."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if hasattr(x, "tolist"):
        return jsonable(x.tolist())
    return x


def dumps(obj: Any) -> str:
    """Strict JSON (no NaN) of ``obj``."""
    return json.dumps(jsonable(obj), allow_nan=False)
