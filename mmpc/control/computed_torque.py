r"""Feedback linearization of an arm by computed torque (thesis eq. 2.28–2.29, 2.75–2.76).

    tau = M(q) a_cmd + C(q, v) v + g(q)

turns the arm into decoupled double integrators q̈ = a_cmd when the controller's model equals the plant.
The whole right-hand side is one RNEA call, ``rnea(q, v, a_cmd)``: M and C are never assembled. The
controller holds its own :class:`~mmpc.robot.Robot`, which may differ from the plant's (payload, scaled
masses) for mismatch studies.

Fast path: :meth:`ComputedTorque.fused_terms` hands :func:`mmpc.sim.simulate` the controller as plain terms
when its law offers PD gains (:meth:`~mmpc.control.laws.PDLaw.pd_gains`) and its reference a constant goal
(:meth:`~mmpc.plan.JointSetpoint.constant_goal`); the simulator then runs controller and plant fused
(mmpc.sim.fused_loop, in C++ when the native kernel is built). A subclass inherits the capability; one that
overrides ``__call__`` gets ``None`` (its ``__call__`` is honoured by the general loop): override
``fused_terms`` too to keep the fast path, or return ``None`` from it to refuse it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from mmpc.control.laws import PDLaw
from mmpc.errors import ParameterError
from mmpc.plan.trajectory import Reference
from mmpc.robot import Robot

__all__ = ["ComputedTorque", "SetpointPD"]


class SetpointPD(NamedTuple):
    """The controller as plain terms, tau = RNEA(q, v, kp (q_goal − q) − kd v), for a fused simulation loop.

    ``a_cmd`` and ``y`` are the controller's own output arrays: the fused loop leaves in them what the
    controller's last call would have (the synthetic control [rad/s²] and the measured q [rad]).
    """

    model: pin.Model
    data: pin.Data
    kp: np.ndarray  # [1/s²]
    kd: np.ndarray  # [1/s]
    q_goal: np.ndarray  # [rad]
    a_cmd: np.ndarray  # [rad/s²]
    y: np.ndarray  # [rad]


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
        self._setpoint: tuple[Reference, np.ndarray | None] | None = None

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        """Start a run: one call at (t0, q, w) sets the outputs."""
        self(t0, q, w)

    def _goal(self) -> np.ndarray | None:
        """The reference's constant goal when it offers one (``constant_goal``; cached per reference object)."""
        ref = self.reference
        if self._setpoint is None or self._setpoint[0] is not ref:
            constant_goal = getattr(ref, "constant_goal", None)
            goal = None if constant_goal is None else constant_goal()
            self._setpoint = (ref, None if goal is None else np.asarray(goal, dtype=float))
        return self._setpoint[1]

    def fused_terms(self) -> SetpointPD | None:
        """This controller as :class:`SetpointPD` terms, the capability :func:`mmpc.sim.simulate` fuses controller
        and plant with: when the law offers PD gains (``pd_gains``), the reference a constant goal
        (``constant_goal``), and the robot is an arm (nq == nv); ``None`` otherwise.

        A subclass that overrides ``__call__`` gets ``None`` (the fused loop would not call it): override
        ``fused_terms`` too to keep the fast path.
        """
        if type(self).__call__ is not ComputedTorque.__call__ or not self._euclidean:
            return None
        goal = self._goal()
        pd_gains = getattr(self.law, "pd_gains", None)
        gains = None if pd_gains is None else pd_gains()
        if goal is None or gains is None:
            return None
        return SetpointPD(self._model, self._data, gains.kp, gains.kd, goal, self.a_cmd, self.y)

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The torque [N m] at time t [s] for the measured state (q [rad], v [rad/s])."""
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
