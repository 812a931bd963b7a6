"""What a wheeled base on the planar root shares, whatever its wheels: the state-index layout, v = S(q) η and Ṡ,
and the pose rows.

The root is q[:3] = (x, y, θ) [m, m, rad] (``load_robot(..., root_joint="planar")``: three scalar joints, so
θ's index in q is the geometry's ``yaw_q_index``), v[:3] its rates; the wheels' and the other joints' indices
in v come from the base's geometry. The base frame's planar pose is those three coordinates, its Jacobian the
rows x, y, yaw of S(q), and the drift Ṡ(q, η) η of those rows is θ̇ J (ẋ, ẏ) (J the 90° rotation) with 0 for
the yaw, whatever S's columns are (the root's rates are world-frame, v[:2] = Rot(θ) (body velocity)).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

__all__ = ["PlanarRootLayout"]


class _Indices(Protocol):
    @property
    def wheel_v_index(self) -> tuple[int, ...]: ...

    @property
    def other_v_index(self) -> tuple[int, ...]: ...


class PlanarRootLayout:
    """Mixin of the :class:`~mmpc.base.MobileBase` members that only read the layout (module docstring).

    A base class using it sets ``geometry`` (with ``wheel_v_index``, ``other_v_index``) and ``_yaw_q`` (θ's index
    in q) and implements ``_fill_S(q)``: its S(q) buffer at q (nv x n_eta, rows 0-2 the root's x, y, yaw; only
    the x, y rows of its first two columns depend on q, through Rot(θ)), and ``_yaw_rate(eta)``: θ̇ [rad/s].
    """

    geometry: _Indices
    _yaw_q: int

    def _fill_S(self, q: np.ndarray) -> np.ndarray:
        raise NotImplementedError(f"{type(self).__name__} must implement _fill_S(q)")

    def _yaw_rate(self, eta: np.ndarray) -> float:
        raise NotImplementedError(f"{type(self).__name__} must implement _yaw_rate(eta)")

    @property
    def wheel_v_index(self) -> tuple[int, ...]:
        """Indices in v of the wheel rates (the geometry's order)."""
        return self.geometry.wheel_v_index

    @property
    def other_v_index(self) -> tuple[int, ...]:
        """Indices in v of the other joints, in v order (eta[n_drive:])."""
        return self.geometry.other_v_index

    def heading(self, q: np.ndarray) -> float:
        """Yaw θ of the base [rad] (eq. 3.1)."""
        return float(q[self._yaw_q])

    def planar_pose(self, q: np.ndarray) -> np.ndarray:
        """(x, y, θ) [m, m, rad] of the base frame origin O (eq. 3.1)."""
        return np.array([q[0], q[1], q[self._yaw_q]], dtype=float)

    def planar_jacobian(self, q: np.ndarray) -> np.ndarray:
        """(ẋ, ẏ, θ̇) of O per unit eta, 3 x n_eta: rows x, y, yaw of S(q) (eq. 3.12)."""
        return self._fill_S(q)[:3].copy()

    def S_dot(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """Ṡ(q, eta) = dS/dt along v = S eta: only the x, y rows of the first two columns move (the drive columns
        rotated by Rot(θ)), dS_xy/dt = θ̇ J S_xy."""
        S = self._fill_S(q)
        thd = self._yaw_rate(eta)
        Sd = np.zeros_like(S)
        Sd[0, :2] = -thd * S[1, :2]
        Sd[1, :2] = thd * S[0, :2]
        return Sd

    def velocity(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """v = S(q) eta [m/s, rad/s] (eq. 3.21), in Pinocchio's v order."""
        return self._fill_S(q) @ eta

    def tangent(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Configuration rate for ``integrate`` = v = S(q) w (``mmpc.sim.plant.Plant`` protocol)."""
        return self._fill_S(q) @ w

    def joint_velocity(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Pinocchio's v = S(q) w (``mmpc.sim.plant.Plant`` protocol)."""
        return self._fill_S(q) @ w

    def planar_drift(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """Rows x, y, yaw of Ṡ(q, eta) eta [m/s², rad/s²]: θ̇ J (ẋ, ẏ), and 0 for the yaw."""
        v = self._fill_S(q)[:3] @ eta
        return np.array([-v[2] * v[1], v[2] * v[0], 0.0])
