"""Spec keys shared by several controller kinds (one :class:`~mmpc.app.schema.Field` each), and the helpers
their builders share."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from mmpc.app.schema import NUM_OR_VEC, VEC, Field, finite_vector, nonneg, one_of, positive
from mmpc.control.gains import Horizon, horizon_from_gains
from mmpc.errors import MmpcError, SpecError

__all__ = [
    "COST",
    "EFFORT_ON",
    "KD",
    "KI",
    "KP",
    "MODEL",
    "MODEL_URDF",
    "OFFSET",
    "OMEGA0",
    "PARAMS",
    "RHO",
    "ZETA",
    "H",
    "as_spec_error",
    "horizons_of",
    "vector",
]

COST = Field(
    (str,), "predictive cost: `velocity` (eq. 2.34) or `effort` (eq. 2.81)", check=one_of("velocity", "effort")
)
EFFORT_ON = Field(
    (str,),
    "effort cost penalises `tracking` (a_cmd − ÿ_ref, default) or `absolute` a_cmd",
    check=one_of("tracking", "absolute"),
)
OMEGA0 = Field(NUM_OR_VEC, "natural frequency [rad/s] (with `zeta`)", check=positive)
ZETA = Field(NUM_OR_VEC, "damping ratio (with `omega0`)", check=positive)
H = Field(NUM_OR_VEC, "prediction horizon [s] (with `rho`)")
RHO = Field(NUM_OR_VEC, "weight factor (with `h`)")
KP = Field(NUM_OR_VEC, "proportional gain(s) [1/s²] (PID: N m/rad)")
KD = Field(NUM_OR_VEC, "derivative gain(s) [1/s] (PID: N m s/rad)")
KI = Field(NUM_OR_VEC, "PID integral gain(s) [N m/(rad s)]", check=nonneg)
PARAMS = Field(
    (dict,),
    "custom controller: keyword arguments of its constructor; fl-cmpc: reference, "
    "torque_margin, step_period, blocks, solver, delay, feedforward, brake_acceleration; base fl-cmpc: step_period, "
    "blocks, solver, "
    "wheel_speed_max "
    "(docs/beyond.md)",
)
# keys of [controller] read by the task, whatever the kind
OFFSET = Field(VEC, "base: point C offset [x_c^a, y_c^a] in the base frame [m]", check=finite_vector)
MODEL = Field(
    (str,),
    "mobile manipulator: the controllers' model, `decoupled` (thesis) or `coupled`",
    check=one_of("decoupled", "coupled"),
)
MODEL_URDF = Field(
    (str,),
    "mobile manipulator, [base_controller]: URDF of the bare base the decoupled "
    "base controller uses (default: the robot with its arm locked)",
)


def vector(where: str, name: str, value: Any, n: int) -> list[float]:
    """A scalar-or-array key as ``n`` floats; a wrong length is a SpecError naming the key (``where``:
    ``"<file>: [section]"``)."""
    if isinstance(value, list | tuple):
        if len(value) != n:
            raise SpecError(f"{where} {name}: has {len(value)} values, expected {n}")
        return [float(x) for x in value]
    return [float(value)] * n


def horizons_of(kp: Any, kd: Any, cost: str) -> list[Horizon | None]:
    """The (h, ρ) of eq. 4.11 per output, None where these gains are no predictive law of ``cost``."""
    out: list[Horizon | None] = []
    for a, b in zip(kp, kd, strict=True):
        try:
            out.append(horizon_from_gains(float(a), float(b), cost))
        except MmpcError:
            out.append(None)
    return out


@contextmanager
def as_spec_error(where: str) -> Iterator[None]:
    """A library error raised inside (ParameterError, PlanningError, ...) becomes one SpecError line naming
    ``where`` (``"<file>: [section]"``); a SpecError passes as it is."""
    try:
        yield
    except SpecError:
        raise
    except MmpcError as exc:
        raise SpecError(f"{where}: {exc}") from None
