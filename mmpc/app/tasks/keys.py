"""Spec keys shared by several task kinds (one :class:`~mmpc.app.schema.Field` each)."""

from __future__ import annotations

from typing import Any

from mmpc.app.registry import REFERENCES
from mmpc.app.schema import NUM, NUM_OR_VEC, Field, nonneg, one_of, positive

__all__ = [
    "A_MAX",
    "DURATION",
    "EXCITATION_AMPLITUDE",
    "EXCITATION_HARMONICS",
    "EXCITATION_KEYS",
    "EXCITATION_PERIOD",
    "EXCITATION_TIME",
    "J_MAX",
    "REFERENCE",
    "TRAVEL_TIME",
    "V_MAX",
]


def _reference_kind(v: Any) -> str | None:
    return one_of(*REFERENCES.names())(v)


DURATION = Field(NUM, "simulated time [s]", required=True, check=positive)
REFERENCE = Field(
    (str,),
    "`step` (default), `ruckig` (jerk-limited, time-optimal), `line`; joint tasks: `min_time` (free-path minimum "
    "time), `waypoints`, `samples`, `fourier` (excitation)",
    check=_reference_kind,
)
V_MAX = Field(NUM_OR_VEC, "ruckig reference: velocity limit [rad/s or m/s]", check=positive)
A_MAX = Field(NUM_OR_VEC, "ruckig reference: acceleration limit", check=positive)
J_MAX = Field(NUM_OR_VEC, "ruckig reference: jerk limit", check=positive)
TRAVEL_TIME = Field(NUM, "base and mobile-manipulator tasks: time to travel the line [s]", check=positive)
EXCITATION_TIME = Field(NUM, "fourier reference: excitation length T [s] (then at rest at q_goal)", check=positive)
EXCITATION_AMPLITUDE = Field(NUM_OR_VEC, "fourier reference: amplitude A_j [rad] per joint", check=nonneg)
EXCITATION_PERIOD = Field(NUM, "fourier reference: period of the fundamental [s] (default T/2)", check=positive)
EXCITATION_HARMONICS = Field((int,), "fourier reference: number of harmonics H (default 3)", check=positive)
EXCITATION_KEYS = ("excitation_time", "excitation_amplitude", "excitation_period", "excitation_harmonics")
