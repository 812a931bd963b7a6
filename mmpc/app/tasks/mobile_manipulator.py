"""The ``[task] kind = "mobile_manipulator"`` runner: thesis chapter 4's two-phase task on the coupled plant.

Inputs (``[task]``): base start A (``base_start``), end-effector target N (``target``), the arm's initial
posture (``q0_arm``), the wrist set points (``q_wrist``, thesis section 4.6), the IK (``ik = "analytic"`` for
the thesis arm, eq. 4.19–4.24 corrected; ``"dls"`` for any URDF arm, with ``arm_joints``), the base
reference A → M (``reference = "line"`` in ``travel_time``, eq. 4.17, or ``"ruckig"`` with v/a/j limits)
and the switch tolerances. ``[controller]`` is the arm's law, ``[base_controller]`` the base's (with the
offset of C). The plan is checked before anything is simulated (target out of reach, start on N).

The plant is always the whole robot, coupled (:class:`~mmpc.base.DiffDriveModel`), perturbed by ``[plant]``
(payload, inertia scale); the controllers use the nominal robot's decoupled models of the thesis or its
coupled one (``[controller] model``).
"""

# ruff: noqa: RUF009  (schema.key() returns a dataclasses.field carrying the spec key)
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import pinocchio as pin

from mmpc import metrics
from mmpc.app.build import build_plant_robot, build_robot, build_settings, metadata
from mmpc.app.plant_engine import base_plant, with_plant_report
from mmpc.app.registry import CUSTOM, TASKS, LawReport, TaskKind, law_of
from mmpc.app.results import Completion, MobileManipulatorMetrics, RunResult, StepMetrics
from mmpc.app.schema import NUM, VEC, Field, finite_vector, key, nonneg, one_of, positive
from mmpc.app.spec import Spec, vector
from mmpc.app.tasks import keys as k
from mmpc.app.tasks.base import actuated_v, with_limit_excess, with_state_outputs
from mmpc.app.tasks.mm_bases import DEFAULT_OFFSETS, base_kind, controller_base_model, make_tracker, mobile_base
from mmpc.app.tasks.support_limits import support_arm_phase, support_base_limit, with_support_margin
from mmpc.base import MobileBase
from mmpc.compose import arm_reach
from mmpc.control.io_linearization import IOLinearization
from mmpc.control.mobile_manipulator import MobileManipulatorController
from mmpc.errors import MmpcError, ParameterError, PlanningError, SpecError
from mmpc.plan.two_phase import THESIS_WRIST_GOAL, DlsArmIK, PathLimits, Plan, SwitchCondition, plan_two_phase
from mmpc.robot import Robot
from mmpc.sim import simulate

__all__ = ["EE_TOLERANCE", "MobileManipulatorConfig", "build_plan", "run_mobile_manipulator", "tracked_point_offset"]

_MM = "mobile manipulator: "


@dataclass(frozen=True)
class MobileManipulatorConfig:
    """``[task]`` of a mobile-manipulator task."""

    duration: float = key(k.DURATION)
    reference: str = key(k.REFERENCE, "line")
    v_max: Any = key(k.V_MAX)
    a_max: Any = key(k.A_MAX)
    j_max: Any = key(k.J_MAX)
    travel_time: float | None = key(k.TRAVEL_TIME)
    base_start: Any = key(Field(VEC, _MM + "base start A [x, y] [m]", check=finite_vector))
    target: Any = key(Field(VEC, _MM + "end-effector target N [x, y, z] [m]", check=finite_vector))
    q0_arm: Any = key(
        Field(
            VEC,
            _MM + "arm initial posture [rad] (with [scene] plan = true, default: a transport posture chosen from the "
            "robot, clear of the ground and itself)",
            check=finite_vector,
        )
    )
    q_wrist: Any = key(Field(VEC, _MM + "wrist set-points [rad] (thesis section 4.6)", check=finite_vector))
    elbow: Literal["up", "down"] = key(
        Field((str,), _MM + "IK branch `up` or `down`", check=one_of("up", "down")), "down"
    )
    mode: str = key(
        Field((str,), _MM + "`two_phase` (thesis) or `whole_body`", check=one_of("two_phase", "whole_body")),
        "two_phase",
    )
    ik: str = key(
        Field((str,), _MM + "`analytic` (thesis arm) or `dls` (any URDF arm)", check=one_of("analytic", "dls")),
        "analytic",
    )
    arm_joints: Any = key(
        Field(
            VEC,
            _MM + "names of the arm joints the IK moves (ik = 'dls'; default for a composed robot: the arm's)",
            names=True,
        )
    )
    standoff_radius: float | None = key(
        Field(
            NUM,
            _MM + "distance R of M from N's ground point [m] (default: analytic (L2 + L3)/2, eq. 4.13; dls half "
            "the arm's reach, the chain length from the first of arm_joints to the end effector)",
            check=positive,
        )
    )
    position_tolerance: float = key(Field(NUM, "switch: base position tolerance [m]", check=positive), 0.01)
    speed_tolerance: float = key(Field(NUM, "switch: base speed tolerance [m/s]", check=positive), 0.01)
    dwell: float = key(Field(NUM, "switch: time the base must stay within tolerance [s]", check=nonneg), 0.0)
    support_margin: float | None = key(
        Field(
            NUM,
            _MM + "the least distance [m] the references keep the zero-moment point inside the wheels' and "
            "casters' support polygon (mmpc.support; docs/sim_to_sim.md): the base's ruckig a_max is at most the "
            "tip-over limit at the start posture (derived when a_max is absent), the arm phase is a trajectory "
            "slowed until its predicted ZMP keeps the margin; default: references not shaped",
            check=nonneg,
        )
    )


#: The task is done when the end effector stays this close to N [m] (``metrics.task_time``).
EE_TOLERANCE = 0.01
#: Default offset of the tracked point C from the axle midpoint A, in the base frame [m] (eq. 3.30): C must
#: be off the wheel axis for the decoupling matrix to be invertible.
DEFAULT_OFFSET = DEFAULT_OFFSETS["diff_drive"]


def _require(spec: Spec, name: str, n: int) -> np.ndarray:
    value = getattr(spec.task, name)
    if value is None:
        raise spec.error("task", name, "missing (a mobile-manipulator task needs base_start, target, q0_arm)")
    return np.asarray(vector(spec, "task", name, n, list(value)))


class _EmbeddedIK:
    """A URDF arm's IK over ``arm_joints`` embedded in the vector of all controlled joints (others hold)."""

    def __init__(self, ik: DlsArmIK, positions: np.ndarray, template: np.ndarray) -> None:
        self.ik, self.positions, self.template = ik, positions, template

    def __call__(self, base_pose: np.ndarray, target: np.ndarray, q0_arm: np.ndarray) -> np.ndarray:
        out = self.template.copy()
        out[self.positions] = self.ik(base_pose, target, q0_arm)
        return out


def build_plan(spec: Spec, robot: Robot, plant: MobileBase, arm_names: list[str]) -> tuple[Plan, np.ndarray]:
    """The plan of ``[task]`` and the robot's initial configuration q0."""
    task: MobileManipulatorConfig = spec.task
    a = _require(spec, "base_start", 2)
    n = _require(spec, "target", 3)
    kind = task.ik
    n_arm = len(arm_names)
    offset = tracked_point_offset(spec)
    base_ref = task.reference
    limits = None
    if base_ref == "ruckig":
        for name in ("v_max", "a_max", "j_max"):
            if getattr(task, name) is None:
                raise spec.error("task", name, "missing (a ruckig reference needs v_max, a_max, j_max)")
        limits = PathLimits(float(task.v_max), float(task.a_max), float(task.j_max))
    elif base_ref != "line":
        raise spec.error("task", "reference", f"'{base_ref}' is not 'line' or 'ruckig' for a mobile manipulator")
    switch = SwitchCondition(task.position_tolerance, task.speed_tolerance, task.dwell)
    common: dict[str, Any] = dict(
        base_reference=base_ref,
        duration=task.travel_time,
        limits=limits,
        tracked_point=tuple(offset),
        base_switch=switch,
        radius=task.standoff_radius,
    )
    joints = _arm_joints(spec, robot)
    q0 = robot.neutral()
    plant_q = [robot.model.idx_qs[robot.model.getJointId(j)] for j in arm_names]
    _check_ik_keys(spec, kind)
    if kind == "analytic":
        q0_arm = _require(spec, "q0_arm", n_arm)
        wrist = tuple(vector(spec, "task", "q_wrist", 3, list(task.q_wrist))) if task.q_wrist else THESIS_WRIST_GOAL
        plan = plan_two_phase(a, n, q0_arm, elbow=task.elbow, wrist_goal=wrist, **common)
        _check_analytic_ik(spec, robot, plan, plant_q, arm_names)
        q0[plant_q] = q0_arm
    else:
        if task.standoff_radius is None and joints:
            common["radius"] = 0.5 * arm_reach(robot, joints[0])
        if not joints:
            raise spec.error("task", "arm_joints", "missing (ik = 'dls' needs the names of the joints it moves)")
        repeated = sorted({j for j in joints if joints.count(j) > 1})
        if repeated:
            raise spec.error("task", "arm_joints", f"{repeated} given more than once")
        unknown = [j for j in joints if j not in arm_names]
        if unknown:
            raise spec.error("task", "arm_joints", f"{unknown} are not controlled joints of {robot.name}")
        q0_arm = _require(spec, "q0_arm", len(joints))
        positions = np.array([arm_names.index(j) for j in joints])
        q0[np.asarray(plant_q)[positions]] = q0_arm
        template = q0[plant_q].copy()
        dls = DlsArmIK(robot, joints, q_template=q0)
        plan = plan_two_phase(a, n, q0_arm, arm_ik=_EmbeddedIK(dls, positions, template), **common)
    q0[:3] = (*plan.base_start, plan.standoff.alpha)
    return plan, q0


def _arm_joints(spec: Spec, robot: Robot) -> list[str]:
    """``arm_joints``, by default the arm's joints of a composed robot (none otherwise)."""
    given = spec.task.arm_joints
    if given:
        return list(given)
    c = robot.source.composition
    return [] if c is None or spec.task.ik != "dls" else list(c.arm_joints)


#: The [task] keys each IK reads (given to the other, they would have no effect).
_IK_KEYS = {"analytic": ("elbow", "q_wrist"), "dls": ("arm_joints",)}


def _check_ik_keys(spec: Spec, kind: str) -> None:
    given = spec.section("task")
    for ik, names in _IK_KEYS.items():
        for name in names:
            if ik != kind and name in given:
                raise spec.error(
                    "task", name, f"applies to ik = '{ik}', not to ik = '{kind}' (it would have no effect)"
                )


def _check_analytic_ik(spec: Spec, robot: Robot, plan: Plan, plant_q: list[int], arm_names: list[str]) -> None:
    """The closed form (eq. 4.19-4.24) is the thesis arm's (l = 0.5, 1, 1 m, joint 1 at 0.25 m above A): check
    on the robot's own kinematics that its goal puts the wrist centre (joint 4's origin) on N."""
    q = robot.neutral()
    q[:3] = plan.nominal_base_pose
    q[plant_q] = plan.q_arm_goal
    wrist = robot.model.getJointId(arm_names[3]) if len(arm_names) > 3 else None
    if wrist is None:
        raise spec.error("task", "ik", "'analytic' is the thesis's 6-joint arm; this arm has fewer joints (use 'dls')")
    pin.forwardKinematics(robot.model, robot.data, q)
    reached = robot.data.oMi[wrist].translation
    miss = float(np.linalg.norm(reached - plan.target))
    if miss > 1e-6:
        raise spec.error(
            "task",
            "ik",
            f"'analytic' is the thesis arm's closed form (l = 0.5, 1, 1 m, joint 1 at 0.25 m above A); on "
            f"{robot.name} it puts the wrist centre at {np.round(reached, 4).tolist()}, {miss:.3g} m from the "
            "target (use ik = 'dls' with arm_joints)",
        )


def run_mobile_manipulator(spec: Spec, progress: bool = False) -> RunResult:
    robot = build_robot(spec, load_visuals=True)  # the wheel radius is read from the wheels' visuals
    if robot.source.root_joint != "planar":
        raise spec.error("robot", "root_joint", "a mobile manipulator needs root_joint = 'planar'")
    try:
        plant = mobile_base(spec, robot)  # the nominal model (the spec's base kind): indices, plan, controllers
        plant_robot = build_plant_robot(spec, robot)
        true_plant = plant if plant_robot is robot else mobile_base(spec, plant_robot)
    except MmpcError as exc:
        raise SpecError(f"{spec.where('robot')}: {exc}") from None
    model = robot.model
    others = plant.other_v_index
    arm_names = [model.names[j] for j in range(4, model.njoints) if model.idx_vs[j] in others]
    chosen = spec.scene.plan and spec.task.q0_arm is None
    if chosen:  # a transport posture chosen from the robot
        from mmpc.app.tasks.scene_plan import transport_posture

        posture = transport_posture(spec, robot, _arm_joints(spec, robot) or arm_names)
        spec = dataclasses.replace(spec, task=dataclasses.replace(spec.task, q0_arm=tuple(posture.tolist())))
    support_info: dict[str, Any] | None = None
    if spec.task.support_margin is not None:  # references shaped by the tip-over limit (support_limits)
        spec, support_info = support_base_limit(spec, true_plant, arm_names)
    try:
        plan, q0 = build_plan(spec, robot, plant, arm_names)
    except (PlanningError, ParameterError) as exc:
        raise type(exc)(f"{spec.where('task')}: {exc}") from None
    scene_extras: dict[str, Any] = {}
    if spec.scene.plan:  # collision-aware planning (mmpc.app.tasks.scene_plan)
        from mmpc.app.tasks.scene_plan import plan_in_scene

        try:
            gains = _arm_gains(spec, len(arm_names))
            plan, scene, info = plan_in_scene(
                spec, robot, plan, q0, tracked_point_offset(spec), arm_names, plant.n_drive, gains
            )
        except (PlanningError, ParameterError) as exc:
            raise type(exc)(f"{spec.where('scene')}: {exc}") from None
        info["start_posture"] = {"q0_arm": list(spec.task.q0_arm), "chosen": chosen}
        scene_extras = {"collision_scene": scene, "scene_plan": info}
    if support_info is not None:
        plan = support_arm_phase(spec, true_plant, plan, q0, arm_names, support_info)
    settings = build_settings(spec, plant.nu, robot, actuated_v(plant))
    meta = metadata(spec, robot)
    meta["scene"] = _scene(plan)
    meta["outputs"] = ["x_c", "y_c", *arm_names]
    meta["output_units"] = ["m", "m"] + ["rad"] * len(arm_names)
    if spec.controller.registration.name == CUSTOM:
        res = _run_custom(spec, robot, plant, true_plant, plan, q0, arm_names, settings, meta, progress)
        return dataclasses.replace(res, extras={**res.extras, **scene_extras})
    if spec.base_controller is None:
        raise SpecError(f"{spec.path}: missing section [base_controller] (the base's law of a mobile manipulator)")
    coupled = spec.controller.model == "coupled"
    b, c = spec.base_controller, spec.controller
    # imported here: importing a kind's module registers it, and the registries' order is the docs' order
    from mmpc.app.tasks.mm_robust import build_robust_mm, uses_robust_kinds

    robust = uses_robust_kinds(spec)
    if not robust:
        base_law, base_report = law_of(b.kind, b.config, 2, spec.where("base_controller"))
        arm_law, arm_report = law_of(c.kind, c.config, len(arm_names), spec.where("controller"))
    offset = tracked_point_offset(spec)
    try:
        io = IOLinearization(controller_base_model(spec, robot, q0, arm_names, coupled), *offset)
    except MmpcError as exc:
        raise type(exc)(f"{spec.where('base_controller', 'offset')}: {exc}") from None
    arm_robot = None
    if not coupled:
        arm_robot = robot.locked(["root_x", "root_y", "root_yaw", *(model.names[j] for j in _wheel_joints(plant))], q0)
    ctrl: MobileManipulatorController
    if robust:  # fl-mpci on the base and/or fl-dob on the arm (mmpc.app.tasks.mm_robust)
        heading = float(plan.nominal_base_pose[2])
        ctrl, base_report, arm_report = build_robust_mm(
            spec, plant, io, plan, q0, arm_robot, len(arm_names), settings.tau_limit, heading
        )
    else:
        base = make_tracker(spec, io, base_law, plan.phases[0].reference, float(plan.nominal_base_pose[2]))
        ctrl = MobileManipulatorController(plant, base, arm_law, plan, q0, arm_robot, spec.task.mode)
    engine_plant = base_plant(spec, true_plant)
    rec = simulate(engine_plant, ctrl, q0, np.zeros(plant.n_eta), settings, metadata=meta, progress=progress)
    m, head, tail = _summary(spec, robot, plan, ctrl, rec, base_report, arm_report)
    if support_info is not None:
        head["plan"]["support"] = support_info
    m = with_support_margin(with_limit_excess(m, robot, plant, rec), true_plant, rec)
    extras = {"plan": plan, "target": plan.target, "standoff": plan.standoff.point, **scene_extras}
    result = RunResult(rec, robot, m, head, tail, extras, _completion(m, float(rec.t[-1])))
    return with_plant_report(spec, result, engine_plant)


def _run_custom(
    spec: Spec,
    robot: Robot,
    plant: MobileBase,
    true_plant: MobileBase,
    plan: Plan,
    q0: np.ndarray,
    arm_names: list[str],
    settings: Any,
    meta: dict[str, Any],
    progress: bool,
) -> RunResult:
    """``[controller] kind = "package.module:Class"``: the whole controller (mmpc.app.controllers.custom)."""
    if spec.base_controller is not None:
        raise spec.error("base_controller", None, "not read with a custom [controller] (it drives the whole robot)")
    # imported here: importing a kind's module registers it, and the registries' order is the docs' order
    from mmpc.app.controllers.custom import import_controller

    c = spec.controller.config
    ctrl = import_controller(
        c.target,
        dict(c.params or {}),
        spec.where("controller"),
        spec.path.parent,
        robot=robot,
        plant=plant,
        plan=plan,
        q0=q0,
        arm_joints=list(arm_names),
    )
    engine_plant = base_plant(spec, true_plant)
    rec = simulate(engine_plant, ctrl, q0, np.zeros(plant.n_eta), settings, metadata=meta, progress=progress)
    io = IOLinearization(plant, *tracked_point_offset(spec))  # C where the plan put it (the default offset)
    arm_q = [robot.model.idx_qs[robot.model.getJointId(j)] for j in arm_names]
    nominal = plan.q_arm_goal if len(plan.q_arm_goal) == len(arm_q) else q0[arm_q]
    goal = np.broadcast_to(nominal, (len(rec), len(arm_q)))
    rec = with_state_outputs(rec, io, plan.phases[0].reference, (rec.q[:, arm_q], goal))
    report = LawReport(c.target, None, None, None, None)
    m, head, tail = _summary(spec, robot, plan, ctrl, rec, report, report)
    m = with_support_margin(with_limit_excess(m, robot, plant, rec), true_plant, rec)
    extras = {"plan": plan, "target": plan.target, "standoff": plan.standoff.point}
    result = RunResult(rec, robot, m, head, tail, extras, _completion(m, float(rec.t[-1])))
    return with_plant_report(spec, result, engine_plant)


def _completion(m: MobileManipulatorMetrics, t_end: float) -> Completion:
    """Done: the end effector ends within ``ee_tolerance`` of N (``task_time`` is then defined)."""
    if m.task_time is not None:
        return Completion(True)
    return Completion(
        False,
        f"the end effector is {m.ee_final_error:.4g} m from the target N at t = {t_end:g} s "
        f"(tolerance {m.ee_tolerance:g} m)",
    )


def _arm_gains(spec: Spec, n_arm: int) -> Any:
    """The arm law's set-point gains (a PD on a computed torque: its swing is predictable), else None."""
    if spec.controller.registration.name == CUSTOM:
        return None
    c = spec.controller
    law, _ = law_of(c.kind, c.config, n_arm, spec.where("controller"))
    pd = getattr(law, "pd_gains", None)
    return pd() if callable(pd) else None


def tracked_point_offset(spec: Spec) -> list[float]:
    """The offset of C from the axle midpoint in the base frame [m]: ``[base_controller] offset``, else the base
    kind's default."""
    given = spec.base_controller.offset if spec.base_controller else None
    return list(DEFAULT_OFFSETS[base_kind(spec)]) if given is None else list(given)


def _wheel_joints(plant: Any) -> list[int]:
    model = plant.model
    return [j for j in range(1, model.njoints) if model.idx_vs[j] in plant.geometry.wheel_v_index]


def _scene(plan: Plan) -> dict[str, Any]:
    m = plan.standoff.point
    ref = plan.phases[0].reference
    points = getattr(ref, "points", None)  # a planned path (mmpc.scene.base_path.PathReference): C's path
    path = (
        [[float(x), float(y), 0.01] for x, y in points[:: max(1, len(points) // 400)]]
        + [[*map(float, points[-1]), 0.01]]
        if points is not None
        else [[*plan.base_start.tolist(), 0.01], [float(m[0]), float(m[1]), 0.01]]
    )
    return {
        "markers": {"target N": plan.target.tolist(), "standoff M": [float(m[0]), float(m[1]), 0.02]},
        "paths": {"planned base path": path},
    }


def _summary(
    spec: Spec,
    robot: Robot,
    plan: Plan,
    ctrl: Any,
    rec,
    base_report: LawReport,
    arm_report: LawReport,
) -> tuple[MobileManipulatorMetrics, dict[str, Any], dict[str, Any]]:
    band, band_mode = spec.metrics.band, spec.metrics.band_mode
    base_ref = plan.phases[0].reference
    arm_goal = np.asarray(getattr(ctrl, "arm_goal", rec.y_ref[-1, 2:]), dtype=float)
    switch_pose = getattr(ctrl, "switch_pose", None)
    goal = np.concatenate([base_ref.sample(base_ref.duration + 1.0).pos, arm_goal])
    step = StepMetrics.from_dict(metrics.step_metrics(rec.t, rec.y, goal, rec.tau, band, band_mode))
    ee_end = robot.ee_position(rec.q[-1])
    phase0 = rec.phase == 0
    nb = rec.tau.shape[1] - (rec.y.shape[1] - 2)  # the base's actuators: 2 wheels, 4 on an omni base
    # task time: from then on the end effector stays within EE_TOLERANCE of N (both modes compare on it)
    ee = metrics.ee_path(robot, rec.q)
    far = np.flatnonzero(np.linalg.norm(ee - plan.target, axis=1) > EE_TOLERANCE)
    task_time = None if far.size and far[-1] == len(rec) - 1 else float(rec.t[far[-1] + 1] if far.size else rec.t[0])
    m = MobileManipulatorMetrics(
        step,
        ee_final_error=float(np.linalg.norm(ee_end - plan.target)),
        base_final_error=float(np.linalg.norm(rec.q[-1, :2] - plan.standoff.point)),
        base_tracking_rms=metrics.tracking_rms(rec.y[phase0, :2], rec.y_ref[phase0, :2]),
        wheel_max_abs_tau=float(np.abs(rec.tau[:, :nb]).max()),
        arm_max_abs_tau=float(np.abs(rec.tau[:, nb:]).max()) if rec.tau.shape[1] > nb else 0.0,
        ee_tolerance=EE_TOLERANCE,
        switch_time=getattr(ctrl, "switch_time", None),
        task_time=task_time,
    )
    head = {
        "robot": rec.metadata["robot"],
        "controller": {**arm_report.as_dict(), "model": "coupled" if getattr(ctrl, "coupled", False) else "decoupled"},
        "base_controller": base_report.as_dict(),
        "plan": {
            "standoff": plan.standoff.point.tolist(),
            "alpha": plan.standoff.alpha,
            "target": plan.target.tolist(),
            "q_arm_goal_nominal": plan.q_arm_goal.tolist(),
            "q_arm_goal": arm_goal.tolist(),
            "switch_pose": None if switch_pose is None else np.asarray(switch_pose).tolist(),
            "phases": rec.phase_intervals(),
            "mode": getattr(ctrl, "mode", spec.task.mode),
        },
    }
    return m, head, {"task": {"kind": "mobile_manipulator"}}


TASKS.register(
    TaskKind("mobile_manipulator", MobileManipulatorConfig, "thesis chapter 4's two-phase task", run_mobile_manipulator)
)
