"""Input-output linearization of a differential-drive base about an output point C (thesis sect. 3.4.1).

The output is y = (x_c, y_c), the world position of a point C fixed to the base (eq. 3.30, corrected in
docs/errata.md); its velocity is ydot = Γ(q) eta with the 2 x 2 decoupling matrix Γ (eq. 3.31-3.33, corrected)
and its acceleration ÿ = Γ̇ eta + Γ etadot (eq. 3.34). Choosing the wheel accelerations
u = Γ⁻¹ (a_cmd − Γ̇ eta) (eq. 3.36) and the torques tau = M̄ u + V̄ (eq. 3.37) makes ÿ = a_cmd exactly: two
decoupled double integrators, on which any outer law of :mod:`mmpc.control.laws` runs
(:class:`mmpc.control.base_tracking.IOTracking`). The base model (S, M̄, V̄) is :mod:`mmpc.base`.
"""

from __future__ import annotations

import math

import numpy as np

from mmpc.base import DiffDriveModel
from mmpc.errors import ParameterError, SingularityError

__all__ = ["IOLinearization"]

#: |x_c^a| / L below which Γ is treated as singular (its condition number exceeds ~1/this).
_SINGULAR_REL = 1.0e-9


class IOLinearization:
    """Input-output linearization of the base about an output point C (eq. 3.30-3.37).

    The output is y = (x_c, y_c), the world position of the point with coordinates (x_c^a, y_c^a) in the
    base frame measured from the axle midpoint A (eq. 3.30). With v = (forward speed of A, thetadot)::

        ydot = Γ(q) eta,   Γ = Rot(theta) [[1, -y_c^a], [0, x_c^a]] [[R/2, R/2], [R/2L, -R/2L]]

    (wheel signs aside), so det Γ = -R² x_c^a / (2L): Γ is singular exactly when C is on the wheel axis
    (x_c^a = 0), whatever y_c^a and theta. The wheel torques of eq. 3.36-3.37 make ÿ = a_cmd exactly.

    Args:
        base: the base model.
        x_ca: x_c^a [m], forward offset of C from A (non-zero).
        y_ca: y_c^a [m], leftward offset of C from A.

    Raises:
        SingularityError: |x_c^a| <= 1e-9 L (C on the wheel axis: Γ cannot be inverted).
        ParameterError: an offset is not finite.
    """

    def __init__(self, base: DiffDriveModel, x_ca: float, y_ca: float = 0.0) -> None:
        if not (math.isfinite(x_ca) and math.isfinite(y_ca)):
            raise ParameterError(f"IOLinearization: offset (x_c^a, y_c^a) = ({x_ca}, {y_ca}) m must be finite")
        g = base.geometry
        if not abs(x_ca) > _SINGULAR_REL * g.half_track:
            raise SingularityError(
                f"IOLinearization: offset (x_c^a, y_c^a) = ({x_ca:g}, {y_ca:g}) m puts C on the wheel axis, so the "
                f"decoupling matrix Γ (eq. 3.33) is singular (det Γ = -R² x_c^a / (2L) = 0): choose x_c^a != 0"
            )
        self.base = base
        self.x_ca = float(x_ca)
        self.y_ca = float(y_ca)
        self._p = (g.axle_midpoint[0] + self.x_ca, g.axle_midpoint[1] + self.y_ca)  # C from O, base frame
        self._yaw_q = g.yaw_q_index

    def output(self, q: np.ndarray) -> np.ndarray:
        """y = (x_c, y_c) [m], world position of C (eq. 3.30 corrected)."""
        th = float(q[self._yaw_q])
        c, s = math.cos(th), math.sin(th)
        px, py = self._p
        return np.array([q[0] + c * px - s * py, q[1] + s * px + c * py])

    def base_origin(self, point: np.ndarray, theta: float) -> np.ndarray:
        """(x, y) [m] of the base frame origin that puts C at ``point`` [m] with heading ``theta`` [rad].

        The inverse of :meth:`output` in the position: q[:2] = point − Rot(theta) (C from O).
        """
        c, s = math.cos(theta), math.sin(theta)
        px, py = self._p
        return np.array([float(point[0]) - (c * px - s * py), float(point[1]) - (s * px + c * py)])

    def _body(self, eta: np.ndarray) -> tuple[float, float, float]:
        """Body-frame velocity of C and thetadot."""
        fwd, thd = self.base.unicycle_velocity(eta)
        return fwd - thd * self.y_ca, thd * self.x_ca, thd

    def decoupling_matrix(self, q: np.ndarray) -> np.ndarray:
        """Γ(q) = ∂y/∂q S(q) restricted to the wheel columns, 2 x 2 [m/rad] (eq. 3.31-3.33 corrected).

        The other joints do not move C, so their columns of ∂y/∂q S are zero.
        """
        th = float(q[self._yaw_q])
        c, s = math.cos(th), math.sin(th)
        gamma = np.empty((2, 2))
        for j, e in enumerate(((1.0, 0.0), (0.0, 1.0))):
            bx, by, _ = self._body(e)
            gamma[0, j], gamma[1, j] = c * bx - s * by, s * bx + c * by
        return gamma

    def output_velocity(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """ydot = Γ eta [m/s] (eq. 3.31)."""
        th = float(q[self._yaw_q])
        c, s = math.cos(th), math.sin(th)
        bx, by, _ = self._body(eta)
        return np.array([c * bx - s * by, s * bx + c * by])

    def decoupling_drift(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """Γ̇ eta [m/s²] (eq. 3.34): only Rot(theta) varies, so Γ̇ eta = thetadot J ydot."""
        th = float(q[self._yaw_q])
        c, s = math.cos(th), math.sin(th)
        bx, by, thd = self._body(eta)
        return thd * np.array([-(s * bx + c * by), c * bx - s * by])

    def wheel_inputs(self, q: np.ndarray, eta: np.ndarray, a_cmd: np.ndarray) -> np.ndarray:
        """u = Γ⁻¹ (a_cmd - Γ̇ eta) [rad/s²], the wheel accelerations giving ÿ = a_cmd (eq. 3.36)."""
        th = float(q[self._yaw_q])
        c, s = math.cos(th), math.sin(th)
        bx, by, thd = self._body(eta)
        # a_cmd - Γ̇ eta in the base frame, then invert [[1, -y], [0, x]] and eq. 3.11 in closed form.
        wx = float(a_cmd[0]) + thd * (s * bx + c * by)
        wy = float(a_cmd[1]) - thd * (c * bx - s * by)
        rx, ry = c * wx + s * wy, -s * wx + c * wy
        thdd = ry / self.x_ca
        fwd = rx + self.y_ca * thdd
        return self.base.wheel_rates(fwd, thdd)

    def wheel_torques(
        self,
        q: np.ndarray,
        eta: np.ndarray,
        a_cmd: np.ndarray,
        joint_acc: np.ndarray | None = None,
    ) -> np.ndarray:
        """tau = M̄ u + V̄ (eq. 3.37) with u = [Γ⁻¹ (a_cmd - Γ̇ eta), joint_acc] [N m], ordered like eta.

        Computed by :meth:`DiffDriveModel.inverse_dynamics` (one RNEA call, no M).

        Args:
            q: configuration (nq,).
            eta: reduced velocity (n_eta,) [rad/s].
            a_cmd: commanded output acceleration ÿ = (ẍ_c, ÿ_c) [m/s²] (the thesis's synthetic control v,
                eq. 3.35-3.38).
            joint_acc: commanded accelerations of the other joints (n_eta - 2,) [rad/s²]; default zero.

        Returns:
            [tau_R, tau_L, other joint torques...] (n_eta,) [N m].
        """
        base = self.base
        u = np.zeros(base.n_eta)
        u[:2] = self.wheel_inputs(q, eta, a_cmd)
        if joint_acc is not None:
            u[2:] = joint_acc
        return base.inverse_dynamics(q, eta, u)
