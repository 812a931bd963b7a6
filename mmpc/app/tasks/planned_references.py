"""The joint-task ``[task] reference`` kinds planned on the robot's dynamics (docs/near_limit.md):

* ``min_time``: the free-path minimum-time motion q0 → q_goal (:func:`mmpc.plan.min_time_reference`) under the
  torque limits the plant honours (``[sim] tau_limit``, else the URDF's effort limits), the speed limits
  ``[task] v_max`` (else the URDF's) and the URDF's position limits, at ``[task] margin`` of the torque and
  speed limits, on ``[task] intervals`` intervals; verified on the RK4 plant at ``min(sim.dt, 1 ms)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mmpc.app.controllers.keys import vector
from mmpc.app.registry import REFERENCES, ReferenceKind
from mmpc.app.schema import NUM, Field, positive
from mmpc.app.tasks.references import JointContext
from mmpc.errors import MmpcError, SpecError
from mmpc.plan.min_time import min_time_reference

__all__ = ["INTERVALS", "MARGIN"]


def _fraction(v: Any) -> str | None:
    cause = positive(v)
    return cause if cause else (None if v <= 1.0 else f"must be in (0, 1] (a fraction of the limits; got {v})")


MARGIN = Field(
    NUM, "min_time / waypoints reference: fraction of the torque and speed limits it uses (default 1)", check=_fraction
)
INTERVALS = Field((int,), "min_time reference: intervals of the transcription (default 60)", check=positive)


def _torque(ctx: JointContext, where: str, kind: str) -> np.ndarray:
    if ctx.tau_limit is None:
        raise SpecError(f"{where} reference: '{kind}' needs torque limits ([sim] tau_limit, or the URDF's effort)")
    return ctx.tau_limit


def _joint_min_time(c: Any, q0: np.ndarray, q_goal: np.ndarray, where: str, ctx: JointContext) -> Any:
    tau = _torque(ctx, where, "min_time")
    v_max = None if c.v_max is None else vector(where, "v_max", c.v_max, q0.size)
    try:
        return min_time_reference(
            ctx.robot,
            q0,
            q_goal,
            tau,
            v_max=v_max,
            margin=1.0 if c.margin is None else float(c.margin),
            intervals=60 if c.intervals is None else int(c.intervals),
            check_dt=min(1e-3, ctx.dt),
        )
    except MmpcError as exc:
        raise SpecError(f"{where} reference = 'min_time': {exc}") from None


REFERENCES.register(
    ReferenceKind(
        "min_time", "free-path minimum time under the torque, speed and position limits", {"joint": _joint_min_time}
    )
)
