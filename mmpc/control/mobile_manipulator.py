r"""The mobile manipulator's controller: base phase, then arm phase (thesis section 4.6), or whole-body.

The plant is one coupled Pinocchio model (a :class:`~mmpc.base.MobileBase` of the whole robot, the
differential drive :class:`~mmpc.base.DiffDriveModel` in the thesis, state (q, eta) with eta = [drive inputs
(φ̇_R, φ̇_L), q̇_arm...]). The controllers may use models of their own:

* ``model="decoupled"`` (the thesis): the base's I/O linearization (eq. 3.30–3.37) uses a base model without
  the arm's motion (a URDF of the bare base, or the robot with the arm locked), and the arm's computed torque
  (eq. 2.76) uses the arm on a locked base. Each ignores the other's reaction forces.
* ``model="coupled"`` (beyond the thesis): one computed torque of the whole robot: the wheel torques that give
  C the commanded acceleration *and* the arm torques that give the arm its commanded accelerations, from the
  coupled reduced dynamics M̄ [Γ⁻¹(a_cmd − Γ̇η); a_arm] + V̄ (one RNEA).

Phases: ``"base"`` tracks the plan's reference of C while the arm holds its initial posture; the switch
happens once the reference has ended and C is within the plan's position and speed tolerances (for the
dwell); the arm's goal is then solved by inverse kinematics from the base's *actual* pose, and phase
``"arm"`` drives the arm there while the base holds C. In ``"whole_body"`` mode the arm already heads for
the goal solved at the planned pose while the base drives, and is corrected from the actual pose when the
base settles. When the arm phase's reference is a trajectory rather than a set point (a planned collision-free
motion, :mod:`mmpc.scene.arm_path`), the arm tracks it from the switch: a_arm = law(q_ref − q, q̇_ref − q̇) +
q̈_ref.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pinocchio as pin

from mmpc.base import MobileBase
from mmpc.control.base_tracking import IOTracking, TrackingTerms
from mmpc.control.laws import PDLaw
from mmpc.errors import ParameterError
from mmpc.plan.trajectory import Reference
from mmpc.plan.two_phase import Plan, SwitchCondition
from mmpc.robot import Robot

if TYPE_CHECKING:
    from mmpc.control.mobile_manipulator_robust import RobustTerms

__all__ = ["MODELS", "MODES", "MobileManipulatorController", "MobileManipulatorTerms"]


class MobileManipulatorTerms(NamedTuple):
    """:class:`MobileManipulatorController` as plain terms (:meth:`MobileManipulatorController.kernel_terms`)."""

    base: TrackingTerms  # the base tracker's terms (coupled: on the whole robot, the arm's accelerations given)
    arm_q: np.ndarray  # int32: the arm joints' q indices
    map_src: np.ndarray  # int32: q_base[map_dst] = q[map_src] (empty when coupled: the plant's q is the base's)
    map_dst: np.ndarray
    q_base: np.ndarray  # the base model's q buffer (coupled: the plant's q is used, this is not)
    arm_model: pin.Model | None  # the arm on a locked base (decoupled); None: the coupled computed torque
    arm_law: PDLaw
    ref_end: float  # [s] the base reference's end: the phase test runs from there
    switch: np.ndarray  # the phase test: C's goal (2) [m], position_tol [m], speed_tol [m/s], dwell [s]
    robust: RobustTerms | None = None  # the robust laws' terms (mmpc.control.mobile_manipulator_robust), None: none


MODES = ("two_phase", "whole_body")
MODELS = ("decoupled", "coupled")


def _q_map(src: pin.Model, dst: pin.Model) -> tuple[np.ndarray, np.ndarray]:
    """Index arrays copying each joint's configuration of ``src`` into the same-named joint of ``dst``."""
    s: list[int] = []
    d: list[int] = []
    for j in range(1, dst.njoints):
        name = dst.names[j]
        if not src.existJointName(name):
            raise ParameterError(f"the controller model has joint '{name}', the robot does not")
        js = src.joints[src.getJointId(name)]
        jd = dst.joints[j]
        s.extend(range(js.idx_q, js.idx_q + js.nq))
        d.extend(range(jd.idx_q, jd.idx_q + jd.nq))
    return np.array(s, dtype=int), np.array(d, dtype=int)


class MobileManipulatorController:
    """Base-then-arm (or whole-body) control of a mobile manipulator; a Controller for its MobileBase.

    Args:
        plant: the coupled model of the robot (used for indices only: which q/eta entries are the arm's).
        base: the base tracker on C (its ``io.base`` is the controller's base model: the robot's own model
            when ``arm_robot`` is None (coupled), a bare base otherwise (decoupled)).
        arm_law: the outer law of the arm joints (the "other" joints of ``plant``, in v order).
        plan: the two-phase plan (base reference, switch conditions, IK from the actual pose).
        q0: the robot's initial configuration (the arm holds it during the base phase).
        arm_robot: the arm on a locked base (decoupled); ``None`` for the coupled computed torque.
        mode: ``"two_phase"`` or ``"whole_body"``.
    """

    def __init__(
        self,
        plant: MobileBase,
        base: IOTracking,
        arm_law: PDLaw,
        plan: Plan,
        q0: np.ndarray,
        arm_robot: Robot | None = None,
        mode: str = "two_phase",
    ) -> None:
        if mode not in MODES:
            raise ParameterError(f"mode = {mode!r} is not one of {', '.join(MODES)}")
        model = plant.model
        others = plant.other_v_index
        joint_ids = [j for j in range(1, model.njoints) if model.idx_vs[j] in others]
        if any(model.joints[j].nq != 1 for j in joint_ids):
            raise ParameterError("the arm joints of a mobile manipulator must be scalar (nq = 1) joints")
        self.arm_q = np.array([model.idx_qs[j] for j in joint_ids], dtype=int)
        self.n_arm = self.arm_q.size
        if arm_law.n != self.n_arm:
            raise ParameterError(f"the arm law has {arm_law.n} outputs, the robot has {self.n_arm} arm joints")
        self.arm_names = [model.names[j] for j in joint_ids]
        self.plant, self.base, self.arm_law, self.plan, self.mode = plant, base, arm_law, plan, mode
        self.q0 = np.array(q0, dtype=float)
        self.arm_robot = arm_robot
        self.coupled = arm_robot is None
        self.n_drive = nd = plant.n_drive
        self.n_base_tau = plant.nu - self.n_arm  # the base's actuators (2 wheels; 4 on an omni base)
        if arm_robot is not None:
            if arm_robot.nv != self.n_arm or arm_robot.joint_names != self.arm_names:
                raise ParameterError(f"the arm model's joints {arm_robot.joint_names} are not {self.arm_names}")
            self._arm_data = arm_robot.model.createData()
            base_model = base.io.base.model
            self._base_src, self._base_dst = _q_map(model, base_model)
            self._q_base = pin.neutral(base_model)
            if base.io.base.n_eta != nd:
                raise ParameterError("a decoupled base model must have the drive inputs (wheels) only (lock its arm)")
        self.phase_names = ("base", "arm") if mode == "two_phase" else ("whole_body", "arm")
        self.phase = 0
        self.switch_time: float | None = None
        self.switch_pose: np.ndarray | None = None
        self.arm_goal = self.q0[self.arm_q].copy() if mode == "two_phase" else plan.q_arm_goal.copy()
        self._within_since: float | None = None
        self._arm_ref: Reference | None = None  # the arm phase's trajectory (None: a set point)
        self._arm_t0 = 0.0
        n = 2 + self.n_arm  # C's (x_c, y_c), then the arm joints
        self.y, self.y_ref, self.v_ref, self.a_cmd = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
        self._zero_arm = np.zeros(self.n_arm)
        self._switch = plan.phases[0].switch
        self._ref_end = plan.phases[0].reference.duration
        self._c_goal = plan.phases[0].reference.sample(self._ref_end + 1.0).pos

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        self.phase = 0
        self.switch_time = None
        self._within_since = None
        self._arm_ref = None
        self.arm_goal = self.q0[self.arm_q].copy() if self.mode == "two_phase" else self.plan.q_arm_goal.copy()
        self.base.reset(t0, self._base_q(q), self._base_eta(w))
        self(t0, q, w)

    def _base_q(self, q: np.ndarray) -> np.ndarray:
        if self.coupled:
            return q
        self._q_base[self._base_dst] = q[self._base_src]
        return self._q_base

    def _base_eta(self, eta: np.ndarray) -> np.ndarray:
        return eta if self.coupled else eta[: self.n_drive]

    def _maybe_switch(self, t: float, q: np.ndarray, eta: np.ndarray) -> None:
        if self.phase != 0 or t < self._ref_end:
            return
        io = self.base.io
        qb, eb = self._base_q(q), self._base_eta(eta)
        err = float(np.linalg.norm(io.output(qb) - self._c_goal))
        speed = float(np.linalg.norm(io.output_velocity(qb, eb)))
        if self._switch.is_met(err, speed):
            if self._within_since is None:
                self._within_since = t
            if t - self._within_since >= self._switch.dwell:
                self.phase = 1
                self.switch_time = t
                self.switch_pose = self.plant.planar_pose(q)
                hold = getattr(self.base, "hold_heading", None)  # a pose tracker keeps the IK's heading from now on
                if hold is not None:
                    hold(float(self.switch_pose[2]))
                # the arm phase's reference, re-planned from the base's actual pose (eq. 4.19-4.20)
                arm = self.plan.phases[1]
                ref = arm.replan(self.switch_pose) if arm.replan is not None else arm.reference
                # a set point is held as the thesis does; a trajectory (a planned arm motion) is tracked from now
                constant = getattr(ref, "constant_goal", None)  # the references' capability (mmpc.plan.trajectory)
                self._arm_ref = ref if constant is None or constant() is None else None
                self._arm_t0 = t
                self.arm_goal = np.asarray(ref.sample(ref.duration + 1.0).pos, dtype=float)
        else:
            self._within_since = None

    def __call__(self, t: float, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """tau = [drive torques, arm torques] [N m] at time t [s] for the state (q, w = eta)."""
        eta = w
        self._maybe_switch(t, q, eta)
        q_arm = q[self.arm_q]
        nd = self.n_drive
        v_arm = eta[nd:]
        ref = self._arm_ref
        if ref is None:
            a_arm = self.arm_law(self.arm_goal - q_arm, -v_arm, self._zero_arm)
            y_ref_arm, v_ref_arm = self.arm_goal, self._zero_arm
        else:
            smp = ref.sample(t - self._arm_t0)
            a_arm = self.arm_law(smp.pos - q_arm, smp.vel - v_arm, smp.acc)
            y_ref_arm, v_ref_arm = smp.pos, smp.vel
        qb, eb = self._base_q(q), self._base_eta(eta)
        if self.arm_robot is None:
            tau = self.base.wheel_torques(t, qb, eb, a_arm)
        else:
            nb = self.n_base_tau
            tau = np.empty(nb + self.n_arm)
            tau[:nb] = self.base.wheel_torques(t, qb, eb)
            tau[nb:] = pin.rnea(self.arm_robot.model, self._arm_data, q_arm, v_arm, a_arm)
        b = self.base
        self.y[:2], self.y_ref[:2], self.v_ref[:2], self.a_cmd[:2] = b.y, b.y_ref, b.v_ref, b.a_cmd
        self.y[2:], self.y_ref[2:], self.v_ref[2:], self.a_cmd[2:] = q_arm, y_ref_arm, v_ref_arm, a_arm
        return tau

    @property
    def tracks_arm_trajectory(self) -> bool:
        """Whether the arm phase follows a trajectory (a planned arm motion) rather than holding a set point: a
        kernel that runs only the set-point law (:meth:`kernel_terms`) leaves such a phase to this class."""
        return self._arm_ref is not None

    def kernel_terms(self) -> MobileManipulatorTerms | None:
        """The controller as plain terms for a kernel that runs it (mmpc.sim.native_base): the decoupled models (the
        thesis) or the coupled computed torque (the base's tracker on the whole robot, the arm's accelerations its
        u[2:]), two phases or whole-body, the base's :meth:`~mmpc.control.base_tracking.IOTracking.tracking_terms`,
        a PD law on the arm, the phase test of a :class:`~mmpc.plan.two_phase.SwitchCondition`; ``None`` otherwise,
        and in a subclass overriding a method it replaces. The kernel evaluates the phase test and stops at the step
        where it is met: the switch itself (the arm's goal re-planned by IK from the base's actual pose) is this
        class's call at that step."""
        terms = getattr(self.base, "tracking_terms", None)
        base = (terms(other_joints=True) if self.coupled else terms()) if callable(terms) else None
        return self._kernel_terms(MobileManipulatorController, base)

    def _kernel_terms(self, owner: type, base: TrackingTerms | None) -> MobileManipulatorTerms | None:
        """:meth:`kernel_terms`, the methods the kernel replaces compared with ``owner``'s (this class, or a subclass
        whose own kernel terms add what it changes), ``base`` the base tracker's terms."""
        cls = type(self)
        names = ("__call__", "_base_q", "_base_eta", "reset", "_maybe_switch")
        if any(getattr(cls, n) is not getattr(owner, n) for n in names):
            return None
        if self.n_drive != 2:  # (the mode is checked at construction: both run)
            return None
        sw = self._switch
        if type(sw).is_met is not SwitchCondition.is_met:
            return None
        pd = getattr(self.arm_law, "pd_gains", None)
        if base is None or not callable(pd) or pd() is None or not hasattr(self.arm_law, "ff"):
            return None
        if self.coupled:
            src = dst = np.zeros(0, dtype=np.int32)
            q_base, arm_model = np.zeros(0), None
        else:
            assert self.arm_robot is not None
            src, dst = self._base_src.astype(np.int32), self._base_dst.astype(np.int32)
            q_base, arm_model = self._q_base, self.arm_robot.model
        return MobileManipulatorTerms(
            base,
            self.arm_q.astype(np.int32),
            src,
            dst,
            q_base,
            arm_model,
            self.arm_law,
            self._ref_end,
            np.array([*self._c_goal, sw.position_tol, sw.speed_tol, sw.dwell], dtype=float),
        )
