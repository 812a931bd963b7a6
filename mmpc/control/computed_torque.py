r"""Feedback linearization of an arm by computed torque (thesis eq. 2.28–2.29, 2.75–2.76).

    tau = M(q) a_cmd + C(q, v) v + g(q)

turns the arm into decoupled double integrators q̈ = a_cmd when the controller's model equals the plant.
The whole right-hand side is one RNEA call, ``rnea(q, v, a_cmd)``: M and C are never assembled. The
controller holds its own :class:`~mmpc.robot.Robot`, which may differ from the plant's (payload, scaled
masses) for mismatch studies.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from mmpc.control.laws import PDLaw
from mmpc.control.protocol import JointSetpoint, Reference
from mmpc.errors import ParameterError
from mmpc.robot import Robot


class SetpointPD(NamedTuple):
    """The controller as plain terms, tau = RNEA(q, v, kp (q_goal − q) − kd v), for a fused simulation loop."""

    model: pin.Model
    data: pin.Data
    kp: np.ndarray  # [1/s²]
    kd: np.ndarray  # [1/s]
    q_goal: np.ndarray  # [rad]


class ComputedTorque:
    """Computed torque with an outer double-integrator law on every joint.

    Args:
        robot: the controller's model of the arm (nv outputs, one per joint).
        law: the outer law (predictive, LQ or given gains), one entry per joint.
        reference: joint reference q_ref(t) (size nq), with velocity and acceleration (size nv).
    """

    def __init__(self, robot: Robot, law: PDLaw, reference: Reference) -> None:
        if law.n != robot.nv:
            raise ParameterError(f"the outer law has {law.n} outputs, the robot has nv = {robot.nv} joints")
        ref0 = reference.sample(0.0)
        if np.size(ref0.pos) != robot.nq or np.size(ref0.vel) != robot.nv or np.size(ref0.acc) != robot.nv:
            raise ParameterError(
                f"the reference gives positions of size {np.size(ref0.pos)} and velocities of size "
                f"{np.size(ref0.vel)}; the robot has nq = {robot.nq}, nv = {robot.nv} (JointSetpoint(q, nv=...))"
            )
        self.robot = robot
        self.law = law
        self.reference = reference
        self._model = robot.model
        self._data = robot.data
        self._euclidean = robot.nq == robot.nv
        n = robot.nv
        self.a_cmd = np.zeros(n)
        self.y = np.zeros(robot.nq)
        self.y_ref = np.zeros(robot.nq)
        self.v_ref = np.zeros(n)
        self._zeros = np.zeros(n)
        self._setpoint: tuple[JointSetpoint, np.ndarray] | None = None

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        self(t0, q, w)

    def _goal(self) -> np.ndarray | None:
        """q_goal when the reference is a :class:`JointSetpoint` (cached: a set point cannot change)."""
        ref = self.reference
        if type(ref) is not JointSetpoint:
            return None
        if self._setpoint is None or self._setpoint[0] is not ref:
            self._setpoint = (ref, ref.goal)
        return self._setpoint[1]

    def setpoint_pd(self) -> SetpointPD | None:
        """This controller as :class:`SetpointPD` terms when it is a :class:`PDLaw` on a set point of an arm
        (nq == nv); ``None`` otherwise. :func:`mmpc.sim.simulate` uses it to fuse controller and plant."""
        goal = self._goal()
        if goal is None or not self._euclidean or type(self.law) is not PDLaw:
            return None
        return SetpointPD(self._model, self._data, self.law.kp, self.law.kd, goal)

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        goal = self._goal()
        if goal is not None and self._euclidean and math.isfinite(t):
            # the arithmetic of the general branch with pos = q_goal, vel = acc = 0, without sampling
            zeros = self._zeros
            self.law(goal - q, zeros - v, zeros, out=self.a_cmd)
            self.y[:] = q
            self.y_ref[:] = goal
            self.v_ref[:] = zeros
            return pin.rnea(self._model, self._data, q, v, self.a_cmd)
        ref = self.reference.sample(t)
        e = ref.pos - q if self._euclidean else pin.difference(self._model, q, ref.pos)
        self.law(e, ref.vel - v, ref.acc, out=self.a_cmd)
        self.y[:] = q
        self.y_ref[:] = ref.pos
        self.v_ref[:] = ref.vel
        return pin.rnea(self._model, self._data, q, v, self.a_cmd)
