"""The ``[task] kind = "mobile_manipulator"`` runner: thesis chapter 4's two-phase task on the coupled plant.

Inputs (``[task]``): base start A (``base_start``), end-effector target N (``target``), the arm's initial
posture (``q0_arm``), the wrist set points (``q_wrist``, thesis section 4.6), the IK (``ik = "analytic"`` for
the thesis arm, eq. 4.19–4.24 corrected; ``"dls"`` for any URDF arm, with ``arm_joints``), the base
reference A → M (``reference = "line"`` in ``travel_time``, eq. 4.17, or ``"ruckig"`` with v/a/j limits)
and the switch tolerances. ``[controller]`` is the arm's law, ``[base_controller]`` the base's (with the
offset of C). The plan is checked before anything is simulated (target out of reach, start on N).

The plant is always the whole robot, coupled (:class:`~mmpc.base.DiffDriveModel`); the controllers use the
decoupled models of the thesis or the coupled one (``[controller] model``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from mmpc import metrics
from mmpc.app.build import LawReport, build_law, build_robot, build_settings
from mmpc.app.experiment import RUNNERS, Result, metadata
from mmpc.app.spec import Spec, vector
from mmpc.base import DiffDriveModel, MobileBase
from mmpc.control.base_tracking import IOTracking
from mmpc.control.io_linearization import IOLinearization
from mmpc.control.mobile_manipulator import MobileManipulatorController
from mmpc.errors import MmpcError, ParameterError, PlanningError, SpecError
from mmpc.plan.two_phase import THESIS_WRIST_GOAL, DlsArmIK, PathLimits, Plan, SwitchCondition, plan_two_phase
from mmpc.robot import Robot, load_robot
from mmpc.sim import simulate

__all__ = ["EE_TOLERANCE", "build_plan", "run_mobile_manipulator"]

#: The task is done when the end effector stays this close to N [m] (``metrics.task_time``).
EE_TOLERANCE = 0.01
#: Default offset of the tracked point C from the axle midpoint A, in the base frame [m] (eq. 3.30): C must
#: be off the wheel axis for the decoupling matrix to be invertible.
DEFAULT_OFFSET = (0.3, 0.0)


def _require(spec: Spec, key: str, n: int) -> np.ndarray:
    if key not in spec.section("task"):
        raise spec.error("task", key, "missing (a mobile-manipulator task needs base_start, target, q0_arm)")
    return np.asarray(vector(spec, "task", key, n))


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
    task = spec.section("task")
    a = _require(spec, "base_start", 2)
    n = _require(spec, "target", 3)
    kind = task.get("ik", "analytic")
    n_arm = len(arm_names)
    offset = spec.section("base_controller").get("offset", list(DEFAULT_OFFSET))
    base_ref = task.get("reference", "line")
    limits = None
    if base_ref == "ruckig":
        try:
            limits = PathLimits(float(task["v_max"]), float(task["a_max"]), float(task["j_max"]))
        except KeyError as exc:
            raise spec.error(
                "task", str(exc).strip("'"), "missing (a ruckig reference needs v_max, a_max, j_max)"
            ) from None
    elif base_ref != "line":
        raise spec.error("task", "reference", f"'{base_ref}' is not 'line' or 'ruckig' for a mobile manipulator")
    switch = SwitchCondition(
        task.get("position_tolerance", 0.01), task.get("speed_tolerance", 0.01), task.get("dwell", 0.0)
    )
    common = dict(
        base_reference=base_ref,
        duration=task.get("travel_time"),
        limits=limits,
        tracked_point=tuple(offset),
        base_switch=switch,
        radius=task.get("standoff_radius"),
    )
    q0 = robot.neutral()
    plant_q = [robot.model.idx_qs[robot.model.getJointId(j)] for j in arm_names]
    if kind == "analytic":
        q0_arm = _require(spec, "q0_arm", n_arm)
        wrist = tuple(vector(spec, "task", "q_wrist", 3)) if "q_wrist" in task else THESIS_WRIST_GOAL
        plan = plan_two_phase(a, n, q0_arm, elbow=task.get("elbow", "down"), wrist_goal=wrist, **common)
        _check_analytic_ik(spec, robot, plan, plant_q, arm_names)
        q0[plant_q] = q0_arm
    else:
        joints = task.get("arm_joints")
        if not joints:
            raise spec.error("task", "arm_joints", "missing (ik = 'dls' needs the names of the joints it moves)")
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


def _base_controller_model(
    spec: Spec, robot: Robot, q0: np.ndarray, arm_names: list[str], coupled: bool, wheel_radius: float | None
) -> DiffDriveModel:
    if coupled:
        return DiffDriveModel(robot.copy(), wheel_radius)
    urdf = spec.section("base_controller").get("model_urdf")
    if urdf is not None:
        bare = load_robot(spec.resolve(urdf), "planar")
    else:
        bare = robot.locked(arm_names, q0)
    return DiffDriveModel(bare, wheel_radius)


def run_mobile_manipulator(spec: Spec, progress: bool = False) -> Result:
    robot = build_robot(spec, load_visuals=True)  # the wheel radius is read from the wheels' visuals
    if robot.source.root_joint != "planar":
        raise spec.error("robot", "root_joint", "a mobile manipulator needs root_joint = 'planar'")
    wheel_radius = spec.section("robot").get("wheel_radius")
    try:
        plant = DiffDriveModel(robot, wheel_radius)
    except MmpcError as exc:
        raise SpecError(f"{spec.where('robot')}: {exc}") from None
    model = robot.model
    others = plant.geometry.other_v_index
    arm_names = [model.names[j] for j in range(4, model.njoints) if model.idx_vs[j] in others]
    try:
        plan, q0 = build_plan(spec, robot, plant, arm_names)
    except (PlanningError, ParameterError) as exc:
        raise type(exc)(f"{spec.where('task')}: {exc}") from None
    if "base_controller" not in spec.sections:
        raise SpecError(f"{spec.path}: missing section [base_controller] (the base's law of a mobile manipulator)")
    coupled = spec.section("controller").get("model", "decoupled") == "coupled"
    base_law, base_report = build_law(spec, "base_controller", 2)
    arm_law, arm_report = build_law(spec, "controller", len(arm_names))
    offset = spec.section("base_controller").get("offset", list(DEFAULT_OFFSET))
    try:
        io = IOLinearization(_base_controller_model(spec, robot, q0, arm_names, coupled, wheel_radius), *offset)
    except MmpcError as exc:
        raise type(exc)(f"{spec.where('base_controller', 'offset')}: {exc}") from None
    base = IOTracking(io, base_law, plan.phases[0].reference)
    arm_robot = None
    if not coupled:
        arm_robot = robot.locked(["root_x", "root_y", "root_yaw", *(model.names[j] for j in _wheel_joints(plant))], q0)
    ctrl = MobileManipulatorController(
        plant, base, arm_law, plan, q0, arm_robot, spec.section("task").get("mode", "two_phase")
    )
    settings = build_settings(spec, plant.nu)
    meta = metadata(spec, robot)
    meta["scene"] = _scene(plan)
    meta["outputs"] = ["x_c", "y_c", *arm_names]
    meta["output_units"] = ["m", "m"] + ["rad"] * len(arm_names)
    rec = simulate(plant, ctrl, q0, np.zeros(plant.n_eta), settings, metadata=meta, progress=progress)
    summary = _summary(spec, robot, plan, ctrl, rec, base_report, arm_report)
    return Result(rec, summary, robot, {"plan": plan, "target": plan.target, "standoff": plan.standoff.point})


def _wheel_joints(plant: DiffDriveModel) -> list[int]:
    model = plant.model
    return [j for j in range(1, model.njoints) if model.idx_vs[j] in plant.geometry.wheel_v_index]


def _scene(plan: Plan) -> dict[str, Any]:
    m = plan.standoff.point
    return {
        "markers": {"target N": plan.target.tolist(), "standoff M": [float(m[0]), float(m[1]), 0.02]},
        "paths": {"planned base path": [[*plan.base_start.tolist(), 0.01], [float(m[0]), float(m[1]), 0.01]]},
    }


def _summary(
    spec: Spec,
    robot: Robot,
    plan: Plan,
    ctrl: MobileManipulatorController,
    rec,
    base_report: LawReport,
    arm_report: LawReport,
) -> dict[str, Any]:
    band = spec.section("metrics").get("band", 0.05)
    band_mode = spec.section("metrics").get("band_mode", "relative")
    goal = np.concatenate([ctrl._c_goal, ctrl.arm_goal])
    m = metrics.step_metrics(rec.t, rec.y, goal, rec.tau, band, band_mode)
    ee_end = robot.ee_position(rec.q[-1])
    m["ee_final_error"] = float(np.linalg.norm(ee_end - plan.target))
    m["base_final_error"] = float(np.linalg.norm(rec.q[-1, :2] - plan.standoff.point))
    phase0 = rec.phase == 0
    m["base_tracking_rms"] = metrics.tracking_rms(rec.y[phase0, :2], rec.y_ref[phase0, :2])
    m["wheel_max_abs_tau"] = float(np.abs(rec.tau[:, :2]).max())
    m["arm_max_abs_tau"] = float(np.abs(rec.tau[:, 2:]).max()) if rec.tau.shape[1] > 2 else 0.0
    # task time: from then on the end effector stays within EE_TOLERANCE of N (both modes compare on it)
    ee = metrics.ee_path(robot, rec.q)
    far = np.flatnonzero(np.linalg.norm(ee - plan.target, axis=1) > EE_TOLERANCE)
    task_time = None if far.size and far[-1] == len(rec) - 1 else float(rec.t[far[-1] + 1] if far.size else rec.t[0])
    m["ee_tolerance"] = EE_TOLERANCE
    m["switch_time"] = ctrl.switch_time
    m["task_time"] = task_time
    return {
        "robot": rec.metadata["robot"],
        "controller": {**arm_report.as_dict(), "model": "coupled" if ctrl.coupled else "decoupled"},
        "base_controller": base_report.as_dict(),
        "plan": {
            "standoff": plan.standoff.point.tolist(),
            "alpha": plan.standoff.alpha,
            "target": plan.target.tolist(),
            "q_arm_goal_nominal": plan.q_arm_goal.tolist(),
            "q_arm_goal": ctrl.arm_goal.tolist(),
            "switch_pose": None if ctrl.switch_pose is None else ctrl.switch_pose.tolist(),
            "phases": rec.phase_intervals(),
            "mode": ctrl.mode,
        },
        "metrics": m,
        "task": {"kind": "mobile_manipulator"},
    }


RUNNERS["mobile_manipulator"] = run_mobile_manipulator
