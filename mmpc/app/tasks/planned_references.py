"""The joint-task ``[task] reference`` kinds planned on the robot's dynamics (docs/near_limit.md):

* ``min_time``: the free-path minimum-time motion q0 → q_goal (:func:`mmpc.plan.min_time_reference`) under the
  torque limits the plant honours (``[sim] tau_limit``, else the URDF's effort limits), the speed limits
  ``[task] v_max`` (else the URDF's) and the URDF's position limits, at ``[task] margin`` of the torque and
  speed limits, on ``[task] intervals`` intervals; verified on the RK4 plant at ``min(sim.dt, 1 ms)``;
* ``waypoints``: the path q0 → ``[task] waypoints`` (or the rows of ``waypoints_file``, .csv or .npz) → q_goal
  (a point equal to q0 or q_goal at an end is not repeated), retimed by TOPP-RA
  (:func:`mmpc.plan.retime_waypoints`) under the torque limits above, ``[task] v_max`` and ``a_max`` (each
  optional; the URDF's speed limits when ``v_max`` is not given), at ``margin`` of them;
* ``samples``: a sampled trajectory from ``[task] samples_file`` (.npz with t, q[, v, a]; .csv rows t, q[, v,
  a]), which must start at q0 and end at q_goal (:func:`mmpc.plan.load_samples`).

Relative file names are relative to the spec's folder.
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
from mmpc.plan.retime import load_samples, load_waypoints, retime_waypoints

__all__ = ["INTERVALS", "MARGIN", "PLANNED", "SAMPLES_FILE", "WAYPOINTS", "WAYPOINTS_FILE"]

#: the reference kinds of this module (``mmpc run --json`` reports their duration under ``task.reference``)
PLANNED = ("min_time", "waypoints", "samples")


def _fraction(v: Any) -> str | None:
    cause = positive(v)
    return cause if cause else (None if v <= 1.0 else f"must be in (0, 1] (a fraction of the limits; got {v})")


MARGIN = Field(
    NUM, "min_time / waypoints reference: fraction of the torque and speed limits it uses (default 1)", check=_fraction
)
INTERVALS = Field((int,), "min_time reference: intervals of the transcription (default 60)", check=positive)


WAYPOINTS = Field((list,), "waypoints reference: joint positions between q0 and q_goal, one row each [rad]", rows=True)
WAYPOINTS_FILE = Field((str,), "waypoints reference: a .csv (n values per row) or .npz (array waypoints)")
SAMPLES_FILE = Field((str,), "samples reference: a .npz (t, q[, v, a]) or .csv (rows t, q[, v, a])")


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


def _joint_waypoints(c: Any, q0: np.ndarray, q_goal: np.ndarray, where: str, ctx: JointContext) -> Any:
    n = q0.size
    if (c.waypoints is None) == (c.waypoints_file is None):
        raise SpecError(f"{where} reference = 'waypoints': give one of waypoints or waypoints_file")
    try:
        if c.waypoints is not None:
            inner = np.asarray(c.waypoints, float)
            if inner.ndim != 2 or inner.shape[1] != n:
                raise SpecError(f"{where} waypoints: every row needs {n} values (one per joint)")
        else:
            inner = load_waypoints(ctx.folder / c.waypoints_file, n)
        rows = [q0] + [r for r in inner] + [q_goal]
        v_lim = ctx.robot.model.velocityLimit
        v_max = (
            vector(where, "v_max", c.v_max, n)
            if c.v_max is not None
            else (v_lim.copy() if np.all(np.isfinite(v_lim) & (v_lim > 0)) else None)
        )
        a_max = None if c.a_max is None else vector(where, "a_max", c.a_max, n)
        return retime_waypoints(
            ctx.robot,
            np.array(rows),
            tau_max=ctx.tau_limit,
            v_max=v_max,
            a_max=a_max,
            margin=1.0 if c.margin is None else float(c.margin),
            check_dt=min(1e-3, ctx.dt),
        )
    except SpecError:
        raise
    except MmpcError as exc:
        raise SpecError(f"{where} reference = 'waypoints': {exc}") from None


def _joint_samples(c: Any, q0: np.ndarray, q_goal: np.ndarray, where: str, ctx: JointContext) -> Any:
    if c.samples_file is None:
        raise SpecError(f"{where} samples_file: missing (a samples reference reads its trajectory from a file)")
    try:
        ref = load_samples(ctx.folder / c.samples_file, q0.size)
    except MmpcError as exc:
        raise SpecError(f"{where} samples_file: {exc}") from None
    for name, want, got in (("q0", q0, ref.start), ("q_goal", q_goal, ref.goal)):
        if np.max(np.abs(want - got)) > 1e-6:
            which = "first" if name == "q0" else "last"
            raise SpecError(f"{where} samples_file: its {which} q {got.tolist()} is not {name} = {want.tolist()}")
    return ref


REFERENCES.register(
    ReferenceKind(
        "min_time", "free-path minimum time under the torque, speed and position limits", {"joint": _joint_min_time}
    )
)
REFERENCES.register(
    ReferenceKind("waypoints", "a joint path through waypoints, retimed by TOPP-RA", {"joint": _joint_waypoints})
)
REFERENCES.register(ReferenceKind("samples", "a sampled trajectory from a file", {"joint": _joint_samples}))
