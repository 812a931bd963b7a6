"""Spec keys shared by several task kinds (one :class:`~mmpc.app.schema.Field` each)."""

from __future__ import annotations

from typing import Any

from mmpc.app.registry import REFERENCES
from mmpc.app.schema import NUM, NUM_OR_VEC, Field, one_of, positive

__all__ = ["A_MAX", "DURATION", "J_MAX", "REFERENCE", "TRAVEL_TIME", "V_MAX"]


def _reference_kind(v: Any) -> str | None:
    return one_of(*REFERENCES.names())(v)


DURATION = Field(NUM, "simulated time [s]", required=True, check=positive)
REFERENCE = Field(
    (str,),
    "`step` (default), `ruckig` (jerk-limited, time-optimal), `line`; joint tasks: `min_time` (free-path minimum time)",
    check=_reference_kind,
)
V_MAX = Field(NUM_OR_VEC, "ruckig reference: velocity limit [rad/s or m/s]", check=positive)
A_MAX = Field(NUM_OR_VEC, "ruckig reference: acceleration limit", check=positive)
J_MAX = Field(NUM_OR_VEC, "ruckig reference: jerk limit", check=positive)
TRAVEL_TIME = Field(NUM, "base and mobile-manipulator tasks: time to travel the line [s]", check=positive)
