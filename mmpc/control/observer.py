r"""The generalized-momentum disturbance observer (De Luca & Mattone 2003) and computed torque compensating it.

Sign convention: the plant obeys, in the controller's model, M(q) v̇ + C(q, v) v + g(q) = τ + τ_d, where τ_d
[N m] lumps every model error and external torque. For an arm whose true dynamics differ,
τ_d = RNEA_model(q, v, v̇) − RNEA_plant(q, v, v̇) (at rest: g_model(q) − g_plant(q)). With p = M(q) v and
Ṁ = C + Cᵀ, ṗ = τ + τ_d + Cᵀ(q, v) v − g(q), so the residual

    r = K (p(t) − p(0) − ∫₀ᵗ (τ + Cᵀ v − g + r) ds)

obeys ṙ = K (τ_d − r): a first-order low-pass of the disturbance with bandwidth K [1/s] per joint, without
acceleration measurement and without inverting M. Compensating it, τ = RNEA_model(q, v, a_cmd) − r, gives
M v̇ + C v + g = M a_cmd + C v + g + (τ_d − r), i.e. the double integrator v̇ = a_cmd + M⁻¹(τ_d − r): a constant
disturbance is rejected with no steady error (the loop has integral action through r).

Discrete form (one update per controller call, period T): the integral advances by T (τ_prev + Cᵀ v − g + r_prev)
with the values of the previous call (τ_prev: the torque that call commanded, i.e. the one held over [t − T, t)
when there is no actuation delay); then r_k − r_{k−1} = K (p_k − p_{k−1} − T(τ_prev + Cᵀv − g)) − K T r_{k−1}, so
r follows r_k = (1 − K T) r_{k−1} + K T τ_d for a constant τ_d: stable for K T < 2, monotone for K T < 1.

Bandwidth K against noise: r is a low-pass of bandwidth K of everything p = M(q) v does not explain, so the
velocity's noise passes into r, and from r into the torque, in proportion to K: p enters r through
K s/(s + K), whose gain is K above the bandwidth, so a white velocity noise of standard deviation σ_v [rad/s]
gives r a standard deviation of about K m σ_v (m: the joint's inertia [kg m²]), and a velocity differentiated
from encoders of noise σ_q (σ_v ≈ √2 σ_q / T at the period T) about √2 K m σ_q / T. A large K rejects a
disturbance faster (time constant 1/K) but amplifies sensor noise into the torque and, with an actuation delay d,
loses phase (keep K d ≪ 1). K of about the outer loop's ω0 is the compromise the shipped spec takes (K = 5 /s for
ω0 = 3.5 rad/s: K = 20 /s already breaks the 100 N m limit on 3 of 10 robustness samples, since r then follows the
inertial part of the model error during the move).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from mmpc.control.computed_torque import ComputedTorque, SetpointPD
from mmpc.control.laws import PDLaw, per_output, saturate
from mmpc.errors import ParameterError
from mmpc.plan.trajectory import Reference
from mmpc.robot import Robot

__all__ = ["DisturbanceObserverComputedTorque", "MomentumObserver"]


class MomentumObserver:
    """The generalized-momentum observer r → τ_d with bandwidth ``gain`` K [1/s] per joint (module docstring).

    All dynamics terms come from Pinocchio on ``robot`` (the controller's model): ``pin.crba`` (M, symmetrised),
    ``pin.computeCoriolisMatrix`` (C) and ``pin.computeGeneralizedGravity`` (g).

    Args:
        robot: the model the observer believes (an arm, nq == nv).
        gain: K [1/s] per joint (scalar or vector), > 0.
    """

    def __init__(self, robot: Robot, gain: float | Sequence[float] | np.ndarray) -> None:
        n = robot.nv
        if robot.nq != n:
            raise ParameterError(f"MomentumObserver needs an arm with nq == nv (got nq = {robot.nq}, nv = {n})")
        self.gain = per_output("observer_gain", gain, n)
        if np.any(self.gain <= 0):
            raise ParameterError(f"observer_gain = {self.gain.tolist()} must be > 0 [1/s]")
        self._model = robot.model
        self._data = robot.model.createData()
        self._upper = np.triu(np.ones((n, n), dtype=bool))  # crba fills M's upper triangle only
        self.r = np.zeros(n)  # [N m]
        self._integral = np.zeros(n)  # ∫ (τ + Cᵀv − g + r) ds + p(0) [N m s]
        self._beta = np.zeros(n)  # Cᵀ v − g at the previous update
        self._tau_prev = np.zeros(n)
        self._t_prev: float | None = None

    def momentum(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """p = M(q) v [N m s]."""
        m = pin.crba(self._model, self._data, q)
        return np.where(self._upper, m, m.T) @ v  # the upper triangle mirrored: the same matrix as triu + triu.T

    def _beta_of(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        c = pin.computeCoriolisMatrix(self._model, self._data, q, v)
        g = pin.computeGeneralizedGravity(self._model, self._data, q)
        return c.T @ v - g

    def reset(self, t0: float, q: np.ndarray, v: np.ndarray) -> None:
        """Start at rest knowledge: r = 0, the integral at p(t0)."""
        self.r[:] = 0.0
        self._integral[:] = self.momentum(q, v)
        self._beta[:] = self._beta_of(q, v)
        self._tau_prev[:] = 0.0
        self._t_prev = t0

    def update(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Advance to time t [s] with the measured (q [rad], v [rad/s]); returns r [N m] (the array itself)."""
        if self._t_prev is None:
            self.reset(t, q, v)
            return self.r
        dt = t - self._t_prev
        if dt > 0.0 and math.isfinite(dt):
            self._integral += dt * (self._tau_prev + self._beta + self.r)
            self.r[:] = self.gain * (self.momentum(q, v) - self._integral)
            self._t_prev = t
        self._beta[:] = self._beta_of(q, v)
        return self.r

    def applied(self, tau: np.ndarray) -> None:
        """The torque [N m] commanded at the last update (held until the next one)."""
        self._tau_prev[:] = tau


class DisturbanceObserverComputedTorque(ComputedTorque):
    """Computed torque with the observer's estimate compensated: τ = RNEA(q, v, a_cmd) − r.

    a_cmd is the outer law's (the thesis's predictive law, LQ or given gains) as in
    :class:`~mmpc.control.ComputedTorque`; r is :class:`MomentumObserver`'s on the same model. It has state, so
    it runs in the simulator's general loop (:meth:`fused_terms` is ``None``). The estimate is kept in
    ``self.disturbance`` [N m] after each call.

    Args:
        robot: the controller's model of the arm.
        law: the outer law, one entry per joint.
        reference: joint reference.
        observer_gain: K [1/s] per joint (bandwidth of the estimate; trade-off in the module docstring).
        tau_limit: symmetric torque limit [N m] (scalar or per joint): the returned torque is saturated at it, and
            the observer is told the saturated torque; None: no limit known.
    """

    def __init__(
        self,
        robot: Robot,
        law: PDLaw,
        reference: Reference,
        observer_gain: float | Sequence[float] | np.ndarray,
        tau_limit: float | Sequence[float] | np.ndarray | None = None,
    ) -> None:
        super().__init__(robot, law, reference)
        self.observer = MomentumObserver(robot, observer_gain)
        self.tau_limit = None if tau_limit is None else per_output("tau_limit", tau_limit, robot.nv)
        if self.tau_limit is not None and np.any(self.tau_limit <= 0):
            raise ParameterError(f"tau_limit = {self.tau_limit.tolist()} must be > 0 [N m]")
        self.disturbance = self.observer.r

    def fused_terms(self) -> SetpointPD | None:
        """None: the observer's state needs the general loop."""
        return None

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        """Start a run: the observer at r = 0, then one call at (t0, q, w)."""
        self.observer.reset(t0, q, w)
        self(t0, q, w)

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The torque [N m] at time t [s] for the measured state (q [rad], v [rad/s])."""
        r = self.observer.update(t, q, v)
        tau = ComputedTorque.__call__(self, t, q, v) - r
        if self.tau_limit is not None:
            tau = saturate(tau, self.tau_limit)
        self.observer.applied(tau)
        return tau
