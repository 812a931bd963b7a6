r"""Wheel-torque-constrained predictive control of a holonomic base's full planar pose (x_c, y_c, theta).

The omni base's counterpart of :class:`mmpc.control.base_constrained.BaseConstrainedMPC`. The pose
linearization of :class:`~mmpc.control.pose_tracking.PoseTracking` makes x_c, y_c and the heading theta three
decoupled double integrators, (ẍ_c, ÿ_c, θ̈) = a; on them this runs the condensed, move-blocked MPC of
:mod:`mmpc.control.condensing` (the prediction, cost and weights of the arm's and the differential drive's
constrained MPCs), with the four wheel torques as the constraints. The torques are affine in a:

.. math::

    τ = A(q)\, a + b(q, η), \qquad A e_i = τ(e_i) - b, \quad b = τ(a = 0)

(four RNEA calls: :meth:`PoseTracking.pose_torques`), held over the horizon, so each block adds the rows
−τ_max ≤ A_w a_b + b_w ≤ τ_max (the wheel rows of A and b). Optional wheel-speed limits at the block ends hold
the map from the predicted (ẋ_c, ẏ_c, θ̇) to the wheel rates, φ̇ = W [Rot(θ)ᵀ (ẏ_c − θ̇ J Rot(θ) p); θ̇] (W the
base's wheel matrix, p = C − O), at the current heading; an infeasible speed row falls back to the torque QP.
The wheel torques are the least-norm distribution of the planar drive force f (τ_w = B̄_w⁺ f, f affine in a with an
invertible map), so a with f = 0 gives τ_w = 0: the torque QP is always feasible, as the differential drive's. Only
a₀ is applied; the clip after it is a safety net (``tau_unclipped``, ``stats.tau_excess``). Without a binding limit
the law is the discrete LQ law of the given gains at Δ on each of the three outputs.

The other joints (an arm) are held by PoseTracking's PD; their acceleration is fixed in the map.
"""

from __future__ import annotations

import math

import numpy as np

from mmpc.control.block_rows import fill_torque_rows, rate_rows
from mmpc.control.condensing import condense, gradient, mpc_horizon, mpc_weights
from mmpc.control.laws import PDLaw
from mmpc.control.pose_tracking import PoseTracking
from mmpc.control.qp import QPSolution, make_solver
from mmpc.control.staged_qp import EPS_ABS, Stats
from mmpc.errors import ParameterError
from mmpc.plan.trajectory import Sample

__all__ = ["PoseConstrainedMPC"]


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _three(name: str, value: float | np.ndarray) -> np.ndarray:
    """(x_c, y_c, theta) gains from a scalar, a pair (the heading takes x_c's) or a triple."""
    arr = np.atleast_1d(np.asarray(value, dtype=float)).reshape(-1)
    if arr.size == 1:
        arr = np.full(3, arr[0])
    elif arr.size == 2:
        arr = np.array([arr[0], arr[1], arr[0]])
    if arr.size != 3 or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ParameterError(f"{name} = {np.asarray(value).tolist()} must be 1, 2 or 3 finite values > 0")
    return arr


class PoseConstrainedMPC:
    """Pose linearization + a wheel-torque-constrained N-step MPC on (x_c, y_c, theta) (module docstring).

    A :class:`~mmpc.control.protocol.Controller` for a plant base with three drive inputs (w = η); after each
    call it keeps ``y``, ``y_ref`` [m], ``v_ref`` [m/s], ``a_cmd`` [m/s²] of C (like IOTracking), ``theta``,
    ``theta_ref`` [rad] and ``tau_unclipped`` [N m].

    Args:
        pose: the pose tracker (its linearization about C, its reference of C and its heading reference; its
            base must have four wheel torques first, as :class:`mmpc.base.OmniBase`).
        kp, kd: gains of x_c, y_c and the heading (scalar, pair or triple) the unconstrained law reproduces.
        horizon_steps: N, > 0.
        step_period: Δ [s], > 0.
        tau_max: wheel torque limits [N m], scalar or one per wheel.
        blocks: input block sizes summing to N (default :func:`~mmpc.control.condensing.default_blocks`).
        solver: one of :data:`mmpc.control.qp.SOLVERS` (``"proxsuite"``, ``"osqp"``, ``"daqp"``).
        wheel_speed_max: wheel-speed limits [rad/s], scalar or one per wheel; None: not constrained (the base must
            then offer ``geometry.wheel_matrix()``, as :class:`mmpc.base.OmniBase` does).
        warm_start: start the solver from the previous plan shifted by one step.

    Raises:
        ParameterError: bad N, Δ, gains, limits, blocks or solver.
    """

    def __init__(
        self,
        pose: PoseTracking,
        kp: float | np.ndarray,
        kd: float | np.ndarray,
        horizon_steps: int,
        step_period: float,
        tau_max: float | np.ndarray,
        blocks: tuple[int, ...] | list[int] | None = None,
        solver: str = "proxsuite",
        warm_start: bool = True,
        wheel_speed_max: float | np.ndarray | None = None,
    ) -> None:
        N, dt, sizes = mpc_horizon(horizon_steps, step_period, blocks, solver)
        base = pose.io.base
        self.n_wheels = nw = base.nu - (base.n_eta - base.n_drive)
        lim = np.atleast_1d(np.asarray(tau_max, dtype=float)).reshape(-1)
        lim = np.full(nw, lim[0]) if lim.size == 1 else lim
        if lim.size != nw or not np.all(np.isfinite(lim)) or np.any(lim <= 0):
            raise ParameterError(f"tau_max = {np.asarray(tau_max).tolist()} must be 1 or {nw} finite values > 0 [N m]")
        self.tau_max = lim
        self.wheel_speed_max = None
        if wheel_speed_max is not None:
            sp = np.atleast_1d(np.asarray(wheel_speed_max, dtype=float)).reshape(-1)
            sp = np.full(nw, sp[0]) if sp.size == 1 else sp
            if sp.size != nw or not np.all(np.isfinite(sp)) or np.any(sp <= 0):
                raise ParameterError(
                    f"wheel_speed_max = {np.asarray(wheel_speed_max).tolist()} must be 1 or {nw} finite values > 0"
                )
            self.wheel_speed_max = sp
            self._W = np.asarray(base.geometry.wheel_matrix(), dtype=float)
        law = PDLaw.create(_three("kp", kp), _three("kd", kd), 3)
        self.pose, self.io, self.reference = pose, pose.io, pose.reference
        self.N, self.dt, self.blocks, self.warm_start = N, dt, sizes, bool(warm_start)
        self._c = c = condense(mpc_weights(law.kp, law.kd, self.dt), N, self.dt, sizes)
        nb = len(sizes)
        self._nb = nb
        self._C = np.zeros((nb * nw, nb * 3))
        self._C4 = self._C.reshape(nb, nw, nb, 3)  # view: block-diagonal A_w
        self._lo, self._hi = np.zeros(nb * nw), np.zeros(nb * nw)
        self._qp = make_solver(solver, c.H, np.kron(np.eye(nb), np.ones((nw, 3))) > 0, eps_abs=EPS_ABS, shortcut=False)
        self._qp_full = None
        if self.wheel_speed_max is not None:
            self._Pv_end = c.Pv[c.ends - 1]  # (nb, nb) velocity at block ends per unit block input [s]
            pattern = np.vstack([np.kron(np.eye(nb), np.ones((nw, 3))), np.kron(self._Pv_end != 0, np.ones((nw, 3)))])
            self._qp_full = make_solver(solver, c.H, pattern > 0, eps_abs=EPS_ABS, shortcut=False)
        self._times = self.dt * np.arange(N + 1)
        self._E = np.empty((2 * N, 3))
        self._block_of = np.searchsorted(c.ends, np.arange(N), side="right")
        self._shift = np.minimum(c.ends - np.asarray(sizes) + 1, N - 1)
        self._prev: np.ndarray | None = None
        self.y, self.y_ref, self.v_ref, self.a_cmd = (np.zeros(2) for _ in range(4))
        self.theta = self.theta_ref = 0.0
        self.tau_unclipped = np.zeros(base.nu)
        self.last: QPSolution | None = None
        self.stats = Stats()

    @property
    def gains(self) -> tuple[np.ndarray, np.ndarray]:
        """(kp, kd) of the unconstrained law on (x_c, y_c, theta) at this N, Δ and blocking [1/s², 1/s]."""
        return self._c.kp.copy(), self._c.kd.copy()

    def _samples(self, t: float) -> Sample:
        ts = t + self._times
        ref = self.reference.sample_many(ts)
        h = np.array([self.pose.heading_sample(float(s)) for s in ts])
        return Sample(
            np.column_stack([ref.pos, h[:, 0]]),
            np.column_stack([ref.vel, h[:, 1]]),
            np.column_stack([ref.acc, h[:, 2]]),
        )

    def _speed_rows(self, q: np.ndarray, eta: np.ndarray, yd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Wheel-speed rows (normalised) at the block ends: phidot = Ω (ẏ_c, θ̇), Ω at the current heading."""
        assert self.wheel_speed_max is not None
        th = self.io.base.heading(q)
        c, s = math.cos(th), math.sin(th)
        rot_t = np.array([[c, s], [-s, c]])
        rx, ry = self._c_from_o(th)
        # body velocity of O: Rotᵀ (ẏ_c − θ̇ J (C − O)_world), r = θ̇
        omega = np.zeros((3, 3))
        omega[:2, :2] = rot_t
        omega[:2, 2] = rot_t @ np.array([ry, -rx])
        omega[2, 2] = 1.0
        big = self._W @ omega  # (nw, 3): wheel rates per unit (ẋ_c, ẏ_c, θ̇)
        return rate_rows(self._Pv_end, big, big @ yd, self.wheel_speed_max)

    def _c_from_o(self, th: float) -> tuple[float, float]:
        """C − O in the world at heading ``th`` [m]."""
        c, s = math.cos(th), math.sin(th)
        xr, yr = self.io.base.reference_point
        px, py = xr + self.io.x_ca, yr + self.io.y_ca
        return c * px - s * py, s * px + c * py

    def solver_summary(self) -> dict[str, object]:
        """The run's QP counters (:meth:`mmpc.control.staged_qp.Stats.summary`), for the run's report."""
        return self.stats.summary()

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        """Forget the previous plan and the statistics; the pose tracker remembers the posture to hold."""
        self._prev = None
        self.stats = Stats()
        self.pose.reset(t0, q, w)
        self(t0, q, w)

    def __call__(self, t: float, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """τ = [four wheel torques, other joints] [N m] at time t [s] for the state (q, w = η)."""
        eta = w
        io, pose, base = self.io, self.pose, self.io.base
        ref = self._samples(t)
        th = base.heading(q)
        thd = float(base.planar_jacobian(q)[2] @ eta)
        th_ref0 = float(ref.pos[0, 2])
        y = np.array([*io.output(q), th_ref0 - float(_wrap(np.array(th_ref0 - th)))])  # heading error wrapped
        yd = np.array([*io.output_velocity(q, eta), thd])
        g = gradient(self._c, y, yd, ref, self._E)
        joint_acc = pose.hold_acceleration(q, eta) if pose.n_other else None
        b = pose.pose_torques(q, eta, np.zeros(3), joint_acc)
        A = np.empty((b.size, 3))
        for i, e in enumerate(np.eye(3)):
            A[:, i] = pose.pose_torques(q, eta, e, joint_acc) - b
        nw = self.n_wheels
        fill_torque_rows(self._C4, self._lo, self._hi, A[:nw], b[:nw], self.tau_max)
        speed = None if self.wheel_speed_max is None else self._speed_rows(q, eta, yd)
        C, lo, hi = self._C, self._lo, self._hi
        if speed is not None:
            C, lo, hi = np.vstack([C, speed[0]]), np.concatenate([lo, speed[1]]), np.concatenate([hi, speed[2]])
        x = self._qp.unconstrained(g)
        cx = C @ x
        x0 = None
        if self.warm_start and self._prev is not None:
            x0 = self._prev.reshape(self._nb, 3)[self._block_of][self._shift].ravel()
        if np.all(cx >= lo - EPS_ABS) and np.all(cx <= hi + EPS_ABS):
            self.stats.unconstrained += 1
            sol = QPSolution(x, np.zeros(0), 0, "unconstrained", 0.0)
        else:
            sol = self._qp.solve(g, self._C, self._lo, self._hi, x0, None)
            self.stats.iterations += sol.iterations
            if not sol.ok:
                self.stats.fallbacks += 1
            ct = C @ sol.x
            if speed is None or (np.all(ct >= lo - EPS_ABS) and np.all(ct <= hi + EPS_ABS)):
                self.stats.torque_qp += 1
            else:
                assert self._qp_full is not None
                full = self._qp_full.solve(g, C, lo, hi, x0, None)
                self.stats.iterations += full.iterations
                self.stats.full_qp += 1
                if full.ok:
                    sol = full
                else:  # infeasible speed rows: the torque QP's plan
                    self.stats.fallbacks += 1
        self.stats.steps += 1
        self.last, self._prev = sol, sol.x
        a0 = sol.x[:3]
        tau = A @ a0 + b
        self.tau_unclipped[:] = tau
        self.stats.tau_excess = max(self.stats.tau_excess, float(np.max(np.abs(tau[:nw]) - self.tau_max)))
        self.a_cmd[:] = a0[:2]
        self.y[:], self.y_ref[:], self.v_ref[:] = y[:2], ref.pos[0, :2], ref.vel[0, :2]
        self.theta, self.theta_ref = th, th_ref0
        tau[:nw] = np.clip(tau[:nw], -self.tau_max, self.tau_max)  # safety net only
        return tau
