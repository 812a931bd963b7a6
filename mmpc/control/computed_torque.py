r"""Feedback linearization of an arm by computed torque (thesis eq. 2.28–2.29, 2.75–2.76).

    tau = M(q) a_cmd + C(q, v) v + g(q)

turns the arm into decoupled double integrators q̈ = a_cmd when the controller's model equals the plant.
The whole right-hand side is one RNEA call, ``rnea(q, v, a_cmd)``: M and C are never assembled. The
controller holds its own :class:`~mmpc.robot.Robot`, which may differ from the plant's (payload, scaled
masses) for mismatch studies.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from mmpc.control.laws import PDLaw
from mmpc.control.protocol import Reference
from mmpc.errors import ParameterError
from mmpc.robot import Robot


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

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        self(t0, q, w)

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        ref = self.reference.sample(t)
        e = ref.pos - q if self._euclidean else pin.difference(self._model, q, ref.pos)
        self.law(e, ref.vel - v, ref.acc, out=self.a_cmd)
        self.y[:] = q
        self.y_ref[:] = ref.pos
        self.v_ref[:] = ref.vel
        return pin.rnea(self._model, self._data, q, v, self.a_cmd)
