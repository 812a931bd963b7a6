r"""The one-step predictive law with integral action, and computed torque with it (issue #18, docs/beyond.md).

Each feedback-linearized output is a double integrator ë = −w with w = a_cmd − ÿ_ref, augmented with the error
integral z = ∫ e dt. Holding w over the horizon h (as the thesis's eq. 2.33 does) gives the prediction

    e(t+h) = e + h ė − h²/2 w,   ė(t+h) = ė − h w,   z(t+h) = z + h e + h²/2 ė − h³/6 w,

and the cost J = e²(t+h) + ρ ė²(t+h) + σ z²(t+h) (ρ [s²] as eq. 2.34, σ [1/s²]) is a scalar least-squares
problem in w. Its minimiser is w = kp e + kd ė + ki z, i.e. a_cmd = ÿ_ref + kp e + kd ė + ki z, with

    D  = h⁴/4 + ρ h² + σ h⁶/36,
    kp = (h²/2 + σ h⁴/6) / D,   kd = (h³/2 + ρ h + σ h⁵/12) / D,   ki = σ h³/6 / D.

σ = 0 gives back eq. 2.38. The closed loop on z is s³ + kd s² + kp s + ki = 0, Hurwitz for every h > 0, ρ >= 0,
σ > 0 (Routh–Hurwitz: kp, kd, ki > 0 and kd kp − ki ∝ h⁵/4 + ρ h³/2 + σ h⁷/12 + σ² h⁹/108 > 0).

Anti-windup (conditional integration): the integral of an output is frozen while the controller's previous
torque saturated at its limit (``tau_limit``), and, when ``integral_band`` is given, while that output's error
is outside the band. A set-point step needs the band: with the integral running from the start, the loop's
final value z(∞) = 0 forces ∫₀^∞ e dt = 0, i.e. an overshoot whose area equals that of the rise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from mmpc.control.laws import Gain, PDLaw, per_output, saturate
from mmpc.errors import ParameterError
from mmpc.plan.trajectory import Reference
from mmpc.robot import Robot

__all__ = [
    "IntegralComputedTorque",
    "IntegralGains",
    "PIDLaw",
    "integral_gains_from_horizon",
    "integral_predictive_law",
    "is_hurwitz_pid",
]


def _param(name: str, value: float, unit: str, strict: bool) -> float:
    """``value`` as a finite float, > 0 (``strict``) or >= 0, else a one-line ParameterError."""
    x = float(value)
    if not math.isfinite(x) or x < 0.0 or (strict and x == 0.0):
        raise ParameterError(f"{name}={value!r} is invalid: must be finite and {'>' if strict else '>='} 0 {unit}")
    return x


class IntegralGains(NamedTuple):
    """Gains of a_cmd = ÿ_ref + kp e + kd ė + ki ∫e: kp [1/s²], kd [1/s], ki [1/s³]."""

    kp: float
    kd: float
    ki: float


def integral_gains_from_horizon(h: float, rho: float, sigma: float) -> IntegralGains:
    """Gains minimising J = e²(t+h) + ρ ė²(t+h) + σ z²(t+h), z = ∫e, with a_cmd held over h (module docstring).

    :math:`D = h^4/4 + \\rho h^2 + \\sigma h^6/36`, :math:`k_p = (h^2/2 + \\sigma h^4/6)/D`,
    :math:`k_d = (h^3/2 + \\rho h + \\sigma h^5/12)/D`, :math:`k_i = \\sigma h^3/(6D)`; σ = 0 is eq. 2.38.

    Args:
        h: Prediction horizon [s], > 0.
        rho: Velocity weight [s²], >= 0.
        sigma: Integral weight [1/s²], >= 0 (it weighs (∫e)² [rad² s²] against e² [rad²]).

    Returns:
        ``IntegralGains(kp [1/s²], kd [1/s], ki [1/s³])``; the closed loop is stable whenever sigma > 0
        (:func:`is_hurwitz_pid`), and ki = 0 at sigma = 0.

    Raises:
        ParameterError: h <= 0, rho < 0, sigma < 0, or a non-finite value.
    """
    h = _param("h", h, "[s]", True)
    rho = _param("rho", rho, "[s²]", False)
    sigma = _param("sigma", sigma, "[1/s²]", False)
    h2 = h * h
    d = h2 * h2 / 4.0 + rho * h2 + sigma * h2**3 / 36.0
    kp = (h2 / 2.0 + sigma * h2 * h2 / 6.0) / d
    kd = (h2 * h / 2.0 + rho * h + sigma * h2 * h2 * h / 12.0) / d
    return IntegralGains(kp=kp, kd=kd, ki=sigma * h2 * h / 6.0 / d)


def is_hurwitz_pid(kp: float, kd: float, ki: float) -> bool:
    """Routh–Hurwitz for s³ + kd s² + kp s + ki: every coefficient > 0 and kd kp > ki (ki = 0 is not strict)."""
    return kp > 0.0 and kd > 0.0 and ki > 0.0 and kd * kp > ki


@dataclass(frozen=True)
class PIDLaw:
    """a_cmd = ff ÿ_ref + kp e + kd ė + ki z per output, z = ∫e dt; kp [1/s²], kd [1/s], ki [1/s³], ff [-]."""

    kp: np.ndarray
    kd: np.ndarray
    ki: np.ndarray
    ff: np.ndarray

    @classmethod
    def create(cls, kp: Gain, kd: Gain, ki: Gain, n: int, ff: Gain = 1.0) -> PIDLaw:
        """The law for ``n`` outputs; scalars are shared.

        Raises:
            ParameterError: a wrong size, a NaN/inf, kp or kd not > 0 (:meth:`PDLaw.create`'s checks), ki < 0, or
                ki >= kd kp (an unstable loop).
        """
        pd = PDLaw.create(kp, kd, n, ff)
        kp_, kd_, ki_, ff_ = pd.kp, pd.kd, per_output("ki", ki, n), pd.ff
        if np.any(ki_ < 0):
            raise ParameterError(f"ki = {ki_.tolist()} must be >= 0")
        if np.any(ki_ >= kd_ * kp_):
            raise ParameterError(
                f"ki = {ki_.tolist()} must be < kd kp = {(kd_ * kp_).tolist()} "
                "(Routh–Hurwitz for s³ + kd s² + kp s + ki)"
            )
        return cls(kp_, kd_, ki_, ff_)

    @property
    def n(self) -> int:
        """Controlled outputs."""
        return int(self.kp.size)

    def __call__(
        self, e: np.ndarray, e_dot: np.ndarray, z: np.ndarray, a_ref: np.ndarray, out: np.ndarray | None = None
    ) -> np.ndarray:
        """The synthetic control [rad/s²] for error ``e``, its rate ``e_dot`` and its integral ``z`` [rad s]."""
        return np.add(self.kp * e + self.kd * e_dot + self.ki * z, self.ff * a_ref, out=out)


def integral_predictive_law(
    h: float | np.ndarray, rho: float | np.ndarray, sigma: float | np.ndarray, n: int
) -> PIDLaw:
    """:func:`integral_gains_from_horizon` per output, as a :class:`PIDLaw` with exact feed-forward (ff = 1).

    Examples:
        >>> law = integral_predictive_law(0.1961, 0.0312, 0.0, 2)  # sigma = 0: the thesis's eq. 2.38
        >>> law.kp.round(2).tolist(), law.kd.round(2).tolist(), law.ki.tolist()
        ([12.25, 12.25], [6.3, 6.3], [0.0, 0.0])
    """
    h_, rho_, sigma_ = per_output("h", h, n), per_output("rho", rho, n), per_output("sigma", sigma, n)
    g = [integral_gains_from_horizon(float(a), float(b), float(c)) for a, b, c in zip(h_, rho_, sigma_, strict=True)]
    return PIDLaw.create([x.kp for x in g], [x.kd for x in g], [x.ki for x in g], n)


class IntegralComputedTorque:
    """Computed torque τ = RNEA(q, v, a_cmd) with the integral law a_cmd = ÿ_ref + kp e + kd ė + ki ∫e.

    The integral is accumulated with the time between calls (the control period), e at the current call
    (backward Euler), and frozen per joint (conditional integration) while the previous call's torque of that
    joint reached ``tau_limit`` or, with ``integral_band``, while |e| exceeds the band. With ``tau_limit`` the
    returned torque is saturated at it (as the simulator's ``sim.tau_limit`` does).

    Args:
        robot: the controller's model of the arm (nq == nv).
        law: the outer law, one entry per joint.
        reference: joint reference q_ref(t) with velocity and acceleration.
        tau_limit: symmetric torque limit [N m], scalar or per joint; None: no saturation known.
        integral_band: error [rad] (scalar or per joint) beyond which the integral is frozen; None: always on.
    """

    def __init__(
        self,
        robot: Robot,
        law: PIDLaw,
        reference: Reference,
        tau_limit: float | Sequence[float] | np.ndarray | None = None,
        integral_band: float | Sequence[float] | np.ndarray | None = None,
    ) -> None:
        n = robot.nv
        if robot.nq != n:
            raise ParameterError(f"IntegralComputedTorque needs an arm with nq == nv (got nq = {robot.nq}, nv = {n})")
        if law.n != n:
            raise ParameterError(f"the outer law has {law.n} outputs, the robot has nv = {n} joints")
        self.tau_limit = None if tau_limit is None else per_output("tau_limit", tau_limit, n)
        if self.tau_limit is not None and np.any(self.tau_limit <= 0):
            raise ParameterError(f"tau_limit = {self.tau_limit.tolist()} must be > 0 [N m]")
        self.integral_band = None if integral_band is None else per_output("integral_band", integral_band, n)
        if self.integral_band is not None and np.any(self.integral_band <= 0):
            raise ParameterError(f"integral_band = {self.integral_band.tolist()} must be > 0 [rad]")
        self.robot, self.law, self.reference = robot, law, reference
        self._model, self._data = robot.model, robot.data
        self.z = np.zeros(n)  # [rad s]
        self.a_cmd = np.zeros(n)
        self.y = np.zeros(n)
        self.y_ref = np.zeros(n)
        self.v_ref = np.zeros(n)
        self._saturated = np.zeros(n, dtype=bool)
        self._t_prev: float | None = None

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        """Start a run: the integral at zero, no saturation seen."""
        self.z[:] = 0.0
        self._saturated[:] = False
        self._t_prev = None

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The torque [N m] at time t [s] for the measured state (q [rad], v [rad/s])."""
        ref = self.reference.sample(t)
        e = ref.pos - q
        if self._t_prev is not None and math.isfinite(t):
            active = ~self._saturated
            if self.integral_band is not None:
                active &= np.abs(e) <= self.integral_band
            self.z += np.where(active, (t - self._t_prev) * e, 0.0)
        self._t_prev = t
        self.law(e, ref.vel - v, self.z, ref.acc, out=self.a_cmd)
        self.y[:] = q
        self.y_ref[:] = ref.pos
        self.v_ref[:] = ref.vel
        tau = pin.rnea(self._model, self._data, q, v, self.a_cmd)
        if self.tau_limit is None:
            return tau
        self._saturated = np.abs(tau) >= self.tau_limit
        return saturate(tau, self.tau_limit)
