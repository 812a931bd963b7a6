"""A fixed-base robot on MuJoCo (:class:`MujocoArmPlant`): w = v, tau = the joint torques."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from mmpc.errors import RobotLoadError
from mmpc.robot import Robot
from mmpc.sim.mujoco.contact import ContactSettings
from mmpc.sim.mujoco.inertia import balance_inertias
from mmpc.sim.mujoco.model import mujoco_model, obstacle_geom_name
from mmpc.sim.mujoco.stepper import MujocoStepper

if TYPE_CHECKING:
    from collections.abc import Sequence

    from mmpc.scene import Obstacle

__all__ = ["MujocoArmPlant"]


class MujocoArmPlant(MujocoStepper):
    """A fixed-base robot on MuJoCo: w = v, tau = the joint torques (v order).

    Args:
        robot: the plant's robot (fixed base); its inertias are made acceptable to MuJoCo by
            :func:`balance_inertias` (``inertia_changes`` lists what changed; ``robot`` is then the changed one).
        contact: the contact model (with the ground, an arm that touches it feels it).
        ground: add the ground plane.
        obstacles: the scene's obstacles (static geoms the arm collides with).

    Raises:
        RobotLoadError: a floating or planar root, an unsupported joint or geometry, or an inertia MuJoCo refuses.

    Examples:
        The same controller on MuJoCo and on Pinocchio (RK4, dt = 1 ms): the same trajectory to round-off.

        >>> import numpy as np
        >>> from mmpc import load_robot
        >>> from mmpc.control import ComputedTorque, PDLaw
        >>> from mmpc.plan import JointSetpoint
        >>> from mmpc.sim import ArmPlant, MujocoArmPlant, SimSettings, simulate
        >>> robot = load_robot("ur5", load_visuals=False)
        >>> runs = []
        >>> for plant in (ArmPlant(robot), MujocoArmPlant(robot)):
        ...     ctrl = ComputedTorque(robot, PDLaw.create(25.0, 10.0, 6), JointSetpoint(np.full(6, 0.5)))
        ...     runs.append(simulate(plant, ctrl, np.zeros(6), np.zeros(6), SimSettings(duration=0.5)).q)
        >>> bool(np.abs(runs[0] - runs[1]).max() < 1e-12)
        True
    """

    def __init__(
        self,
        robot: Robot,
        contact: ContactSettings | None = None,
        ground: bool = True,
        obstacles: Sequence[Obstacle] = (),
    ) -> None:
        robot, self.inertia_changes = balance_inertias(robot)
        if robot.source.root_joint is not None:
            raise RobotLoadError(
                f"{robot.source.source}: the MuJoCo arm plant takes a fixed-base robot, not root_joint = "
                f"'{robot.source.root_joint}'"
            )
        super().__init__(robot, mujoco_model(robot, contact or ContactSettings(), ground=ground, obstacles=obstacles))
        self.nw = robot.nv
        self.nu = robot.nv
        model, m = robot.model, self.mj_model
        scalar_q: list[int] = []
        scalar_pos: list[int] = []
        unb_q: list[int] = []
        unb_pos: list[int] = []
        v_idx: list[int] = []
        dof: list[int] = []
        for j in range(1, model.njoints):
            jm = m.joint(model.names[j])
            v_idx.append(model.idx_vs[j])
            dof.append(int(jm.dofadr[0]))
            if model.nqs[j] == 2:
                unb_q.append(model.idx_qs[j])
                unb_pos.append(int(jm.qposadr[0]))
            else:
                scalar_q.append(model.idx_qs[j])
                scalar_pos.append(int(jm.qposadr[0]))
        self._sq, self._spos = np.array(scalar_q, dtype=np.intp), np.array(scalar_pos, dtype=np.intp)
        self._uq, self._upos = np.array(unb_q, dtype=np.intp), np.array(unb_pos, dtype=np.intp)
        self._v, self._dof = np.array(v_idx, dtype=np.intp), np.array(dof, dtype=np.intp)
        # actuators follow the joints, so ctrl = tau[v of each joint]
        #: Steps that ended with the robot touching the ground (an arm spec meant to move freely should have none).
        self.contact_steps = 0
        #: Steps that ended with the robot touching one of the scene's obstacles.
        self.obstacle_contact_steps = 0
        self._obstacle_geoms = np.array(
            [m.geom(obstacle_geom_name(i, o)).id for i, o in enumerate(obstacles)], dtype=np.intp
        )
        self._identity = (
            not unb_q
            and np.array_equal(self._sq, self._spos)
            and np.array_equal(self._v, self._dof)
            and np.array_equal(self._v, np.arange(robot.nv))
        )

    def _to_mujoco(self, d: Any, q: np.ndarray, w: np.ndarray) -> None:
        if self._identity:
            d.qpos[:] = q
            d.qvel[:] = w
            return
        d.qpos[self._spos] = q[self._sq]
        if self._uq.size:
            d.qpos[self._upos] = np.arctan2(q[self._uq + 1], q[self._uq])
        d.qvel[self._dof] = w[self._v]

    def _from_mujoco(self, d: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._identity:
            return d.qpos.copy(), d.qvel.copy(), d.qacc.copy()
        q = np.empty(self.robot.nq)
        q[self._sq] = d.qpos[self._spos]
        if self._uq.size:
            angle = d.qpos[self._upos]
            q[self._uq], q[self._uq + 1] = np.cos(angle), np.sin(angle)
        w = np.empty(self.nw)
        a = np.empty(self.nw)
        w[self._v] = d.qvel[self._dof]
        a[self._v] = d.qacc[self._dof]
        return q, w, a

    def _ctrl(self, tau: np.ndarray) -> np.ndarray:
        return tau if self._identity else tau[self._v]

    def native_step(
        self, q: np.ndarray, w: np.ndarray, tau: np.ndarray, dt: float, rk4: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q⁺, w⁺, ẇ) after one MuJoCo step of ``dt`` [s] with ``tau`` [N m] held; ẇ is MuJoCo's ``qacc`` after
        the step: Euler, the acceleration at the start; RK4, the stages' weighted mean (w⁺ − w)/dt."""
        self._configure(dt, rk4)
        d = self.mj_data
        if not self._is_current(q, w):
            self._to_mujoco(d, q, w)
        d.ctrl[:] = self._ctrl(tau)
        self._mj.mj_step(self.mj_model, d)
        if d.ncon:
            if self._obstacle_geoms.size:  # the robot touches the ground or an obstacle, nothing else
                hit = np.isin(d.contact.geom[: d.ncon], self._obstacle_geoms).any(axis=1)
                self.obstacle_contact_steps += bool(hit.any())
                self.contact_steps += not bool(hit.all())
            else:
                self.contact_steps += 1
        q_next, w_next, a = self._from_mujoco(d)
        self._q_out, self._w_out = q_next, w_next
        return q_next, w_next, a

    def rates(self, q: np.ndarray, w: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(v, MuJoCo's forward acceleration at (q, v) under ``tau``), on a scratch data (the state is untouched)."""
        s = self._scratch
        self._to_mujoco(s, q, w)
        s.ctrl[:] = self._ctrl(tau)
        self._mj.mj_forward(self.mj_model, s)
        return w, self._from_mujoco(s)[2]

    def tangent(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """w itself."""
        return w

    def joint_velocity(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """w itself."""
        return w
