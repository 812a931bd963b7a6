"""What the MuJoCo plants share: the model and data, the timestep and integrator set from the loop's (dt, rk4).

``rk4`` selects ``mjINT_RK4`` and semi-implicit Euler ``mjINT_EULER`` (MuJoCo's Euler updates the velocity first,
then the position with the new velocity: the same scheme as mmpc's).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mmpc.robot import Robot
from mmpc.sim.mujoco.contact import import_mujoco
from mmpc.sim.mujoco.model import compile_model

__all__ = ["MujocoStepper"]


class MujocoStepper:
    """The MuJoCo model and data, the timestep and integrator set from the loop's (dt, rk4)."""

    def __init__(self, robot: Robot, spec: Any) -> None:
        self._mj = import_mujoco()
        self.robot = robot
        self.mj_model = compile_model(spec, robot)
        self.mj_data = self._mj.MjData(self.mj_model)
        self._scratch = self._mj.MjData(self.mj_model)
        self._dt = -1.0
        self._rk4: bool | None = None
        self._q_out: np.ndarray | None = None
        self._w_out: np.ndarray | None = None

    @property
    def has_native_step(self) -> bool:
        """True: MuJoCo integrates every step (:class:`~mmpc.sim.NativeSteppingPlant`)."""
        return True

    def _configure(self, dt: float, rk4: bool) -> None:
        if dt != self._dt or rk4 != self._rk4:
            opt = self.mj_model.opt
            opt.timestep = dt
            opt.integrator = self._mj.mjtIntegrator.mjINT_RK4 if rk4 else self._mj.mjtIntegrator.mjINT_EULER
            self._dt, self._rk4 = dt, rk4

    def _is_current(self, q: np.ndarray, w: np.ndarray) -> bool:
        qo, wo = self._q_out, self._w_out
        if qo is None or wo is None:
            return False
        return (q is qo and w is wo) or (np.array_equal(q, qo) and np.array_equal(w, wo))
