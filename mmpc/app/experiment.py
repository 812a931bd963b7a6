"""Run a spec: the task kind's runner from the task registry (:data:`mmpc.app.registry.TASKS`).

A runner returns a :class:`~mmpc.app.results.RunResult`: the recording, the robot, typed metrics, and the
JSON-ready ``summary`` that ``mmpc run --json`` prints. The helpers below keep the spec-level entry points of
the joint task (:mod:`mmpc.app.tasks.joint`) for scripts written against them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mmpc.app.registry import TASKS, LawReport, load_builtin_kinds
from mmpc.app.results import RunResult
from mmpc.app.spec import Spec
from mmpc.app.tasks.joint import build_controller, joint_task, with_reference
from mmpc.app.tasks.joint import joint_reference as joint_reference
from mmpc.robot import Robot
from mmpc.sim import Recording

__all__ = ["Result", "build_joint_controller", "joint_reference", "joint_vector", "run_spec"]


@dataclass(frozen=True)
class Result:
    """A result given by its parts (figures of a recording made elsewhere): recording, summary, robot, extras."""

    recording: Recording
    summary: dict[str, Any]
    robot: Robot
    extras: dict[str, Any] = field(default_factory=dict)  # plot/render inputs (plans, markers, ...)


def run_spec(spec: Spec, progress: bool = False) -> RunResult:
    """Run the spec's task (its ``[task] kind``'s runner)."""
    load_builtin_kinds()
    kind = TASKS.get(spec.task_kind)
    assert kind is not None  # validated against the registry
    return kind.run(spec, progress)


def joint_vector(spec: Spec, name: str, n: int, robot: Robot) -> np.ndarray:
    """``[task] q0`` / ``q_goal`` / ``v0`` of a joint task (q0 and q_goal checked against the joint limits)."""
    task = joint_task(spec, robot)
    return {"q0": task.q0, "q_goal": task.q_goal, "v0": task.v0}[name]


def build_joint_controller(spec: Spec, robot: Robot, reference: Any) -> tuple[Any, LawReport]:
    """The spec's controller for a joint task on ``robot`` tracking ``reference``."""
    built = build_controller(with_reference(joint_task(spec, robot), reference))
    return built.controller, built.report
