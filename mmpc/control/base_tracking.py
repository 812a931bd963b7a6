r"""Trajectory tracking of a differential-drive base: I/O linearization + an outer law on C (thesis sect. 3.4).

The input-output linearization (:class:`~mmpc.control.io_linearization.IOLinearization`, eq. 3.30-3.37) turns
the base into two decoupled double integrators ẍ_c = a_x, ÿ_c = a_y (eq. 3.38-3.39). On each, the outer law of
:mod:`mmpc.control.laws` closes the loop with the reference of C fed forward:

    a_cmd = ff · ÿ_ref + kp (y_ref − y) + kd (ẏ_ref − ẏ),   tau = M̄ Γ⁻¹ (a_cmd − Γ̇ eta) + V̄   (eq. 3.36-3.37)

* the thesis's predictive law with the "effort" cost (eq. 3.41-3.46): kp = 2h/(h³ + 4ρ), kd = h kp
  (:func:`mmpc.control.predictive.predictive_law`);
* the literature baseline of Yamamoto & Yun (thesis ref. [1], Fig. 3.16), a PD on the linearized outputs with
  kp = 2, kd = 5: the same structure with given gains (``kind = "fl-pd"``).

The thesis's eq. 3.43 is the set-point form v1 = k1 (x_cd − x_c) − k2 ẋ_c: with a moving reference and no
feed-forward it lags by kd/kp · |ẏ_ref| = h |ẏ_ref| in steady state. ``feedforward=False`` is that literal law
(for the reproduction report); the default feeds the reference's velocity and acceleration forward, so the
error obeys ë + kd ė + kp e = 0 exactly on a perfect model.

The class is small so that a mobile-manipulator controller can compose it: :meth:`IOTracking.command` gives
the base's a_cmd alone, and :meth:`IOTracking.wheel_torques` takes the arm's joint accelerations (default: hold
the posture seen at :meth:`reset` with a PD) and returns the torques of the whole coupled system in one RNEA.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from mmpc.control.gains import Gains
from mmpc.control.io_linearization import IOLinearization
from mmpc.control.laws import PDLaw
from mmpc.errors import ParameterError
from mmpc.plan.trajectory import Reference

__all__ = ["IOTracking", "TrackingTerms"]


class TrackingTerms(NamedTuple):
    """:class:`IOTracking` as plain terms (:meth:`IOTracking.tracking_terms`)."""

    base: Any  # the controller's model of the base (a DiffDriveModel)
    point: tuple[float, float, float, float]  # x_c^a, y_c^a, and C from the base frame's origin (x, y) [m]
    kp: np.ndarray
    kd: np.ndarray
    ff: np.ndarray
    line: tuple[np.ndarray, np.ndarray, float, bool]  # start, goal, duration, quintic
    feedforward: bool


class IOTracking:
    """The base controller: tau = I/O linearization of C + an outer double-integrator law (eq. 3.36-3.43).

    A :class:`~mmpc.control.protocol.Controller` for a plant :class:`~mmpc.base.MobileBase` (w = eta): the
    differential drive :class:`~mmpc.base.DiffDriveModel`, or any base kind the linearization accepts.
    After each call it keeps ``y`` = (x_c, y_c) [m], ``y_ref`` [m], ``v_ref`` [m/s] and ``a_cmd`` [m/s²], which
    the simulator records.

    Args:
        io: the linearization about C (its ``base`` is the controller's model of the robot).
        law: outer law with two outputs (x_c, y_c).
        reference: C's reference, ``sample(t) -> (pos, vel, acc)`` of dimension 2 [m, m/s, m/s²].
        feedforward: feed ẏ_ref and ÿ_ref forward (default). ``False`` is the thesis's literal eq. 3.43,
            a_cmd = kp (y_ref − y) − kd ẏ.
        hold_gains: PD gains (kp [1/s²], kd [1/s]) of the default "hold" acceleration of the other joints
            (an arm on the base); default: the law's gains of x_c.

    Raises:
        ParameterError: the law or the reference is not two-dimensional.
    """

    def __init__(
        self,
        io: IOLinearization,
        law: PDLaw,
        reference: Reference,
        *,
        feedforward: bool = True,
        hold_gains: Gains | None = None,
    ) -> None:
        if law.n != 2:
            raise ParameterError(f"IOTracking: the outer law has {law.n} outputs, expected 2 (x_c, y_c)")
        if reference.dim != 2:
            raise ParameterError(f"IOTracking: the reference of C has dimension {reference.dim}, expected 2")
        self.io = io
        self.law = law
        self.reference = reference
        self.feedforward = bool(feedforward)
        base = io.base
        self.n_drive = base.n_drive
        self.n_other = base.n_eta - base.n_drive
        self.hold_gains = hold_gains or Gains(float(law.kp[0]), float(law.kd[0]))
        self._other_v = np.asarray(base.other_v_index, dtype=int)
        self._q_hold: np.ndarray | None = None
        self.y = np.zeros(2)
        self.y_ref = np.zeros(2)
        self.v_ref = np.zeros(2)
        self.a_cmd = np.zeros(2)
        self._zero = np.zeros(2)

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        """Remember the posture of the other joints to hold, and fill ``y``, ``y_ref``, ... at t0."""
        self._q_hold = np.array(q, dtype=float)
        self.command(t0, q, w)

    def command(self, t: float, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """The synthetic control a_cmd = (ẍ_c, ÿ_c) [m/s²] at time t [s] (eq. 3.38, 3.43 with feed-forward)."""
        ref = self.reference.sample(t)
        io = self.io
        self.y[:] = io.output(q)
        self.y_ref[:] = ref.pos
        self.v_ref[:] = ref.vel
        y_dot = io.output_velocity(q, eta)
        if self.feedforward:
            self.law(ref.pos - self.y, ref.vel - y_dot, ref.acc, out=self.a_cmd)
        else:
            self.law(ref.pos - self.y, -y_dot, self._zero, out=self.a_cmd)
        return self.a_cmd

    def hold_acceleration(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """PD acceleration [rad/s²] holding the other joints at their posture of :meth:`reset` (n_eta − n_drive,)."""
        if self.n_other == 0:
            return np.zeros(0)
        if self._q_hold is None:
            self._q_hold = np.array(q, dtype=float)
        base = self.io.base
        dq = pin.difference(base.model, q, self._q_hold)[self._other_v]
        kp, kd = self.hold_gains
        return kp * dq - kd * np.asarray(eta[self.n_drive :], dtype=float)

    def wheel_torques(
        self, t: float, q: np.ndarray, eta: np.ndarray, joint_acc: np.ndarray | None = None
    ) -> np.ndarray:
        """tau = M̄ [Γ⁻¹ (a_cmd − Γ̇ eta); joint_acc] + V̄ [N m] (eq. 3.36-3.37), ordered like eta.

        Args:
            t: time [s].
            q: configuration (nq,).
            eta: reduced velocity [drive inputs (phiR_dot, phiL_dot), other joints...] (n_eta,) [rad/s].
            joint_acc: accelerations of the other joints (n_eta − n_drive,) [rad/s²], e.g. from an arm controller;
                default: :meth:`hold_acceleration`.

        Returns:
            [drive torques (tau_R, tau_L), other joint torques...] (n_eta,) [N m]: the drive torques that make
            ÿ = a_cmd, and the torques that give the other joints ``joint_acc``, for the coupled dynamics.
        """
        a_cmd = self.command(t, q, eta)
        if joint_acc is None and self.n_other:
            joint_acc = self.hold_acceleration(q, eta)
        return self.io.wheel_torques(q, eta, a_cmd, joint_acc)

    def __call__(self, t: float, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        return self.wheel_torques(t, q, w)

    def tracking_terms(self, other_joints: bool = False) -> TrackingTerms | None:
        """The controller as plain terms for a kernel that runs it (mmpc.sim.native_base): the closed-form point
        output of a differential drive, a PD law, a straight-line reference; ``None`` otherwise, and in a subclass (of
        this class, of the linearization, the law or the reference) that overrides a method the kernel replaces.

        Args:
            other_joints: the caller gives the other joints' accelerations (``wheel_torques``'s ``joint_acc``: the
                coupled computed torque of :class:`~mmpc.control.mobile_manipulator.MobileManipulatorController`),
                so a base with other joints (an arm) is run too; without it only a bare base is (the default hold
                law of the other joints, :meth:`hold_acceleration`, is Python's)."""
        return self._kernel_terms(IOTracking, other_joints)

    def _kernel_terms(self, owner: type, other_joints: bool) -> TrackingTerms | None:
        """:meth:`tracking_terms`, the methods the kernel replaces compared with ``owner``'s (this class, or a subclass
        whose own kernel terms add what it changes: :meth:`mmpc.control.mobile_manipulator_robust.IntegralIOTracking.
        integral_terms`)."""
        cls, io = type(self), self.io
        names = ("__call__", "command", "wheel_torques", "hold_acceleration")
        if any(getattr(cls, n) is not getattr(owner, n) for n in names) or (self.n_other and not other_joints):
            return None
        io_names = ("output", "output_velocity", "wheel_inputs", "wheel_torques", "decoupling_matrix")
        if any(getattr(type(io), n) is not getattr(IOLinearization, n) for n in io_names):
            return None
        closed = getattr(io.base, "point_output", None)
        point = closed(io.x_ca, io.y_ca) if callable(closed) else None
        if point is None or getattr(point, "kernel_terms", None) is None:
            return None
        line = getattr(self.reference, "line_terms", None)
        line_terms = line() if callable(line) else None
        pd = getattr(self.law, "pd_gains", None)  # a law of another kind (duck-typed): not the kernel's
        gains = pd() if callable(pd) else None
        if line_terms is None or gains is None or point.kernel_terms() is None or not hasattr(self.law, "ff"):
            return None
        p = io.base.reference_point
        return TrackingTerms(
            io.base,
            (io.x_ca, io.y_ca, p[0] + io.x_ca, p[1] + io.y_ca),
            self.law.kp,
            self.law.kd,
            self.law.ff,
            line_terms,
            self.feedforward,
        )
