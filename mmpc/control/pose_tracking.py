r"""Full planar-pose tracking of a holonomic base: x, y and the heading, each a double integrator.

A base with three drive inputs whose planar Jacobian is invertible (the mecanum base :class:`mmpc.base.OmniBase`)
needs no offset point: the position of a point C of the base (by default its origin O, offset 0) *and* the
heading theta are outputs, and the drive accelerations u solve the square system

.. math::

    \begin{bmatrix} Γ(q) \\ J_θ(q) \end{bmatrix} u =
    \begin{bmatrix} a_{cmd} - \dot Γ η \\ a_θ - \dot J_θ η \end{bmatrix}, \qquad
    a_θ = \ddot θ_{ref} + k_p^θ\, \mathrm{wrap}(θ_{ref} - θ) + k_d^θ (\dot θ_{ref} - \dot θ)

(Γ, Γ̇η the I/O linearization of C, :class:`~mmpc.control.io_linearization.IOLinearization`; J_θ the yaw row of
the base's ``planar_jacobian``), then tau = the base's ``inverse_dynamics`` (for the omni base the least-norm
wheel torques). On a perfect model x_c, y_c and theta then obey ë + kd ė + kp e = 0 independently.

:class:`PoseTracking` is an :class:`~mmpc.control.base_tracking.IOTracking` (same outer law on C, same records
``y``, ``y_ref``, ``v_ref``, ``a_cmd`` of C, same hold of the other joints), so the mobile-manipulator controller
composes it unchanged; it adds the heading (``theta``, ``theta_ref`` after each call).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from mmpc.control.base_tracking import IOTracking
from mmpc.control.gains import Gains
from mmpc.control.io_linearization import IOLinearization
from mmpc.control.laws import PDLaw
from mmpc.errors import ParameterError, SingularityError
from mmpc.plan.trajectory import Reference

__all__ = ["PoseTracking"]


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class PoseTracking(IOTracking):
    """Tracks C's reference and a heading reference with a base of three drive inputs (module docstring).

    Args:
        io: the linearization about C (offset 0: C = O); its base must have ``n_drive == 3``.
        law: the outer law of (x_c, y_c), two outputs.
        reference: C's reference (dimension 2).
        heading: the heading reference: a number [rad] (constant), a :class:`~mmpc.plan.trajectory.Reference` of
            dimension 1 [rad, rad/s, rad/s²], or ``None`` to hold the heading seen at :meth:`reset`.
        heading_gains: (kp [1/s²], kd [1/s]) of the heading; default the law's gains of x_c.
        feedforward, hold_gains: as :class:`IOTracking`.

    Raises:
        ParameterError: the base does not have three drive inputs, or a bad heading reference.
        SingularityError: [Γ; J_θ] is singular at the neutral configuration.
    """

    def __init__(
        self,
        io: IOLinearization,
        law: PDLaw,
        reference: Reference,
        heading: float | Reference | None = None,
        *,
        heading_gains: Gains | None = None,
        feedforward: bool = True,
        hold_gains: Gains | None = None,
    ) -> None:
        if io.base.n_drive != 3:
            raise ParameterError(
                f"PoseTracking needs a base with 3 drive inputs (x, y and heading independent), this one has "
                f"{io.base.n_drive}"
            )
        super().__init__(io, law, reference, feedforward=feedforward, hold_gains=hold_gains)
        if heading is not None and not isinstance(heading, int | float):
            if getattr(heading, "dim", None) != 1:
                raise ParameterError("PoseTracking: the heading reference must be a number [rad] or of dimension 1")
        elif heading is not None and not math.isfinite(heading):
            raise ParameterError(f"PoseTracking: heading = {heading!r} must be finite [rad]")
        self.heading = self._heading_given = heading
        self.heading_gains = heading_gains or Gains(float(law.kp[0]), float(law.kd[0]))
        self._theta_hold: float | None = None
        self.theta = 0.0
        self.theta_ref = 0.0
        self.a_theta = 0.0
        sv = np.linalg.svd(self._pose_matrix(pin.neutral(io.base.model)), compute_uv=False)
        if not sv[-1] > 1e-9 * sv[0]:
            raise SingularityError("PoseTracking: the pose Jacobian [Γ; J_θ] of the base is singular")

    def hold_heading(self, theta: float) -> None:
        """From now on, hold the heading ``theta`` [rad] (the mobile-manipulator controller calls it at the switch,
        so that the arm's goal, solved from the actual pose, stays valid)."""
        self.heading = float(theta)

    def _pose_matrix(self, q: np.ndarray) -> np.ndarray:
        nd = self.n_drive
        return np.vstack([self.io.decoupling_matrix(q), self.io.base.planar_jacobian(q)[2:3, :nd]])

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        """Remember the posture (and heading, when none is given) to hold, and fill the records at t0."""
        self.heading = self._heading_given
        self._theta_hold = self.io.base.heading(q)
        super().reset(t0, q, w)
        self._heading_command(t0, q, w)

    def _heading_ref(self, t: float) -> tuple[float, float, float]:
        h = self.heading
        if h is None:
            return (0.0 if self._theta_hold is None else self._theta_hold), 0.0, 0.0
        if isinstance(h, int | float):
            return float(h), 0.0, 0.0
        s = h.sample(t)
        return float(s.pos[0]), float(s.vel[0]), float(s.acc[0])

    def _heading_command(self, t: float, q: np.ndarray, eta: np.ndarray) -> float:
        base = self.io.base
        th_ref, w_ref, a_ref = self._heading_ref(t)
        th = base.heading(q)
        thd = float(base.planar_jacobian(q)[2] @ eta)
        kp, kd = self.heading_gains
        self.theta, self.theta_ref = th, th_ref
        self.a_theta = (a_ref if self.feedforward else 0.0) + kp * _wrap(th_ref - th) + kd * (w_ref - thd)
        return self.a_theta

    def wheel_torques(
        self, t: float, q: np.ndarray, eta: np.ndarray, joint_acc: np.ndarray | None = None
    ) -> np.ndarray:
        """tau [N m] (the base's actuators, ordered like its ``inverse_dynamics``) giving ÿ_c = a_cmd and
        θ̈ = a_θ, and ``joint_acc`` (default: the hold PD) to the other joints."""
        a_cmd = self.command(t, q, eta)
        a_th = self._heading_command(t, q, eta)
        if joint_acc is None and self.n_other:
            joint_acc = self.hold_acceleration(q, eta)
        return self.pose_torques(q, eta, np.array([a_cmd[0], a_cmd[1], a_th]), joint_acc)

    def heading_sample(self, t: float) -> tuple[float, float, float]:
        """The heading reference at t [s]: (theta [rad], its rate [rad/s], its acceleration [rad/s²])."""
        return self._heading_ref(t)

    def pose_torques(
        self, q: np.ndarray, eta: np.ndarray, a_pose: np.ndarray, joint_acc: np.ndarray | None = None
    ) -> np.ndarray:
        """tau [N m] giving (ẍ_c, ÿ_c, θ̈) = ``a_pose`` [m/s², m/s², rad/s²] and ``joint_acc`` (default 0) to the
        other joints: u = [Γ; J_θ]⁻¹ (a_pose − drift), tau = the base's ``inverse_dynamics`` (affine in a_pose)."""
        base, io, nd = self.io.base, self.io, self.n_drive
        rhs = np.empty(3)
        rhs[:2] = np.asarray(a_pose[:2], dtype=float) - io.decoupling_drift(q, eta)
        rhs[2] = float(a_pose[2]) - float(base.planar_drift(q, eta)[2])
        u = np.zeros(base.n_eta)
        u[:nd] = np.linalg.solve(self._pose_matrix(q), rhs)
        if joint_acc is not None:
            u[nd:] = joint_acc
        return base.inverse_dynamics(q, eta, u)
