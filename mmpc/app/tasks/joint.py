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
import pinocchio as pin

from mmpc import metrics
from mmpc.app.build import build_plant_robot, build_robot, build_settings, effort_excess, metadata, velocity_excess
from mmpc.app.plant_engine import arm_plant, with_plant_report
from mmpc.app.registry import TASKS, BuiltController, TaskKind
from mmpc.app.results import Completion, RunResult, StepMetrics, controller_summaries
from mmpc.app.schema import VEC, Field, finite_vector, key
from mmpc.app.spec import ControllerSection, Spec, vector
from mmpc.app.tasks import keys as k
from mmpc.app.tasks import planned_references as pr
from mmpc.app.tasks.references import JointContext, reference_for
from mmpc.errors import ParameterError, SpecError
from mmpc.metrics import BandMode
from mmpc.plan.configuration import CoordinateReference, joint_configuration, one_dof_joints, unwrapped_coordinates
from mmpc.plan.trajectory import JointSetpoint
from mmpc.robot import Robot
from mmpc.sim import Plant, Recording, SimSettings, simulate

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
        Field(
            VEC,
            "joint task: initial joint coordinates, one per joint (nv values; a continuous joint's angle) [rad]",
            check=finite_vector,
        )
    )
    v0: tuple[float, ...] | None = key(
        Field(VEC, "joint task: initial velocity (nv values) [rad/s]", check=finite_vector)
    )
    q_goal: tuple[float, ...] | None = key(
        Field(
            VEC,
            "joint task: goal joint coordinates, one per joint (nv values; a continuous joint's angle) [rad]",
            check=finite_vector,
        )
    )
    reference: str = key(k.REFERENCE, "step")
    v_max: Any = key(k.V_MAX)
    a_max: Any = key(k.A_MAX)
    j_max: Any = key(k.J_MAX)
    margin: float | None = key(pr.MARGIN)
    intervals: int | None = key(pr.INTERVALS)
    waypoints: Any = key(pr.WAYPOINTS)
    waypoints_file: str | None = key(pr.WAYPOINTS_FILE)
    samples_file: str | None = key(pr.SAMPLES_FILE)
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
    #: (q0's coordinates, the goal's as the reference reaches it) when nq != nv (continuous joints: q0 and q_goal
    #: are then the configurations integrate(neutral, coordinates); a step's goal is reached the short way, so
    #: its coordinates are q0's + difference(q0, q_goal)); None when q is the coordinates
    coordinates: tuple[np.ndarray, np.ndarray] | None = None

    def where(self, section: str) -> str:
        return self.spec.where(section)

    @property
    def n(self) -> int:
        return self.robot.nv

    def joint_coordinates(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(coordinates along the configurations ``qs``, the goal's): q itself when nq == nv, else unwrapped
        from q0's coordinates (mmpc.plan.configuration)."""
        if self.coordinates is None:
            return qs, self.q_goal
        return unwrapped_coordinates(self.robot.model, qs, self.coordinates[0]), self.coordinates[1]


def _joint_vector(spec: Spec, name: str, value: Any, robot: Robot) -> np.ndarray:
    if value is None:
        raise spec.error("task", name, "missing (a joint task needs q0 and q_goal)")
    v = np.asarray(vector(spec, "task", name, robot.nv, list(value)))
    model = robot.model
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    for jid in range(1, model.njoints):
        if model.joints[jid].nq != 1:
            continue  # a continuous joint: no limits on its angle
        j, iq = int(model.idx_vs[jid]), int(model.idx_qs[jid])
        if v[j] < lo[iq] - 1e-12 or v[j] > hi[iq] + 1e-12:
            raise spec.error(
                "task", name, f"value {v[j]:.6g} of joint {j} is outside its limits [{lo[iq]:.6g}, {hi[iq]:.6g}]"
            )
    return v


def joint_reference(spec: Spec, q0: np.ndarray, q_goal: np.ndarray, robot: Robot, settings: SimSettings) -> Any:
    """The reference of ``[task] reference`` from q0 to q_goal (``robot``, ``settings``: the task's)."""
    c: JointTaskConfig = spec.task
    if c.reference != "fourier":
        given = [f for f in k.EXCITATION_KEYS if getattr(c, f) is not None]
        if given:
            raise spec.error("task", given[0], f"applies to reference = 'fourier', not '{c.reference}' (no effect)")
    build = reference_for("joint", c.reference)
    if build is None:
        raise spec.error("task", "reference", f"'{c.reference}' is not available for a joint task")
    if settings.tau_limit is not None:
        tau: np.ndarray | None = np.broadcast_to(np.asarray(settings.tau_limit, float), (robot.nv,)).copy()
    else:
        effort = robot.model.effortLimit
        tau = effort.copy() if np.all(np.isfinite(effort) & (effort > 0)) else None
    return build(c, q0, q_goal, spec.where("task"), JointContext(robot, tau, settings.dt, spec.path.parent))


def joint_task(spec: Spec, robot: Robot | None = None, what: str = "a joint task") -> JointTask:
    """The :class:`JointTask` of a ``kind = "joint"`` spec (``robot``: the spec's, already loaded)."""
    if spec.task_kind != "joint":
        raise spec.error("task", "kind", f"'{spec.task_kind}' is not a joint task")
    # another engine than Pinocchio collides the robot's shapes with the ground: they are loaded for it
    geometry = spec.plant.engine != "pinocchio"
    robot = build_robot(spec, load_visuals=geometry) if robot is None else robot
    n = robot.nv
    euclidean = robot.nq == n
    if not euclidean:
        try:
            one_dof_joints(robot.model)
        except ParameterError as exc:
            raise spec.error("robot", None, f"{what} (nq={robot.nq}, nv={n}): {exc}") from None
    c: JointTaskConfig = spec.task
    q0 = _joint_vector(spec, "q0", c.q0, robot)
    q_goal = _joint_vector(spec, "q_goal", c.q_goal, robot)
    v0 = np.zeros(n) if c.v0 is None else np.asarray(vector(spec, "task", "v0", n, list(c.v0)))
    settings = build_settings(spec, n, robot)
    if not euclidean and spec.task.reference in pr.PLANNED:
        raise spec.error(
            "task",
            "reference",
            f"'{spec.task.reference}' plans on joint coordinates (nq = nv); {robot.name} has continuous joints "
            "(nq != nv): use a set point or a ruckig profile",
        )
    reference = joint_reference(spec, q0, q_goal, robot, settings)
    coordinates = None
    if not euclidean:  # continuous joints: configurations and references through pin.integrate
        th0 = q0
        q0, q_goal = joint_configuration(robot.model, q0), joint_configuration(robot.model, q_goal)
        constant = getattr(reference, "constant_goal", None)
        if constant is not None and constant() is not None:
            # a set point is a configuration: reached the short way (the error is difference(q, q_goal))
            reference = JointSetpoint(q_goal, nv=n)
            coordinates = (th0, th0 + pin.difference(robot.model, q0, q_goal))
        else:  # a profile on the coordinates (ruckig) is followed as planned, across ±pi if need be
            coordinates = (th0, np.asarray(reference.sample(reference.duration + 1.0).pos, dtype=float))
            reference = CoordinateReference(robot.model, reference)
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
        coordinates,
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


def simulate_joint(task: JointTask, controller: Any, progress: bool = False, plant: Plant | None = None) -> Recording:
    """The closed loop of a joint task on its plant robot, from (q0, v0), on ``plant`` (default: the plant robot on
    the ``[plant] engine``)."""
    meta = metadata(task.spec, task.robot)
    plant = arm_plant(task.spec, task.plant_robot) if plant is None else plant
    return simulate(plant, controller, task.q0, task.v0, task.settings, metadata=meta, progress=progress)


def joint_metrics(task: JointTask, rec: Recording) -> StepMetrics:
    """The step metrics of a joint-task run towards q_goal (``tracking_rms`` when the reference is per joint;
    ``exceeds_effort_limits`` against the URDF's effort limits; ``max_abs_v`` per joint and
    ``exceeds_velocity_limits`` against the URDF's velocity limits)."""
    y_ref = rec.y_ref if rec.y_ref.shape[1] == task.n and task.coordinates is None else None
    coords, goal = task.joint_coordinates(rec.q)
    m = metrics.step_metrics(rec.t, coords, goal, rec.tau, task.band, task.band_mode, y_ref=y_ref)
    excess = effort_excess(task.robot, range(task.robot.nv), rec.tau)
    peak_v, v_excess = velocity_excess(task.robot, rec.w)
    return dataclasses.replace(
        StepMetrics.from_dict(m), exceeds_effort_limits=excess, max_abs_v=peak_v, exceeds_velocity_limits=v_excess
    )


def band_text(band: float, band_mode: BandMode, unit: str) -> str:
    return f"{100 * band:g} % of the step" if band_mode == "relative" else f"{band:g} {unit}"


def joint_completion(task: JointTask, rec: Recording) -> Completion:
    """Done: every joint ends within the settling band of q_goal (``[metrics]``)."""
    coords, goal = task.joint_coordinates(rec.q)
    inside = metrics.within_band_at_end(coords, goal, task.band, task.band_mode)
    if all(inside):
        return Completion(True)
    out = [j for j, ok in enumerate(inside) if not ok]
    err = (goal - coords[-1])[out]
    return Completion(
        False,
        f"joint(s) {out} not within the band ({band_text(task.band, task.band_mode, 'rad')}) of q_goal at "
        f"t = {rec.t[-1]:g} s (error {np.round(err, 6).tolist()} rad)",
    )


def run_joint(spec: Spec, progress: bool = False) -> RunResult:
    task = joint_task(spec)
    built = build_controller(task)
    plant = arm_plant(spec, task.plant_robot)
    rec = simulate_joint(task, built.controller, progress, plant)
    head = {"robot": rec.metadata["robot"], "controller": built.report.as_dict()}
    head.update(controller_summaries(built.controller))  # fl-adaptive's estimates, fl-cmpc's QP counters
    q0, q_goal = (task.q0, task.q_goal) if task.coordinates is None else task.coordinates
    tail: dict[str, Any] = {"task": {"kind": "joint", "q0": q0.tolist(), "q_goal": q_goal.tolist()}}
    if spec.task.reference in pr.PLANNED:  # the planned motion's duration: the free-path bound for min_time
        tail["task"]["reference"] = {"kind": spec.task.reference, "duration": float(task.reference.duration)}
    m = joint_metrics(task, rec)
    result = RunResult(rec, task.robot, m, head, tail, {"q_goal": task.q_goal}, joint_completion(task, rec))
    return with_plant_report(spec, result, plant)


TASKS.register(TaskKind("joint", JointTaskConfig, "an arm from q0 to q_goal", run_joint))
