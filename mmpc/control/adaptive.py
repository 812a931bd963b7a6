r"""Adaptive computed torque (Slotine & Li 1987) on Pinocchio's joint-torque regressor (issue #18, docs/beyond.md).

The rigid-body dynamics are linear in the inertial parameters: τ = Y(q, v, a) π with π the 10 dynamic parameters
of every body, π_b = (m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz) (Pinocchio's
``Inertia.toDynamicParameters``: the rotational inertia about the body frame's origin) and
Y = ``pin.computeJointTorqueRegressor`` (nv × 10 (njoints − 1)).

**The law.** With e = q_ref − q, ė = v_ref − v, the sliding variable s = ė + Λ e, the reference velocity
v_r = v_ref + Λ e and acceleration a_r = a_ref + Λ ė,

    τ = Y_SL(q, v, v_r, a_r) π̂ + K_D(q) s,        π̂̇_A = Γ Y_SL,Aᵀ s   (then projected, below),

where Y_SL π = M(q) a_r + C(q, v) v_r + g(q) with C the Christoffel-consistent Coriolis matrix (Ṁ − 2C skew,
``pin.computeCoriolisMatrix``), A the adapted bodies (default: the one carrying the end effector, where the
payload sits; the others keep the model's values) and K_D(q) = K^½ M₀(q) K^½ (M₀: the model's mass matrix,
K = diag(k_s)): with an exact model the loop is then M(ṡ + K s) + C s = 0, i.e. near the reference
ë + (Λ + k_s) ė + Λ k_s e = 0 per joint (kp = Λ k_s, kd = Λ + k_s, so ζ >= 1; Λ = k_s = ω0 is the critically
damped loop at ω0).

Y_SL from three regressor calls: C(q, v) w is bilinear and symmetric in (v, w) (Christoffel symbols of the first
kind are symmetric), so with b(x) = C(q, x) x, C(q, v) w = ¼ [b(v + w) − b(v − w)] (polarisation), and

    Y_SL = Y(q, 0, a_r) + ¼ [Y(q, v + v_r, 0) − Y(q, v − v_r, 0)]      (the g(q) columns cancel in the difference).

**Lyapunov.** V = ½ sᵀ M(q) s + ½ π̃_Aᵀ Γ⁻¹ π̃_A (π̃ = π − π̂): with the plant's parameters π, the closed loop is
M ṡ + C s + K_D s = Y_SL,A π̃_A, and V̇ = sᵀ(Y_SL,A π̃_A − K_D s) − π̃_Aᵀ Γ⁻¹ π̂̇_A = −sᵀ K_D s <= 0 (Ṁ − 2C skew).
So s → 0 (tracking), and π̂ → π along every direction the reference excites (persistent excitation).

**Physical consistency by projection.** π_b is physically consistent (some density realises it) iff its
pseudo-inertia J = [[Σ, h], [hᵀ, m]] is positive semi-definite (Wensing, Kim & Slotine 2017), with h = m c and
Σ = ½ tr(Ī) 1 − Ī the second moment of the mass distribution (Ī: the rotational inertia about the origin). The
set is convex and contains the plant's parameters. The adaptation gain is Γ = γ W⁻¹ with W the metric
‖J_ℓ(π)‖²_F of the length-normalised J_ℓ = S J S, S = diag(1/ℓ, 1/ℓ, 1/ℓ, 1) (ℓ [m]: the body's size): in that
metric the projection onto {J ⪰ 0} is the eigenvalue clipping of J_ℓ (the Frobenius projection onto the PSD
cone), which never increases π̃ᵀ Γ⁻¹ π̃, so the Lyapunov argument survives the projection.

Discrete form: one Euler step of π̂ per controller call with the call's period, then the projection; the step is
skipped while the torque saturates at ``tau_limit`` (anti-windup). The estimates are recorded every call
(:attr:`AdaptiveComputedTorque.estimates`, with :attr:`estimate_times`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from mmpc.control.laws import per_output, saturate
from mmpc.errors import ParameterError
from mmpc.plan.trajectory import Reference
from mmpc.robot import Robot

__all__ = [
    "AdaptiveComputedTorque",
    "ConsistencyProjection",
    "body_parameters",
    "end_effector_body",
    "parameters_from_pseudo_inertia",
    "pseudo_inertia",
    "slotine_li_regressor",
]

#: the 10 dynamic parameters of a body, in Pinocchio's order
PARAMETER_NAMES = ("m", "mc_x", "mc_y", "mc_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz", "I_zz")


def end_effector_body(robot: Robot) -> int:
    """The joint whose body carries the end-effector frame (where a payload sits): the last joint of a serial
    arm, Panda's joint 7 (not a finger)."""
    return int(robot.model.frames[robot.frame_id(None)].parentJoint)


def body_parameters(model: pin.Model, joint: int) -> np.ndarray:
    """The 10 dynamic parameters of the body of joint ``joint`` (``Inertia.toDynamicParameters``)."""
    return np.asarray(model.inertias[joint].toDynamicParameters(), dtype=float).copy()


def _inertia_matrix(p: np.ndarray) -> np.ndarray:
    xx, xy, yy, xz, yz, zz = p[4:10]
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def pseudo_inertia(p: np.ndarray) -> np.ndarray:
    """J = [[Σ, h], [hᵀ, m]] (4 × 4) of the dynamic parameters ``p``: Σ = ½ tr(Ī) 1 − Ī, h = m c."""
    p = np.asarray(p, dtype=float)
    inertia = _inertia_matrix(p)
    j = np.empty((4, 4))
    j[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    j[:3, 3] = j[3, :3] = p[1:4]
    j[3, 3] = p[0]
    return j


def parameters_from_pseudo_inertia(j: np.ndarray) -> np.ndarray:
    """The inverse of :func:`pseudo_inertia`: Ī = tr(Σ) 1 − Σ."""
    j = 0.5 * (np.asarray(j, dtype=float) + np.asarray(j, dtype=float).T)
    sigma = j[:3, :3]
    inertia = np.trace(sigma) * np.eye(3) - sigma
    return np.array(
        [j[3, 3], *j[:3, 3], inertia[0, 0], inertia[0, 1], inertia[1, 1], inertia[0, 2], inertia[1, 2], inertia[2, 2]]
    )


class ConsistencyProjection:
    """Projection of one body's parameters onto the physically consistent set {J(π) ⪰ 0} in the metric
    W = ∂(vec J_ℓ)/∂πᵀ ∂(vec J_ℓ)/∂π of the length-normalised pseudo-inertia J_ℓ = S J S (module docstring).

    Args:
        length: the body's size ℓ [m] (> 0): it weighs first moments [kg m] by 1/ℓ and second moments [kg m²]
            by 1/ℓ² against the mass [kg].
    """

    def __init__(self, length: float) -> None:
        if not (math.isfinite(length) and length > 0):
            raise ParameterError(f"length = {length!r} [m] must be finite and > 0")
        self.length = float(length)
        self._s = np.diag([1.0 / length] * 3 + [1.0])
        basis = np.eye(10)
        a = np.stack([(self._s @ pseudo_inertia(b) @ self._s).reshape(-1) for b in basis], axis=1)  # 16 × 10
        self.metric = a.T @ a  # W (10 × 10), symmetric positive definite: J is a bijection onto Sym(4)
        self.metric_inverse = np.linalg.inv(self.metric)

    def normalised(self, p: np.ndarray) -> np.ndarray:
        """J_ℓ(p) = S J(p) S."""
        return self._s @ pseudo_inertia(p) @ self._s

    def __call__(self, p: np.ndarray) -> np.ndarray:
        """The closest consistent parameters to ``p`` in the metric W (``p`` itself when it is consistent)."""
        jl = self.normalised(p)
        w, u = np.linalg.eigh(jl)
        if w.min() >= 0.0:
            return np.asarray(p, dtype=float).copy()
        s_inv = np.diag([self.length] * 3 + [1.0])
        return parameters_from_pseudo_inertia(s_inv @ ((u * np.maximum(w, 0.0)) @ u.T) @ s_inv)


def slotine_li_regressor(
    model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, v_r: np.ndarray, a_r: np.ndarray
) -> np.ndarray:
    """Y with Y π = M(q) a_r + C(q, v) v_r + g(q) (C Christoffel-consistent), from three calls of
    ``pin.computeJointTorqueRegressor`` (module docstring: polarisation of C(q, x) x)."""
    zero = np.zeros(model.nv)
    y = pin.computeJointTorqueRegressor(model, data, q, zero, a_r).copy()
    y += 0.25 * pin.computeJointTorqueRegressor(model, data, q, v + v_r, zero)
    y -= 0.25 * pin.computeJointTorqueRegressor(model, data, q, v - v_r, zero)
    return y


class AdaptiveComputedTorque:
    """Slotine–Li adaptive computed torque with the chosen bodies' inertial parameters adapted online
    (module docstring: the law, its Lyapunov function and the consistency projection).

    Args:
        robot: the controller's model of the arm (nq == nv): its values are the initial estimates, and the
            fixed values of the bodies not adapted.
        reference: joint reference q_ref(t) with velocity and acceleration.
        lam: Λ [1/s] per joint (scalar or vector), > 0.
        k_s: K [1/s] per joint, > 0: K_D(q) = K^½ M₀(q) K^½.
        gamma: adaptation rate γ [1/s per unit of W-normalised parameter], Γ = γ W⁻¹, >= 0 (0: no adaptation).
        bodies: joint indices (1 .. njoints − 1) whose bodies are adapted; default: :func:`end_effector_body`.
        length: ℓ [m] of the projection's metric (default 0.1 m: a tool-sized body).
        tau_limit: symmetric torque limit [N m] (scalar or per joint): the torque is saturated at it and the
            adaptation paused while it saturates; None: no limit known.
        project: keep the estimates physically consistent (the projection); False: the plain gradient law
            (for checking the Lyapunov identity V(T) − V(0) = −∫ sᵀ K_D s dt, which the projection makes an
            inequality).
    """

    def __init__(
        self,
        robot: Robot,
        reference: Reference,
        lam: float | Sequence[float] | np.ndarray,
        k_s: float | Sequence[float] | np.ndarray,
        gamma: float,
        bodies: Sequence[int] | None = None,
        length: float = 0.1,
        tau_limit: float | Sequence[float] | np.ndarray | None = None,
        project: bool = True,
    ) -> None:
        n = robot.nv
        if robot.nq != n:
            raise ParameterError(f"AdaptiveComputedTorque needs an arm with nq == nv (got nq = {robot.nq}, nv = {n})")
        self.lam = per_output("lambda", lam, n)
        self.k_s = per_output("k_s", k_s, n)
        if np.any(self.lam <= 0) or np.any(self.k_s <= 0):
            raise ParameterError(f"lambda = {self.lam.tolist()} and k_s = {self.k_s.tolist()} must be > 0 [1/s]")
        if not (math.isfinite(gamma) and gamma >= 0):
            raise ParameterError(f"gamma = {gamma!r} must be finite and >= 0")
        self.gamma = float(gamma)
        nb = robot.model.njoints - 1
        chosen = [end_effector_body(robot)] if bodies is None else [int(b) for b in bodies]
        if not chosen or len(set(chosen)) != len(chosen) or any(not 1 <= b <= nb for b in chosen):
            raise ParameterError(f"bodies = {list(chosen)} must be distinct joint indices in 1 .. {nb}")
        self.bodies = tuple(chosen)
        self.tau_limit = None if tau_limit is None else per_output("tau_limit", tau_limit, n)
        if self.tau_limit is not None and np.any(self.tau_limit <= 0):
            raise ParameterError(f"tau_limit = {self.tau_limit.tolist()} must be > 0 [N m]")
        self.projection = ConsistencyProjection(length)
        self.project = bool(project)
        self.robot, self.reference = robot, reference
        self._model, self._data = robot.model, robot.model.createData()
        self._nominal = np.concatenate([body_parameters(robot.model, j) for j in range(1, nb + 1)])
        self._cols = np.concatenate([np.arange(10 * (b - 1), 10 * b) for b in self.bodies])
        self._sqrt_k = np.sqrt(self.k_s)
        self.params = self._nominal.copy()  # every body's current estimate (only self.bodies change)
        self.initial = self._nominal[self._cols].copy()
        self.a_cmd = np.zeros(n)
        self.y = np.zeros(n)
        self.y_ref = np.zeros(n)
        self.v_ref = np.zeros(n)
        self.s = np.zeros(n)
        self._times: list[float] = []
        self._estimates: list[np.ndarray] = []
        self._t_prev: float | None = None
        self._saturated = False

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        """Start a run from the model's values (the history cleared), then one call at (t0, q, w)."""
        self.params[:] = self._nominal
        self._times.clear()
        self._estimates.clear()
        self._t_prev = None
        self._saturated = False
        self(t0, q, w)

    @property
    def estimate(self) -> np.ndarray:
        """The adapted bodies' current parameters, 10 per body in :data:`PARAMETER_NAMES`'s order."""
        return self.params[self._cols].copy()

    @property
    def mass_estimate(self) -> np.ndarray:
        """The adapted bodies' current masses [kg]."""
        return self.params[self._cols][0::10].copy()

    @property
    def estimate_times(self) -> np.ndarray:
        """The times [s] of the recorded estimates."""
        return np.asarray(self._times)

    @property
    def estimates(self) -> np.ndarray:
        """The adapted bodies' parameters at each call (rows: :attr:`estimate_times`)."""
        return np.asarray(self._estimates).reshape(len(self._estimates), self._cols.size)

    def adaptation_summary(self) -> dict[str, object]:
        """What ``mmpc run`` reports: per adapted body its joint, the initial and final mass [kg] and parameters."""
        names = [str(self._model.names[b]) for b in self.bodies]
        est, init = self.estimate, self.initial
        return {
            "bodies": names,
            "mass_initial": init[0::10].tolist(),
            "mass_final": est[0::10].tolist(),
            "parameters_final": [est[10 * i : 10 * i + 10].tolist() for i in range(len(names))],
        }

    def damping(self, q: np.ndarray) -> np.ndarray:
        """K_D(q) = K^½ M₀(q) K^½ [N m s/rad] (M₀: the model's mass matrix, symmetrised)."""
        m = pin.crba(self._model, self._data, q)
        m = np.triu(m) + np.triu(m, 1).T
        return self._sqrt_k[:, None] * m * self._sqrt_k[None, :]

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The torque [N m] at time t [s] for the measured state (q [rad], v [rad/s])."""
        ref = self.reference.sample(t)
        e, e_dot = ref.pos - q, ref.vel - v
        s = e_dot + self.lam * e
        v_r = ref.vel + self.lam * e
        a_r = ref.acc + self.lam * e_dot
        y = slotine_li_regressor(self._model, self._data, q, v, v_r, a_r)
        if self._t_prev is not None and math.isfinite(t) and t > self._t_prev and not self._saturated:
            ya = y[:, self._cols]
            step = (t - self._t_prev) * self.gamma * (ya.T @ s)
            for i in range(len(self.bodies)):
                sl = slice(10 * i, 10 * i + 10)
                cols = self._cols[sl]
                p = self.params[cols] + self.projection.metric_inverse @ step[sl]
                self.params[cols] = self.projection(p) if self.project else p
        if math.isfinite(t):
            self._t_prev = t
        kd = self.damping(q)
        tau = y @ self.params + kd @ s
        self.s[:] = s
        self.a_cmd[:] = a_r + self.k_s * s
        self.y[:] = q
        self.y_ref[:] = ref.pos
        self.v_ref[:] = ref.vel
        if self._times and self._times[-1] == t:  # a repeated call (reset, then the first step): one entry
            self._estimates[-1] = self.params[self._cols].copy()
        else:
            self._times.append(float(t))
            self._estimates.append(self.params[self._cols].copy())
        if self.tau_limit is None:
            return tau
        self._saturated = bool(np.any(np.abs(tau) >= self.tau_limit))
        return saturate(tau, self.tau_limit)
