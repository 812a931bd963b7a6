"""The ``[task] kind = "joint"`` task: an arm moves from q0 to q_goal (thesis chapter 2).

:func:`joint_task` assembles the :class:`JointTask` of a spec once (robot, q0, v0, q_goal, reference, settings,
plant robot, band); :func:`build_controller` turns it and a ``[controller]`` into a controller through the
controller registry; :func:`run_joint` simulates and summarises. ``mmpc tune``, ``mmpc robustness`` and the
chapter 2 report build their runs from the same :class:`JointTask`.
"""

# ruff: noqa: RUF009  (schema.key() returns a dataclasses.field carrying the spec key)
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from mmpc import metrics
from mmpc.app.build import build_plant_robot, build_robot, build_settings, effort_excess, metadata
from mmpc.app.registry import TASKS, BuiltController, TaskKind
from mmpc.app.results import Completion, RunResult, StepMetrics
from mmpc.app.schema import VEC, Field, finite_vector, key
from mmpc.app.spec import ControllerSection, Spec, vector
from mmpc.app.tasks import keys as k
from mmpc.app.tasks.references import reference_for
from mmpc.errors import SpecError
from mmpc.metrics import BandMode
from mmpc.robot import Robot
from mmpc.sim import ArmPlant, Recording, SimSettings, simulate

__all__ = [
    "JointTask",
    "JointTaskConfig",
    "band_text",
    "build_controller",
    "joint_completion",
    "joint_metrics",
    "joint_reference",
    "joint_task",
    "run_joint",
    "simulate_joint",
    "with_reference",
]


@dataclass(frozen=True)
class JointTaskConfig:
    """``[task]`` of a joint task."""

    duration: float = key(k.DURATION)
    q0: tuple[float, ...] | None = key(
        Field(VEC, "joint task: initial configuration (nq values) [rad]", check=finite_vector)
    )
    v0: tuple[float, ...] | None = key(
        Field(VEC, "joint task: initial velocity (nv values) [rad/s]", check=finite_vector)
    )
    q_goal: tuple[float, ...] | None = key(
        Field(VEC, "joint task: goal configuration (nq values) [rad]", check=finite_vector)
    )
    reference: str = key(k.REFERENCE, "step")
    v_max: Any = key(k.V_MAX)
    a_max: Any = key(k.A_MAX)
    j_max: Any = key(k.J_MAX)
    excitation_time: Any = key(k.EXCITATION_TIME)
    excitation_amplitude: Any = key(k.EXCITATION_AMPLITUDE)
    excitation_period: Any = key(k.EXCITATION_PERIOD)
    excitation_harmonics: Any = key(k.EXCITATION_HARMONICS)


@dataclass(frozen=True)
class JointTask:
    """Everything a joint-task run needs but the controller; ``spec`` names the file in errors."""

    spec: Spec
    robot: Robot
    q0: np.ndarray
    v0: np.ndarray
    q_goal: np.ndarray
    reference: Any
    settings: SimSettings
    plant_robot: Robot
    band: float
    band_mode: BandMode

    def where(self, section: str) -> str:
        return self.spec.where(section)

    @property
    def n(self) -> int:
        return self.robot.nv


def _joint_vector(spec: Spec, name: str, value: Any, robot: Robot) -> np.ndarray:
    if value is None:
        raise spec.error("task", name, "missing (a joint task needs q0 and q_goal)")
    v = np.asarray(vector(spec, "task", name, robot.nv, list(value)))
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    bad = np.flatnonzero((v < lo - 1e-12) | (v > hi + 1e-12))
    if bad.size:
        j = int(bad[0])
        raise spec.error(
            "task", name, f"value {v[j]:.6g} of joint {j} is outside its limits [{lo[j]:.6g}, {hi[j]:.6g}]"
        )
    return v


def joint_reference(spec: Spec, q0: np.ndarray, q_goal: np.ndarray) -> Any:
    """The reference of ``[task] reference`` from q0 to q_goal."""
    c: JointTaskConfig = spec.task
    if c.reference != "fourier":
        given = [f for f in k.EXCITATION_KEYS if getattr(c, f) is not None]
        if given:
            raise spec.error("task", given[0], f"applies to reference = 'fourier', not '{c.reference}' (no effect)")
    build = reference_for("joint", c.reference)
    if build is None:
        raise spec.error("task", "reference", f"'{c.reference}' is not available for a joint task (use step or ruckig)")
    return build(c, q0, q_goal, spec.where("task"))


def joint_task(spec: Spec, robot: Robot | None = None, what: str = "a joint task") -> JointTask:
    """The :class:`JointTask` of a ``kind = "joint"`` spec (``robot``: the spec's, already loaded)."""
    if spec.task_kind != "joint":
        raise spec.error("task", "kind", f"'{spec.task_kind}' is not a joint task")
    robot = build_robot(spec) if robot is None else robot
    n = robot.nv
    if robot.nq != n:
        raise spec.error("robot", None, f"{what} needs nq == nv (this robot has nq={robot.nq}, nv={n})")
    c: JointTaskConfig = spec.task
    q0 = _joint_vector(spec, "q0", c.q0, robot)
    q_goal = _joint_vector(spec, "q_goal", c.q_goal, robot)
    v0 = np.zeros(n) if c.v0 is None else np.asarray(vector(spec, "task", "v0", n, list(c.v0)))
    reference = joint_reference(spec, q0, q_goal)
    settings = build_settings(spec, n, robot)
    return JointTask(
        spec,
        robot,
        q0,
        v0,
        q_goal,
        reference,
        settings,
        build_plant_robot(spec, robot),
        spec.metrics.band,
        spec.metrics.band_mode,
    )


def build_controller(task: Any, section: ControllerSection | None = None) -> BuiltController[Any]:
    """The controller of ``section`` (default: the spec's ``[controller]``) for a joint task, from the registry."""
    section = task.spec.controller if section is None else section
    builder = section.registration.joint
    if builder is None:
        raise SpecError(f"{task.where(section.section)} kind: '{section.kind}' is not available for a joint task")
    return builder(task, section.config)


def with_reference(task: JointTask, reference: Any) -> JointTask:
    return dataclasses.replace(task, reference=reference)


def simulate_joint(task: JointTask, controller: Any, progress: bool = False) -> Recording:
    """The closed loop of a joint task on its plant robot, from (q0, v0)."""
    meta = metadata(task.spec, task.robot)
    plant = ArmPlant(task.plant_robot)
    return simulate(plant, controller, task.q0, task.v0, task.settings, metadata=meta, progress=progress)


def joint_metrics(task: JointTask, rec: Recording) -> StepMetrics:
    """The step metrics of a joint-task run towards q_goal (``tracking_rms`` when the reference is per joint;
    ``exceeds_effort_limits`` against the URDF's effort limits)."""
    y_ref = rec.y_ref if rec.y_ref.shape[1] == task.n else None
    m = metrics.step_metrics(rec.t, rec.q, task.q_goal, rec.tau, task.band, task.band_mode, y_ref=y_ref)
    excess = effort_excess(task.robot, range(task.robot.nv), rec.tau)
    return dataclasses.replace(StepMetrics.from_dict(m), exceeds_effort_limits=excess)


def band_text(band: float, band_mode: BandMode, unit: str) -> str:
    return f"{100 * band:g} % of the step" if band_mode == "relative" else f"{band:g} {unit}"


def joint_completion(task: JointTask, rec: Recording) -> Completion:
    """Done: every joint ends within the settling band of q_goal (``[metrics]``)."""
    inside = metrics.within_band_at_end(rec.q, task.q_goal, task.band, task.band_mode)
    if all(inside):
        return Completion(True)
    out = [j for j, ok in enumerate(inside) if not ok]
    err = (task.q_goal - rec.q[-1])[out]
    return Completion(
        False,
        f"joint(s) {out} not within the band ({band_text(task.band, task.band_mode, 'rad')}) of q_goal at "
        f"t = {rec.t[-1]:g} s (error {np.round(err, 6).tolist()} rad)",
    )


def run_joint(spec: Spec, progress: bool = False) -> RunResult:
    task = joint_task(spec)
    built = build_controller(task)
    rec = simulate_joint(task, built.controller, progress)
    head = {"robot": rec.metadata["robot"], "controller": built.report.as_dict()}
    summary = getattr(built.controller, "adaptation_summary", None)  # an adaptive law's estimates (fl-adaptive)
    if callable(summary):
        head["adaptation"] = summary()
    tail = {"task": {"kind": "joint", "q0": task.q0.tolist(), "q_goal": task.q_goal.tolist()}}
    m = joint_metrics(task, rec)
    return RunResult(rec, task.robot, m, head, tail, {"q_goal": task.q_goal}, joint_completion(task, rec))


TASKS.register(TaskKind("joint", JointTaskConfig, "an arm from q0 to q_goal", run_joint))
