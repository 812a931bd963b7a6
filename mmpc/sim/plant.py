"""Plants: what the simulator integrates. A plant maps (q, w, tau) to the rates (dq, dw).

:class:`ArmPlant` is a fixed-base (or holonomic) robot, w = v, dw = ABA(q, v, tau) (eq. 2.12). The
nonholonomic base and the coupled mobile manipulator provide the same three methods (see
:mod:`mmpc.base`).
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np
import pinocchio as pin

from mmpc.robot import Robot

__all__ = ["ArmDynamics", "ArmPlant", "Plant"]


class ArmDynamics(NamedTuple):
    """A plant as plain terms for a fused loop: q̈ = ABA(model, data, q, v, tau) with nq == nv."""

    model: pin.Model
    data: pin.Data


class Plant(Protocol):
    """The interface :func:`mmpc.sim.simulate` needs from a plant."""

    robot: Robot
    nw: int  # size of the velocity-like state w
    nu: int  # size of the actuation tau

    def rates(self, q: np.ndarray, w: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...

    def tangent(self, q: np.ndarray, w: np.ndarray) -> np.ndarray: ...

    def joint_velocity(self, q: np.ndarray, w: np.ndarray) -> np.ndarray: ...


class ArmPlant:
    """Forward dynamics of a fully actuated robot: q̈ = ABA(q, v, tau), thesis eq. 2.12."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.nw = robot.nv
        self.nu = robot.nv
        self._model = robot.model
        self._data = robot.model.createData()  # the plant's own data: the controller may share the model

    @property
    def model(self) -> pin.Model:
        return self._model

    @property
    def data(self) -> pin.Data:
        """The plant's own Pinocchio data, where ABA works."""
        return self._data

    def fused_dynamics(self) -> ArmDynamics | None:
        """The plant as :class:`ArmDynamics`, the capability a fused loop runs on, when nq == nv; ``None`` otherwise,
        and in a subclass that overrides ``rates`` or ``tangent`` (a fused loop would not call them): override
        ``fused_dynamics`` too to keep the fast path."""
        if self.robot.nq != self.nw:
            return None
        return self.arm_dynamics()

    def arm_dynamics(self) -> ArmDynamics | None:
        """The plant as :class:`ArmDynamics` for any nq (continuous joints too), the capability the general loop's
        kernel step runs on (:mod:`mmpc.sim.native_general`); ``None`` in a subclass that overrides ``rates`` or
        ``tangent``."""
        cls = type(self)
        if cls.rates is not ArmPlant.rates or cls.tangent is not ArmPlant.tangent:
            return None
        return ArmDynamics(self._model, self._data)

    def rates(self, q: np.ndarray, w: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q̇, q̈) = (v, ABA(q, v, tau)) [rad/s, rad/s²]."""
        return w, pin.aba(self._model, self._data, q, w, tau)

    def tangent(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """The configuration rate of w: w itself."""
        return w

    def joint_velocity(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """The joint velocities of w: w itself."""
        return w
