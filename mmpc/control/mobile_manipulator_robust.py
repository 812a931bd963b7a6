r"""The mobile manipulator's controller with model-error compensation (issue #18, docs/beyond.md).

* The **base** tracks C with integral action (:class:`IntegralIOTracking`): the I/O linearization of
  :class:`~mmpc.control.base_tracking.IOTracking` with the outer law a_cmd = ÿ_ref + kp e + kd ė + ki ∫e, the
  integral frozen while |e| exceeds ``integral_band`` (conditional integration, as in
  :class:`~mmpc.control.integral.IntegralComputedTorque`). A base mass or inertia error scales the decoupling
  matrix's torques: the loop then sees a_actual = a_cmd (1 + δ) + d, whose constant part the integral removes.
* The **arm** (decoupled model: the arm on a locked base) compensates the generalized-momentum observer's
  estimate (:class:`~mmpc.control.observer.MomentumObserver`): τ_arm = RNEA_arm(q, v, a_cmd) − r, so its
  payload, its mass errors and the base's reaction (the base's accelerations seen by the arm) are rejected as
  the disturbance τ_d they are.

Either may be omitted (``arm_observer_gain=None`` keeps the thesis's arm; a plain
:class:`~mmpc.control.base_tracking.IOTracking` keeps the thesis's base).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from mmpc.base import MobileBase
from mmpc.control.base_tracking import IOTracking, TrackingTerms
from mmpc.control.integral import PIDLaw
from mmpc.control.io_linearization import IOLinearization
from mmpc.control.laws import PDLaw, per_output, saturate
from mmpc.control.mobile_manipulator import MobileManipulatorController, MobileManipulatorTerms
from mmpc.control.observer import MomentumObserver
from mmpc.errors import ParameterError
from mmpc.plan.trajectory import Reference
from mmpc.plan.two_phase import Plan
from mmpc.robot import Robot

__all__ = ["IntegralIOTracking", "IntegralTerms", "RobustMobileManipulatorController", "RobustTerms"]


class IntegralTerms(NamedTuple):
    """:class:`IntegralIOTracking` as plain terms (:meth:`IntegralIOTracking.integral_terms`)."""

    tracking: TrackingTerms  # the PD law's terms (IOTracking's)
    ki: np.ndarray  # (2,) [1/s³]
    band: np.ndarray | None  # (2,) [m], None: always integrating
    z: np.ndarray  # the tracker's own integral (2,) [m s]: the kernel advances it in place
    owner: IntegralIOTracking  # the tracker (its previous time is carried between the kernel and Python)


class RobustTerms(NamedTuple):
    """:class:`RobustMobileManipulatorController`'s additions as plain terms (the ``robust`` of its
    :meth:`~RobustMobileManipulatorController.kernel_terms`)."""

    integral: IntegralTerms | None  # the base's integral action, None: a plain IOTracking
    observer: MomentumObserver | None  # the arm's observer (its arrays advanced in place by the kernel), None: none
    tau_limit: np.ndarray | None  # (n_base_tau + n_arm,) [N m], None: no saturation


def _plain_array(x: np.ndarray, n: int) -> bool:
    return isinstance(x, np.ndarray) and x.dtype == np.float64 and x.shape == (n,) and x.flags.c_contiguous


class IntegralIOTracking(IOTracking):
    """Tracking of C with the integral law a_cmd = ÿ_ref + kp e + kd ė + ki z, z = ∫e dt (module docstring).

    Args:
        io: the I/O linearization of C (the controller's base model).
        law: the PID law of the two outputs (x_c, y_c), e.g. :func:`~mmpc.control.integral_predictive_law`.
        reference: the reference of C.
        integral_band: |e| [m] (scalar or per output) beyond which that output's integral is frozen; None: always
            on.
    """

    def __init__(
        self,
        io: IOLinearization,
        law: PIDLaw,
        reference: Reference,
        integral_band: float | Sequence[float] | np.ndarray | None = None,
    ) -> None:
        super().__init__(io, PDLaw(law.kp, law.kd, law.ff), reference)
        self.pid = law
        self.integral_band = None if integral_band is None else per_output("integral_band", integral_band, 2)
        if self.integral_band is not None and np.any(self.integral_band <= 0):
            raise ParameterError(f"integral_band = {self.integral_band.tolist()} must be > 0 [m]")
        self.z = np.zeros(2)  # [m s]
        self._t_prev: float | None = None

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        """The integral at zero, then :meth:`IOTracking.reset`."""
        self.z[:] = 0.0
        self._t_prev = None
        super().reset(t0, q, w)

    def command(self, t: float, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """a_cmd [m/s²] of the PD law plus ki z, z advanced by the time since the previous call."""
        a = super().command(t, q, eta)
        e = self.y_ref - self.y
        if self._t_prev is not None and math.isfinite(t) and t > self._t_prev:
            step = (t - self._t_prev) * e
            self.z += step if self.integral_band is None else np.where(np.abs(e) <= self.integral_band, step, 0.0)
        if math.isfinite(t):
            self._t_prev = t
        a += self.pid.ki * self.z
        return a

    def integral_terms(self) -> IntegralTerms | None:
        """The tracker as plain terms for a kernel that runs it with the integral (mmpc.sim.native_base, the robust
        mobile manipulator's: a bare base model): :meth:`IOTracking.tracking_terms`' and ki, the band, the integral
        ``z``; ``None`` when those are not, and in a subclass overriding a method the kernel replaces.
        (:meth:`tracking_terms` is ``None``: a kernel without the integral must not run this class.)"""
        if type(self).command is not IntegralIOTracking.command:
            return None
        tracking = self._kernel_terms(IntegralIOTracking, False)
        ki = np.asarray(getattr(self.pid, "ki", None), dtype=float).reshape(-1)
        if tracking is None or ki.shape != (2,) or not _plain_array(self.z, 2):
            return None
        band = None if self.integral_band is None else np.ascontiguousarray(self.integral_band, dtype=float)
        return IntegralTerms(tracking, np.ascontiguousarray(ki), band, self.z, self)


class RobustMobileManipulatorController(MobileManipulatorController):
    """:class:`~mmpc.control.mobile_manipulator.MobileManipulatorController` (decoupled models) whose arm
    compensates a momentum observer's estimate; pass an :class:`IntegralIOTracking` as ``base`` for the base's
    integral action. The estimate is kept in ``self.disturbance`` [N m].

    Args:
        plant, base, arm_law, plan, q0, arm_robot, mode: as
            :class:`~mmpc.control.mobile_manipulator.MobileManipulatorController` (``arm_robot`` is required).
        arm_observer_gain: K [1/s] per arm joint; None: no observer (the thesis's arm).
        tau_limit: symmetric limit [N m] per actuator (the base's, then the arm joints') or one for all: the torque is
            saturated at it (as the simulator's ``sim.tau_limit``); None: no limit known.
    """

    def __init__(
        self,
        plant: MobileBase,
        base: IOTracking,
        arm_law: PDLaw,
        plan: Plan,
        q0: np.ndarray,
        arm_robot: Robot,
        mode: str = "two_phase",
        arm_observer_gain: float | Sequence[float] | np.ndarray | None = None,
        tau_limit: float | Sequence[float] | np.ndarray | None = None,
    ) -> None:
        if arm_robot is None:
            raise ParameterError("the robust mobile-manipulator controller needs the decoupled arm model (arm_robot)")
        super().__init__(plant, base, arm_law, plan, q0, arm_robot, mode)
        self.observer = None if arm_observer_gain is None else MomentumObserver(arm_robot, arm_observer_gain)
        self.tau_limit = None if tau_limit is None else per_output("tau_limit", tau_limit, self.n_base_tau + self.n_arm)
        if self.tau_limit is not None and np.any(self.tau_limit <= 0):
            raise ParameterError(f"tau_limit = {self.tau_limit.tolist()} must be > 0 [N m]")
        self.disturbance = np.zeros(self.n_arm) if self.observer is None else self.observer.r

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        """The observer at r = 0, then the base-then-arm controller's reset."""
        if self.observer is not None:
            self.observer.reset(t0, q[self.arm_q], w[self.n_drive :])
        super().reset(t0, q, w)

    def __call__(self, t: float, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """tau = [drive torques, arm torques − r] [N m], saturated at ``tau_limit`` (the observer is told the
        saturated torque, so saturation is not mistaken for a disturbance)."""
        if self.observer is None:
            tau = super().__call__(t, q, w)
            return tau if self.tau_limit is None else saturate(tau, self.tau_limit)
        q_arm, v_arm = q[self.arm_q], w[self.n_drive :]
        r = self.observer.update(t, q_arm, v_arm)
        tau = super().__call__(t, q, w)
        nb = self.n_base_tau  # the base's actuators (w's first n_drive entries are its inputs)
        tau[nb:] -= r
        if self.tau_limit is not None:
            tau = saturate(tau, self.tau_limit)
        self.observer.applied(tau[nb:])
        return tau

    def kernel_terms(self) -> MobileManipulatorTerms | None:
        """:meth:`MobileManipulatorController.kernel_terms` with the robust laws (``robust``: a
        :class:`RobustTerms`): the base's :meth:`IntegralIOTracking.integral_terms` (or a plain tracker's terms),
        the observer (a :class:`~mmpc.control.observer.MomentumObserver` of this class's arm model), ``tau_limit``;
        ``None`` otherwise, and in a subclass (of this class or of the observer) overriding a method it replaces."""
        integral = None
        if isinstance(self.base, IntegralIOTracking):
            integral = self.base.integral_terms()
            base = None if integral is None else integral.tracking
        else:
            terms = getattr(self.base, "tracking_terms", None)
            base = terms() if callable(terms) else None
        mm = self._kernel_terms(RobustMobileManipulatorController, base)
        obs = self.observer
        if mm is None or self.coupled:
            return None
        if obs is not None:
            names = ("update", "applied", "reset", "momentum", "_beta_of")
            if any(getattr(type(obs), n) is not getattr(MomentumObserver, n) for n in names):
                return None
            n = self.n_arm
            arrays = (obs.gain, obs.r, obs._integral, obs._beta, obs._tau_prev)
            if obs._model is not mm.arm_model or not all(_plain_array(x, n) for x in arrays):
                return None
        limit = None if self.tau_limit is None else np.ascontiguousarray(self.tau_limit, dtype=float)
        return mm._replace(robust=RobustTerms(integral, obs, limit))
