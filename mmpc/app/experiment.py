"""Run a spec: the task kind's runner from the task registry (:data:`mmpc.app.registry.TASKS`), then the run's
clearance (:mod:`mmpc.app.scene_run`).

A runner returns a :class:`~mmpc.app.results.RunResult`: the recording, the robot, typed metrics, and the
JSON-ready ``summary`` that ``mmpc run --json`` prints.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from mmpc.app.registry import TASKS, load_builtin_kinds
from mmpc.app.results import RunResult
from mmpc.app.spec import Spec
from mmpc.robot import Robot
from mmpc.sim import Recording

__all__ = ["Result", "run_spec"]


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
    from mmpc.app.scene_run import check_srdf, with_clearance  # imports coal/the scene only when a run happens

    check_srdf(spec)  # before the run: its clearance reads the SRDF at the end
    return with_clearance(spec, kind.run(spec, progress))
