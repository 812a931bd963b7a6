"""The built-in ``[task] reference`` kinds: ``step``, ``ruckig``, ``line``, ``min_time``, each with one builder per
task kind that offers it (a joint task: ``(task_config, q0, q_goal, where, context)``, the context a
:class:`JointContext`; a base task: ``(task_config, p_start, p_goal, where)``). The mobile manipulator's planner
takes the name itself (``line`` or ``ruckig``). The joint kinds that plan on the dynamics (``min_time``,
``waypoints``, ``samples``) live in :mod:`mmpc.app.tasks.planned_references`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mmpc.app.controllers.keys import vector
from mmpc.app.registry import REFERENCES, ReferenceKind
from mmpc.errors import MmpcError, SpecError
from mmpc.plan.trajectory import JointSetpoint, RuckigLine, RuckigProfile, StraightLine
from mmpc.robot import Robot

__all__ = ["JointContext", "reference_for"]


@dataclass(frozen=True)
class JointContext:
    """What a joint-task reference may need besides ``[task]``: the robot, the torque limits the plant honours
    (``[sim] tau_limit``, else the URDF's effort limits where finite; ``None`` when neither), the integration step
    [s] and the spec's folder (relative file names)."""

    robot: Robot
    tau_limit: np.ndarray | None
    dt: float
    folder: Path


def _missing(where: str, name: str) -> SpecError:
    return SpecError(f"{where} {name}: missing (a ruckig reference needs v_max, a_max, j_max)")


def _joint_step(c: Any, q0: np.ndarray, q_goal: np.ndarray, where: str, ctx: JointContext) -> Any:
    return JointSetpoint(q_goal)


def _joint_ruckig(c: Any, q0: np.ndarray, q_goal: np.ndarray, where: str, ctx: JointContext) -> Any:
    for name in ("v_max", "a_max", "j_max"):
        if getattr(c, name) is None:
            raise _missing(where, name)
    limits = [vector(where, name, getattr(c, name), q0.size) for name in ("v_max", "a_max", "j_max")]
    try:
        return RuckigProfile(q0, q_goal, *limits)
    except MmpcError as exc:
        raise SpecError(f"{where}: {exc}") from None


def _scalar(c: Any, where: str, name: str) -> float:
    value = getattr(c, name)
    if value is None:
        raise _missing(where, name)
    if isinstance(value, tuple):
        raise SpecError(f"{where} {name}: must be one number for a base task (a limit along the line)")
    return float(value)


def _base_step(c: Any, p_start: np.ndarray, p_goal: np.ndarray, where: str) -> Any:
    return JointSetpoint(p_goal)


def _base_line(c: Any, p_start: np.ndarray, p_goal: np.ndarray, where: str) -> Any:
    if c.travel_time is None:
        raise SpecError(f"{where} travel_time: missing (the time to travel the line, s)")
    return StraightLine(p_start, p_goal, c.travel_time)


def _base_ruckig(c: Any, p_start: np.ndarray, p_goal: np.ndarray, where: str) -> Any:
    limits = [_scalar(c, where, name) for name in ("v_max", "a_max", "j_max")]
    return RuckigLine(p_start, p_goal, *limits, min_duration=c.travel_time)


def reference_for(task_kind: str, name: str) -> Any | None:
    """The builder of reference ``name`` for ``task_kind``, or None when that task does not offer it."""
    kind = REFERENCES.get(name)
    return None if kind is None else kind.builders.get(task_kind)


REFERENCES.register(ReferenceKind("step", "a set point at the goal", {"joint": _joint_step, "base": _base_step}))
REFERENCES.register(
    ReferenceKind("ruckig", "jerk-limited, time-optimal", {"joint": _joint_ruckig, "base": _base_ruckig})
)
REFERENCES.register(ReferenceKind("line", "a straight line in travel_time", {"base": _base_line}))
