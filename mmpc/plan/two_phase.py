"""The two-phase task of thesis section 4.6: the base drives A -> M, stops, then the arm reaches for N.

A :class:`Plan` is pure data: its phases, each with the reference it hands a controller and the condition
that ends it. The arm's goal depends on where the base actually stopped, so the arm phase carries a
``replan`` callable that rebuilds its reference from the actual base pose at the switch (the thesis
"updates the FGM and IGM with the latest coordinates of the base", eq. 4.19-4.20). Running the phases
(switch detection, dwell, controllers) is the controller's job
(:class:`mmpc.control.mobile_manipulator.MobileManipulatorController`), not this module's.

The inverse geometry is a strategy, :data:`ArmIK`: :class:`ThesisArmIK` (closed form, eq. 4.21-4.24) for
the thesis arm, :class:`DlsArmIK` (damped least squares on Pinocchio) for any URDF arm on a planar root.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from mmpc.errors import ParameterError, PlanningError
from mmpc.plan.ik import Elbow, dls_ik, thesis_arm_ik
from mmpc.plan.standoff import Standoff, standoff_point
from mmpc.plan.trajectory import JointSetpoint, Reference, RuckigLine, StraightLine
from mmpc.robot import Robot
from mmpc.validate import finite_vector, positive

#: Thesis arm lengths (l1, l2, l3) [m], section 4.7.
THESIS_ARM_LENGTHS = (0.5, 1.0, 1.0)
#: Height [m] of joint 1 above the ground at A (urdf/mmr_6dof.urdf; implied by the thesis's numbers).
THESIS_MOUNT_HEIGHT = 0.25
#: Wrist set points (q4, q5, q6) [rad] of section 4.6 as printed: "3π/3, π/4, π/6". 3π/3 = π is probably a
#: typo for 3π/4 (the initial q4), but both printed copies say 3π/3, so the value is kept as printed.
THESIS_WRIST_GOAL = (3.0 * np.pi / 3.0, np.pi / 4.0, np.pi / 6.0)

#: Inverse geometry strategy: (base_pose (x, y, theta), target N (3,) world, q0_arm) -> q_arm goal.
ArmIK = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class SwitchCondition:
    """A phase is done when the error and the speed stay below their tolerances for ``dwell`` seconds."""

    position_tol: float = 0.01  # [m]
    speed_tol: float = 0.01  # [m/s]
    dwell: float = 0.0  # [s]

    def __post_init__(self) -> None:
        positive("position_tol", self.position_tol)
        positive("speed_tol", self.speed_tol)
        positive("dwell", self.dwell, allow_zero=True)

    def is_met(self, position_error: float, speed: float) -> bool:
        """Both within tolerance at this instant (the caller accumulates the dwell)."""
        return bool(position_error <= self.position_tol and speed <= self.speed_tol)


@dataclass(frozen=True, eq=False)
class Phase:
    """One phase: which subsystem tracks which reference until ``switch`` holds.

    ``reference`` is the nominal (planned) reference; ``replan``, when set, rebuilds it from the actual base
    pose (x, y, theta) at the start of the phase.
    """

    name: str
    group: Literal["base", "arm"]
    reference: Reference
    switch: SwitchCondition
    replan: Callable[[np.ndarray], Reference] | None = None


@dataclass(frozen=True, eq=False)
class Plan:
    """Phases in order, plus the geometry they came from."""

    phases: tuple[Phase, ...]
    base_start: np.ndarray  # (2,) [m] A
    target: np.ndarray  # (3,) [m] N
    standoff: Standoff  # M, alpha, |A M|
    nominal_base_pose: np.ndarray  # (x_M, y_M, alpha) the base is planned to stop at
    q_arm_goal: np.ndarray  # arm goal at the nominal pose (checked before any simulation)
    arm_goal_at: Callable[[np.ndarray], np.ndarray] = field(repr=False)

    def phase(self, name: str) -> Phase:
        for p in self.phases:
            if p.name == name:
                return p
        raise KeyError(f"no phase '{name}' in {[p.name for p in self.phases]}")


@dataclass(frozen=True)
class PathLimits:
    """Limits of the base along its path: speed [m/s], tangential acceleration [m/s²] and jerk [m/s³]."""

    v_max: float
    a_max: float
    j_max: float

    def __post_init__(self) -> None:
        positive("v_max", self.v_max)
        positive("a_max", self.a_max)
        positive("j_max", self.j_max)


def _pose(base_pose: npt.ArrayLike) -> np.ndarray:
    return finite_vector("base_pose", base_pose, 3)


def target_in_arm_frame(base_pose: npt.ArrayLike, target: npt.ArrayLike, mount_height: float) -> np.ndarray:
    """N expressed in the arm frame: at the base point (x, y), ``mount_height`` up, turned by theta."""
    x, y, th = _pose(base_pose)
    n = finite_vector("target", target, 3)
    dx, dy = n[0] - x, n[1] - y
    c, s = np.cos(th), np.sin(th)
    return np.array([c * dx + s * dy, -s * dx + c * dy, n[2] - mount_height])


@dataclass(frozen=True)
class ThesisArmIK:
    """Closed-form IK of the thesis arm (eq. 4.21-4.24, corrected) + fixed wrist set points (section 4.6).

    Unlike the thesis (whose θ1d = 0.5321 is the world bearing of N from M), q1 is measured from the base's
    actual heading, as joint 1 turns with the base.
    """

    arm_lengths: tuple[float, float, float] = THESIS_ARM_LENGTHS
    mount_height: float = THESIS_MOUNT_HEIGHT
    elbow: Elbow = "down"
    wrist_goal: tuple[float, ...] = THESIS_WRIST_GOAL

    def __call__(self, base_pose: np.ndarray, target: np.ndarray, q0_arm: np.ndarray) -> np.ndarray:
        p = target_in_arm_frame(base_pose, target, self.mount_height)
        q123 = thesis_arm_ik(p, *self.arm_lengths, elbow=self.elbow, q1_on_axis=float(q0_arm[0]))
        return np.concatenate([q123, np.asarray(self.wrist_goal, dtype=float)])


class DlsArmIK:
    """IK of a URDF arm on a planar root (``load_robot(..., root_joint="planar" | "planar_se2")``) by DLS.

    The base is placed at the given pose, ``arm_joints`` (scalar joints) start from ``q0_arm`` and move;
    every other joint keeps its value in ``q_template`` (default: neutral).
    """

    def __init__(
        self,
        robot: Robot,
        arm_joints: Sequence[str],
        frame: str | None = None,
        q_template: npt.ArrayLike | None = None,
        *,
        damping: float = 1e-3,
        tol: float = 1e-6,
        max_iter: int = 300,
    ) -> None:
        root = robot.source.root_joint
        if root not in ("planar", "planar_se2"):
            raise ParameterError(f"DlsArmIK needs a planar root joint, {robot.name} has {root!r}")
        self.robot, self.frame, self.root = robot, frame, root
        self.arm_joints = tuple(arm_joints)
        idx = []
        for name in self.arm_joints:
            if not robot.model.existJointName(name):
                raise ParameterError(f"joint '{name}' is not in {robot.name}")
            j = robot.model.joints[robot.model.getJointId(name)]
            if j.nq != 1:
                raise ParameterError(f"arm joint '{name}' has nq = {j.nq}; DlsArmIK supports scalar joints")
            idx.append(j.idx_q)
        self.q_index = np.array(idx, dtype=int)
        self.q_template = robot.neutral() if q_template is None else finite_vector("q_template", q_template, robot.nq)
        self.damping, self.tol, self.max_iter = damping, tol, max_iter

    def full_configuration(self, base_pose: npt.ArrayLike, q_arm: npt.ArrayLike) -> np.ndarray:
        """The robot's q with the base at ``base_pose`` and the arm at ``q_arm``."""
        x, y, th = _pose(base_pose)
        q = self.q_template.copy()
        q[:3] = (x, y, th) if self.root == "planar" else (x, y, np.cos(th))
        if self.root == "planar_se2":
            q[3] = np.sin(th)
        q[self.q_index] = finite_vector("q_arm", q_arm, self.q_index.size)
        return q

    def __call__(self, base_pose: np.ndarray, target: np.ndarray, q0_arm: np.ndarray) -> np.ndarray:
        res = dls_ik(
            self.robot,
            self.frame,
            target,
            self.full_configuration(base_pose, q0_arm),
            joints=self.arm_joints,
            damping=self.damping,
            tol=self.tol,
            max_iter=self.max_iter,
        )
        return res.q[self.q_index]


def plan_two_phase(
    base_start: npt.ArrayLike,
    target: npt.ArrayLike,
    q0_arm: npt.ArrayLike,
    *,
    arm_lengths: tuple[float, float, float] = THESIS_ARM_LENGTHS,
    mount_height: float = THESIS_MOUNT_HEIGHT,
    radius: float | None = None,
    base_reference: Literal["line", "quintic", "ruckig"] = "line",
    duration: float | None = None,
    limits: PathLimits | None = None,
    tracked_point: tuple[float, float] = (0.0, 0.0),
    elbow: Elbow = "down",
    wrist_goal: tuple[float, ...] = THESIS_WRIST_GOAL,
    arm_ik: ArmIK | None = None,
    base_switch: SwitchCondition | None = None,
    arm_switch: SwitchCondition | None = None,
) -> Plan:
    """Plan section 4.6: phase "base" drives A -> M, phase "arm" brings the wrist centre to N.

    Args:
        base_start: A = (x, y) [m], or (x, y, theta) to give the base's initial heading (default: facing N).
        target: N = (x, y, z) [m].
        q0_arm: the arm's initial joints (the DLS strategy starts from them).
        arm_lengths: (l1, l2, l3) [m]; radius defaults to (l2 + l3)/2 (section 4.6).
        mount_height: height of joint 1 above the ground at the base point [m].
        base_reference: ``"line"`` (constant speed, eq. 4.17-4.18), ``"quintic"`` (same line, smoothstep
            timing) or ``"ruckig"`` (jerk-limited arc-length profile along the line, needs ``limits``).
        duration: [s] of the line; for ruckig, a minimum duration. A line without it takes |A M| / v_max.
        limits: :class:`PathLimits` for ruckig (or v_max to time a line).
        tracked_point: the base point the controller tracks, in the base frame [m] (C of eq. 3.30;
            (0, 0) = A). The base reference runs from its start to its position when the base is at M
            facing alpha.
        elbow, wrist_goal: for the default :class:`ThesisArmIK`.
        arm_ik: an :data:`ArmIK` strategy (e.g. :class:`DlsArmIK` for a URDF arm) replacing the closed form.
        base_switch, arm_switch: end conditions (defaults: 1 cm and 1 cm/s, no dwell).

    Raises:
        PlanningError: A within R of N, N out of reach of the arm from M (checked here, before any
            simulation), or no base profile.
        ParameterError: NaN/inf inputs, bad limits, or neither a duration nor limits.
    """
    a_full = finite_vector("base_start", base_start, (2, 3))
    n = finite_vector("target", target, 3)
    q0 = finite_vector("q0_arm", q0_arm)
    lengths = finite_vector("arm_lengths", arm_lengths, 3)
    l1, l2, l3 = (positive(f"l{i + 1}", v, allow_zero=(i == 0)) for i, v in enumerate(lengths))
    if arm_ik is None and q0.size != 3 + len(wrist_goal):
        raise ParameterError(f"q0_arm has {q0.size} entries, expected 3 + {len(wrist_goal)} (joints 1-3 + wrist)")
    r = (l2 + l3) / 2.0 if radius is None else positive("radius", radius)
    so = standoff_point(a_full, n, r)
    theta0 = float(a_full[2]) if a_full.size == 3 else so.alpha
    c_body = finite_vector("tracked_point", tracked_point, 2)

    def body_to_world(xy: np.ndarray, th: float) -> np.ndarray:
        c, s = np.cos(th), np.sin(th)
        return xy + np.array([c * c_body[0] - s * c_body[1], s * c_body[0] + c * c_body[1]])

    p_start, p_goal = body_to_world(a_full[:2], theta0), body_to_world(so.point, so.alpha)
    base_ref = _base_reference(base_reference, p_start, p_goal, duration, limits)

    strategy: ArmIK = arm_ik or ThesisArmIK((l1, l2, l3), mount_height, elbow, tuple(wrist_goal))

    def arm_goal_at(base_pose: npt.ArrayLike) -> np.ndarray:
        return np.asarray(strategy(_pose(base_pose), n, q0), dtype=float)

    nominal = np.array([so.point[0], so.point[1], so.alpha])
    try:
        q_goal = arm_goal_at(nominal)
    except PlanningError as exc:
        raise PlanningError(
            f"target N = {n.tolist()} is not reachable from the standoff point M = "
            f"({so.point[0]:.6g}, {so.point[1]:.6g}) (R = {r:g} m): {exc}"
        ) from None
    phases = (
        Phase("base", "base", base_ref, base_switch or SwitchCondition()),
        Phase(
            "arm",
            "arm",
            JointSetpoint(q_goal),
            arm_switch or SwitchCondition(),
            replan=lambda pose: JointSetpoint(arm_goal_at(pose)),
        ),
    )
    return Plan(phases, a_full[:2].copy(), n, so, nominal, q_goal, arm_goal_at)


def _base_reference(
    kind: str, start: np.ndarray, goal: np.ndarray, duration: float | None, limits: PathLimits | None
) -> Reference:
    if kind in ("line", "quintic"):
        if duration is None:
            if limits is None:
                raise ParameterError(f"base_reference = '{kind}' needs a duration or limits (v_max)")
            length = float(np.linalg.norm(goal - start))
            duration = max(length / limits.v_max * (1.875 if kind == "quintic" else 1.0), 1e-9)
        return StraightLine(start, goal, duration, "linear" if kind == "line" else "quintic")
    if kind == "ruckig":
        if limits is None:
            raise ParameterError("base_reference = 'ruckig' needs limits = PathLimits(v_max, a_max, j_max)")
        return RuckigLine(start, goal, limits.v_max, limits.a_max, limits.j_max, min_duration=duration)
    raise ParameterError(f"base_reference = {kind!r} is not 'line', 'quintic' or 'ruckig'")
