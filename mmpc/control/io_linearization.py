"""Input-output linearization of a mobile base about an output point C (thesis sect. 3.4.1).

The output is y = (x_c, y_c), the world position of a point C fixed to the base (eq. 3.30, corrected in
docs/errata.md); its velocity is ydot = Γ(q) eta with the decoupling matrix Γ (eq. 3.31-3.33, corrected)
and its acceleration ÿ = Γ̇ eta + Γ etadot (eq. 3.34). Choosing the drive accelerations
u = Γ⁻¹ (a_cmd − Γ̇ eta) (eq. 3.36) and the torques tau = M̄ u + V̄ (eq. 3.37) makes ÿ = a_cmd exactly: two
decoupled double integrators, on which any outer law of :mod:`mmpc.control.laws` runs
(:class:`mmpc.control.base_tracking.IOTracking`).

It is written against the :class:`mmpc.base.MobileBase` protocol, for any base whose S(q) is given, under
these assumptions (checked at construction where they can be):

* the base frame's planar pose (x, y, theta) and its rates are the protocol's ``planar_pose``,
  ``planar_jacobian`` (rows of S) and ``planar_drift`` (rows of Ṡ eta), and C is fixed to the base body, so
  ∂y/∂(x, y, theta) = [I₂, J Rot(theta) p] with p = C − O in the base frame;
* the other joints do not move the base frame (their columns of ``planar_jacobian`` are zero), so Γ has
  the n_drive drive columns only;
* the torques are the base's ``inverse_dynamics`` (B̄ = I for a differential drive, tau ordered like eta; the
  least-norm wheel torques of :class:`mmpc.base.OmniBase`, whose nu is n_eta + 1);
* a base kind may offer the four maps in closed form (``point_output(x_ca, y_ca)``, a
  :class:`mmpc.base.PointOutput`): the differential drive does (:mod:`mmpc.base.diff_drive_output`, the
  arithmetic of the thesis reproduction), and the generic form is tested against it;
* with n_drive = 2 (a differential drive) Γ is square and inverted exactly; with more drive inputs (a
  holonomic base) u is the least-norm solution of Γ u = a_cmd − Γ̇ eta (the heading is then not an output:
  it gets the least-norm share of the acceleration).
"""

from __future__ import annotations

import math
from typing import Generic, TypeVar

import numpy as np
import pinocchio as pin

from mmpc.base import MobileBase, PointOutput
from mmpc.errors import ParameterError, SingularityError

__all__ = ["IOLinearization"]

#: The base kind a linearization is about: ``IOLinearization[DiffDriveModel]`` keeps its diff-drive members typed.
BaseT = TypeVar("BaseT", bound=MobileBase)

#: Γ is treated as singular when its smallest singular value is below this fraction of its largest.
_SINGULAR_REL = 1.0e-9


class IOLinearization(Generic[BaseT]):
    """Input-output linearization of the base about an output point C (eq. 3.30-3.37).

    The output is y = (x_c, y_c), the world position of the point with coordinates (x_c^a, y_c^a) in the
    base frame measured from the base's reference point (the axle midpoint A of a differential drive,
    eq. 3.30). For a differential drive, with (forward speed of A, thetadot)::

        ydot = Γ(q) eta,   Γ = Rot(theta) [[1, -y_c^a], [0, x_c^a]] [[R/2, R/2], [R/2L, -R/2L]]

    (wheel signs aside), so det Γ = -R² x_c^a / (2L): Γ is singular exactly when C is on the wheel axis
    (x_c^a = 0), whatever y_c^a and theta. The torques of eq. 3.36-3.37 make ÿ = a_cmd exactly.

    Args:
        base: the base model (any :class:`~mmpc.base.MobileBase`; module docstring for the assumptions).
        x_ca: x_c^a [m], forward offset of C from the reference point (non-zero for a differential drive).
        y_ca: y_c^a [m], leftward offset of C from the reference point.

    Raises:
        SingularityError: Γ at the neutral configuration has rank < 2 (C on the wheel axis of a differential
            drive: Γ cannot be inverted).
        ParameterError: an offset is not finite, or the other joints of the base move its frame.
    """

    def __init__(self, base: BaseT, x_ca: float, y_ca: float = 0.0) -> None:
        if not (math.isfinite(x_ca) and math.isfinite(y_ca)):
            raise ParameterError(f"IOLinearization: offset (x_c^a, y_c^a) = ({x_ca}, {y_ca}) m must be finite")
        self.base: BaseT = base
        self.x_ca = float(x_ca)
        self.y_ca = float(y_ca)
        self.n_drive = nd = base.n_drive
        xr, yr = base.reference_point
        self._p = (xr + self.x_ca, yr + self.y_ca)  # C from O, base frame
        # the base's closed form of the four maps when it offers one (the differential drive), else the generic form
        closed: PointOutput | None = None
        point_output = getattr(base, "point_output", None)
        if callable(point_output):
            closed = point_output(self.x_ca, self.y_ca)
        self._gamma = self.generic_gamma if closed is None else closed.decoupling_matrix
        self._velocity = self.generic_velocity if closed is None else closed.output_velocity
        self._drift = self.generic_drift if closed is None else closed.decoupling_drift
        self._inputs = self.generic_inputs if closed is None else closed.wheel_inputs
        q0 = pin.neutral(base.model)
        J0 = base.planar_jacobian(q0)
        if np.any(J0[:, nd:] != 0.0):
            raise ParameterError("IOLinearization: the base's other joints (eta[n_drive:]) move the base frame")
        sv = np.linalg.svd(self.decoupling_matrix(q0), compute_uv=False)
        if not sv[-1] > _SINGULAR_REL * sv[0]:
            if nd == 2:
                raise SingularityError(
                    f"IOLinearization: offset (x_c^a, y_c^a) = ({x_ca:g}, {y_ca:g}) m puts C on the wheel axis, so "
                    f"the decoupling matrix Γ (eq. 3.33) is singular (det Γ = -R² x_c^a / (2L) = 0): choose x_c^a != 0"
                )
            raise SingularityError(
                f"IOLinearization: offset (x_c^a, y_c^a) = ({x_ca:g}, {y_ca:g}) m makes the decoupling matrix Γ "
                "(eq. 3.33) singular (rank < 2): choose another offset"
            )

    def _rot_p(self, th: float) -> tuple[float, float, float, float]:
        """cos, sin of the heading and Rot(theta) p, C − O in the world [m]."""
        c, s = math.cos(th), math.sin(th)
        px, py = self._p
        return c, s, c * px - s * py, s * px + c * py

    def output(self, q: np.ndarray) -> np.ndarray:
        """y = (x_c, y_c) [m], world position of C (eq. 3.30 corrected)."""
        x, y, th = self.base.planar_pose(q)
        _, _, rx, ry = self._rot_p(float(th))
        return np.array([x + rx, y + ry])

    def base_origin(self, point: np.ndarray, theta: float) -> np.ndarray:
        """(x, y) [m] of the base frame origin that puts C at ``point`` [m] with heading ``theta`` [rad].

        The inverse of :meth:`output` in the position: q[:2] = point − Rot(theta) (C from O).
        """
        _, _, rx, ry = self._rot_p(theta)
        return np.array([float(point[0]) - rx, float(point[1]) - ry])

    def _output_jacobian(self, q: np.ndarray) -> np.ndarray:
        """∂y/∂(x, y, theta) = [I₂, J Rot(theta) p], 2 x 3 [1, 1, m]."""
        _, _, rx, ry = self._rot_p(self.base.heading(q))
        return np.array([[1.0, 0.0, -ry], [0.0, 1.0, rx]])

    def decoupling_matrix(self, q: np.ndarray) -> np.ndarray:
        """Γ(q), 2 x n_drive [m/rad] (eq. 3.31-3.33 corrected): the base's closed form, else :meth:`generic_gamma`."""
        return self._gamma(q)

    def output_velocity(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """ydot = Γ eta [m/s] (eq. 3.31)."""
        return self._velocity(q, eta)

    def decoupling_drift(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """Γ̇ eta [m/s²] (eq. 3.34)."""
        return self._drift(q, eta)

    def wheel_inputs(self, q: np.ndarray, eta: np.ndarray, a_cmd: np.ndarray) -> np.ndarray:
        """u = Γ⁻¹ (a_cmd - Γ̇ eta) [rad/s²], the drive accelerations giving ÿ = a_cmd (eq. 3.36), (n_drive,)."""
        return self._inputs(q, eta, a_cmd)

    def generic_gamma(self, q: np.ndarray) -> np.ndarray:
        """Γ(q) = ∂y/∂q S(q) restricted to the drive columns, 2 x n_drive [m/rad] (eq. 3.31-3.33 corrected).

        The other joints do not move C, so their columns of ∂y/∂q S are zero.
        """
        return self._output_jacobian(q) @ self.base.planar_jacobian(q)[:, : self.n_drive]

    def generic_velocity(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """ydot = Γ eta [m/s] (eq. 3.31) from the rows of S."""
        return self._output_jacobian(q) @ (self.base.planar_jacobian(q) @ eta)

    def generic_drift(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """Γ̇ eta [m/s²] (eq. 3.34): ∂y/∂q (Ṡ eta) + (d/dt ∂y/∂q) v = ∂y/∂q (Ṡ eta) − thetadot² Rot(theta) p."""
        base = self.base
        _, _, rx, ry = self._rot_p(base.heading(q))
        thd = float(base.planar_jacobian(q)[2] @ eta)
        d = base.planar_drift(q, eta)
        return np.array([d[0] - ry * d[2] - thd * thd * rx, d[1] + rx * d[2] - thd * thd * ry])

    def generic_inputs(self, q: np.ndarray, eta: np.ndarray, a_cmd: np.ndarray) -> np.ndarray:
        """u = Γ⁻¹ (a_cmd - Γ̇ eta) [rad/s²] from :meth:`generic_gamma` and :meth:`generic_drift`, (n_drive,).

        The wheel accelerations of a differential drive; the least-norm solution with more than two drive
        inputs (module docstring).
        """
        gamma = self.generic_gamma(q)
        rhs = np.asarray(a_cmd, dtype=float) - self.generic_drift(q, eta)
        if self.n_drive == 2:
            (a, b), (c, d) = gamma
            det = a * d - b * c
            return np.array([d * rhs[0] - b * rhs[1], a * rhs[1] - c * rhs[0]]) / det
        return np.asarray(np.linalg.lstsq(gamma, rhs, rcond=None)[0])

    def wheel_torques(
        self,
        q: np.ndarray,
        eta: np.ndarray,
        a_cmd: np.ndarray,
        joint_acc: np.ndarray | None = None,
    ) -> np.ndarray:
        """tau = M̄ u + V̄ (eq. 3.37) with u = [Γ⁻¹ (a_cmd - Γ̇ eta), joint_acc] [N m], ordered like eta.

        Computed by the base's ``inverse_dynamics`` (one RNEA call, no M, for a differential drive).

        Args:
            q: configuration (nq,).
            eta: reduced velocity (n_eta,) [rad/s].
            a_cmd: commanded output acceleration ÿ = (ẍ_c, ÿ_c) [m/s²] (the thesis's synthetic control v,
                eq. 3.35-3.38).
            joint_acc: commanded accelerations of the other joints (n_eta - n_drive,) [rad/s²]; default zero.

        Returns:
            [drive torques (tau_R, tau_L), other joint torques...] (n_eta,) [N m].
        """
        base = self.base
        nd = self.n_drive
        u = np.zeros(base.n_eta)
        u[:nd] = self.wheel_inputs(q, eta, a_cmd)
        if joint_acc is not None:
            u[nd:] = joint_acc
        return base.inverse_dynamics(q, eta, u)
