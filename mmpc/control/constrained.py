r"""Constrained predictive control: an N-step discrete-time MPC on the feedback-linearized arm, one QP per step.

The thesis's future work (conclusion): "a predictive control approach in a discrete domain". After computed
torque every joint is a double integrator :math:`\ddot q_j = a_j` (eq. 2.28–2.29). Over N steps of length Δ,
with :math:`a` held on each step (exact zero-order-hold discretisation of the double integrator),

.. math::

    q_k = q_0 + kΔ\,\dot q_0 + Δ^2 \sum_{i<k} (k - i - \tfrac12)\, a_i, \qquad
    \dot q_k = \dot q_0 + Δ \sum_{i<k} a_i .

**Cost** per joint, on the tracking errors :math:`e_k = q_{ref}(t + kΔ) - q_k`, :math:`\dot e_k`, and on
:math:`a_k - \ddot q_{ref}(t + kΔ)` (so a reference acceleration is fed forward exactly):

.. math::

    J = \sum_{k=1}^{N-1} \big(w_e e_k^2 + w_v \dot e_k^2\big) Δ + [e_N, \dot e_N]\, P\, [e_N, \dot e_N]^T
        + \sum_{k=0}^{N-1} \big(a_k - \ddot q_{ref,k}\big)^2 Δ .

The weights are the thesis's gains made optimal: (kp, kd) of eq. 2.38 (from h, ρ; or ω0, ζ by eq. 2.41–2.44)
are the LQ gains of :math:`w_e = k_p^2`, :math:`w_v = k_d^2 - 2k_p` with input weight 1 (eq. 2.53 inverted:
:func:`mmpc.control.gains.lq_gains`), and P solves the discrete Riccati equation of those weights. When no
constraint binds, the MPC is therefore the infinite-horizon discrete LQ law, i.e. the thesis's law up to
O(Δ), for any N. ``kd² ≥ 2 kp`` (ζ ≥ 1/√2, the velocity cost's domain) is Kalman's condition for a PD law to
be LQ-optimal; lower damping (effort-cost gains) keeps ω0 with :math:`w_v = 0`, i.e. ζ = 1/√2.

**Constraints**, with M = M(q) and n = C(q, q̇) q̇ + g(q) evaluated at the current state and held over the
horizon (exact at k = 0, a linearisation beyond):

.. math::

    τ_{min} \le M a_k + n \le τ_{max}, \qquad |\dot q_k| \le v_{max}, \qquad q_{min} \le q_k \le q_{max}.

**Condensed QP** (:mod:`mmpc.control.qp`): the decision variables are the inputs only, with move blocking
(Cagienard et al. 2007): a is constant on blocks of 1, 1, 2, 4, 8, … steps, so the 6-DOF, N = 20 QP has 36
variables instead of 120. The held torque M a + n is constant on a block, so one torque row per block is exact;
speed (monotone on a block) and position are checked at the block ends. The Hessian is constant; only the
torque rows change (M). Each step takes the first of: the unconstrained minimiser, if it meets every row; the
torque-only QP, if its solution meets the state rows; the full QP (all exact). Solvers are warm-started with
the previous plan shifted by one step. An infeasible full QP (a speed already beyond its limit, a joint limit
no longer avoidable) falls back to the torque-only solution, always feasible as M is invertible.

Only a₀* is applied: τ = rnea(q, q̇, a₀*) = M a₀* + n, within the limits up to the solver's tolerance, which a
1e-4 N m back-off of the bounds absorbs. The clip that follows is a safety net only
(:attr:`ConstrainedMPC.tau_unclipped`, ``stats.tau_excess``: the value before it).

**The kernel's step** (``native=True``, the default, when the native kernel is loaded and copies the model:
mmpc/native/cmpc_step.hpp): the numeric work of a step around its QP in one call on buffers the object owns —
the reference's samples (when the reference offers ``constant_acceleration_knots``, as a
:class:`~mmpc.plan.MinTimeReference` does; any other reference is sampled in Python), the delay prediction,
CRBA, the nonlinear effects, the gradient, the rows' values and bounds, the unconstrained minimiser and its row
test and, when it meets every row, the torque and its clip. With ``solver = "daqp"`` a QP step stays in the same
call: the staged solve's QP stage runs in the kernel on DAQP's C API (mmpc/native/cmpc_qp.hpp; the same solver
as through its Python binding, the same solutions bit for bit, checked at first use: :mod:`mmpc.native.daqp_c`).
With another ``solver`` (or when that check declines, with a warning) a QP step solves the torque-only and full
QPs in Python (the same staged solve; the test of the torque-only solution on the state rows in the kernel) and
makes one more call for the torque. It is the Python path (``native=False``,
``MMPC_NATIVE=0``, no kernel) bit for bit in the samples, the prediction, M, n, the bounds and the torque of a
given a₀, and to round-off (~1e-15 relative) in the gradient, the unconstrained minimiser and the row products,
whose sums run in another order than numpy's (tests/test_cmpc_native.py).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
import pinocchio as pin

from mmpc.control.block_rows import TORQUE_BACKOFF
from mmpc.control.condensing import MpcWeights, condense, default_blocks, gradient, mpc_horizon, mpc_weights
from mmpc.control.constrained_native import NativeStep
from mmpc.control.qp import QPSolution, make_solver
from mmpc.control.staged_qp import EPS_ABS, StagedSolve, Stats
from mmpc.errors import ParameterError
from mmpc.plan.trajectory import Reference, Sample
from mmpc.robot import Robot

__all__ = ["DEFAULT_HORIZON_STEPS", "ConstrainedMPC", "MpcWeights", "Stats", "default_blocks", "mpc_weights"]

DEFAULT_HORIZON_STEPS = 20


def _as_vector(name: str, value: Any, n: int) -> np.ndarray:
    arr = np.full(n, float(value)) if np.ndim(value) == 0 else np.asarray(value, dtype=float).reshape(-1)
    if arr.size != n:
        raise ParameterError(f"{name} has {arr.size} values, expected {n} (one per joint)")
    if np.any(np.isnan(arr)):
        raise ParameterError(f"{name} = {arr.tolist()} contains NaN")
    return arr


class ConstrainedMPC(StagedSolve):
    """Computed torque with a torque-, speed- and position-constrained N-step MPC on every joint.

    Args:
        robot: the controller's model of the arm (nq == nv).
        reference: joint reference, sampled at t + kΔ (k = 0..N) every step.
        kp, kd: gains (scalar or (n,)) the unconstrained law reproduces [1/s², 1/s] (:func:`mpc_weights`).
        horizon_steps: N, > 0.
        step_period: Δ [s], > 0: the control period (or a multiple of it).
        tau_max: upper torque limits [N m] (scalar or (n,)); ``tau_min`` defaults to ``-tau_max``.
        v_max: joint speed limits [rad/s] (default: the model's where finite and > 0).
        q_min, q_max: joint position limits [rad] (default: the model's finite ones).
        blocks: input block sizes summing to N (default :func:`default_blocks`; ``(1,) * N``: all steps free).
        solver: one of :data:`mmpc.control.qp.SOLVERS` (``"proxsuite"``, ``"osqp"``, ``"daqp"``).
        warm_start: start the solvers from the previous plan shifted by one step.
        record_times: fill ``stats.solve_times``, ``stats.step_times``, ``stats.active`` (benchmarks).
        delay: the time [s] between the measurement and the application of a torque (the controller's own
            computing time, ``sim.compute_delay``), >= 0. With delay > 0 each step first predicts the state at
            t + delay from the measured one under the torque already sent (RK4 of the model's ABA, steps of at
            most 1 ms), then plans from there against the reference at t + delay: the torque is optimal for the
            state it will meet. Exact for a delay up to one control period (the torque sent last is the one on
            the plant meanwhile); longer delays are predicted under that torque too.
        feedforward: the reference acceleration of each step in the cost: ``"sample"`` (default), the reference's
            at the step's start, t + kΔ; ``"mean"``, its mean over the step, (v_ref(t + (k+1)Δ) − v_ref(t + kΔ)) / Δ,
            which the held acceleration can match exactly: for a reference whose acceleration jumps between two
            samples (a minimum-time motion, :func:`mmpc.plan.min_time_reference`), the sample's acceleration held
            over the whole step leaves a speed error of up to Δ times the jump.
        brake_acceleration: a deceleration [rad/s²] (scalar or (n,)) each joint can count on at its torque limits,
            or ``None`` (default: no such row). With it, one viability row per joint with a speed and a position
            limit, at the horizon's end: q_min ≤ q_N + c v_N ≤ q_max, c = v_max / (2 a_brake). As v² / (2 a) ≤
            c |v| for |v| ≤ v_max, it implies that the joint can still stop inside its limits from there at
            a_brake: the position limits over a braking horizon, without predicting that far (docs/near_limit.md).
        native: run the step's numeric work around the QP in the native kernel when it is loaded and copies the
            model (module docstring; :attr:`native` says whether it does); ``False``: the Python path.

    Raises:
        ParameterError: N <= 0, Δ <= 0, gains <= 0, τ_min >= τ_max, NaN limits, bad blocks, an unknown solver.
    """

    def __init__(
        self,
        robot: Robot,
        reference: Reference,
        kp: float | np.ndarray,
        kd: float | np.ndarray,
        horizon_steps: int,
        step_period: float,
        tau_max: float | np.ndarray,
        tau_min: float | np.ndarray | None = None,
        v_max: float | np.ndarray | None = None,
        q_min: float | np.ndarray | None = None,
        q_max: float | np.ndarray | None = None,
        blocks: tuple[int, ...] | list[int] | None = None,
        solver: str = "proxsuite",
        warm_start: bool = True,
        record_times: bool = False,
        delay: float = 0.0,
        feedforward: str = "sample",
        brake_acceleration: float | np.ndarray | None = None,
        native: bool = True,
    ) -> None:
        n = robot.nv
        if robot.nq != n:
            raise ParameterError(f"fl-cmpc needs nq == nv (this robot has nq={robot.nq}, nv={n})")
        N, dt, sizes = mpc_horizon(horizon_steps, step_period, blocks, solver)
        if reference.dim != n:
            raise ParameterError(f"the reference has dimension {reference.dim}, the robot nv = {n}")
        self.weights = mpc_weights(_as_vector("kp", kp, n), _as_vector("kd", kd, n), dt)
        hi = _as_vector("tau_max", tau_max, n)
        lo = -hi if tau_min is None else _as_vector("tau_min", tau_min, n)
        if not (np.all(lo < hi) and np.all(np.isfinite(hi)) and np.all(np.isfinite(lo))):
            raise ParameterError(f"torque limits [{lo.tolist()}, {hi.tolist()}] N m must be finite with min < max")
        model = robot.model  # speed and position limits: the model's unless given
        vm = model.velocityLimit.copy() if v_max is None else _as_vector("v_max", v_max, n)
        if v_max is not None and np.any(vm <= 0):
            raise ParameterError(f"v_max = {vm.tolist()} [rad/s] must be > 0")
        ql = model.lowerPositionLimit.copy() if q_min is None else _as_vector("q_min", q_min, n)
        qu = model.upperPositionLimit.copy() if q_max is None else _as_vector("q_max", q_max, n)
        if np.any(ql >= qu):
            raise ParameterError(f"position limits [{ql.tolist()}, {qu.tolist()}] need min < max")
        self.robot, self.reference = robot, reference
        self.n, self.N, self.dt, self.blocks = n, N, dt, sizes
        self.tau_min, self.tau_max = lo, hi
        self.v_max = np.where(np.isfinite(vm) & (vm > 0), vm, np.inf)
        self.q_min = np.where(np.isfinite(ql) & (ql > -1e10), ql, -np.inf)
        self.q_max = np.where(np.isfinite(qu) & (qu < 1e10), qu, np.inf)
        self.warm_start, self.record_times = bool(warm_start), bool(record_times)
        if isinstance(delay, bool) or not isinstance(delay, int | float) or not math.isfinite(delay) or delay < 0:
            raise ParameterError(f"delay = {delay!r} [s] must be a number >= 0")
        self.delay = float(delay)
        if brake_acceleration is None:
            self.brake_acceleration: np.ndarray | None = None
        else:
            brake = _as_vector("brake_acceleration", brake_acceleration, n)
            if np.any(brake <= 0) or not np.all(np.isfinite(brake)):
                raise ParameterError(f"brake_acceleration = {brake.tolist()} [rad/s²] must be finite and > 0")
            self.brake_acceleration = brake
        if feedforward not in ("sample", "mean"):
            raise ParameterError(f"feedforward = {feedforward!r} must be 'sample' or 'mean'")
        self.feedforward = feedforward
        self.sent = np.zeros(n)  # the torque on its way to the plant (delay > 0)
        self._model, self._data = model, model.createData()
        self._build(solver)
        self.a_cmd, self.y, self.y_ref, self.v_ref, self.tau_unclipped = (np.zeros(n) for _ in range(5))
        self._native: NativeStep | None = None
        self.last = None
        self.stats = Stats()
        self._native = NativeStep.create(self) if native else None

    @property
    def last(self) -> QPSolution | None:
        """The last step's applied solution (x, multipliers, iterations, status), ``None`` before the first step."""
        return self._last if self._native is None else self._native.solution()

    @last.setter
    def last(self, sol: QPSolution | None) -> None:
        self._last = sol

    @property
    def native(self) -> bool:
        """Whether the steps run in the native kernel (mmpc/native/cmpc_step.hpp) or in Python."""
        return self._native is not None

    @property
    def gains(self) -> tuple[np.ndarray, np.ndarray]:
        """(kp, kd) [1/s², 1/s] of the unconstrained law a₀ = a_ref + kp e + kd ė (this N, Δ and blocking)."""
        return self.kp.copy(), self.kd.copy()

    # --- the condensed QP ------------------------------------------------------------------------
    def _build(self, solver: str) -> None:
        n, N = self.n, self.N
        self._c = c = condense(self.weights, N, self.dt, self.blocks)
        Pq, Pv, ends = c.Pq, c.Pv, c.ends
        starts = ends - np.asarray(self.blocks)
        nb = len(self.blocks)
        nz = n * nb
        self.kp, self.kd = c.kp, c.kd
        # rows: torque per block (block-diagonal M), then speed and position at the block ends, unit row norm
        state = []
        if np.any(np.isfinite(self.v_max)):
            state.append(("v", Pv[ends - 1]))
        if np.any(np.isfinite(self.q_min) | np.isfinite(self.q_max)):
            state.append(("q", Pq[ends - 1]))
        self._kinds = [s for s, _ in state]
        S = np.vstack([np.kron(m, np.eye(n)) for _, m in state]) if state else np.zeros((0, nz))
        # viability at the horizon's end (brake_acceleration): the braking distance v_N² / (2 a) from the state at
        # the horizon's end stays inside the limits, q_N + v_N² / (2 a) <= q_max (v_N >= 0) and q_N − v_N² / (2 a)
        # >= q_min (v_N <= 0), with v_N² linearized each step at the previous plan's v̄_N (two rows per joint,
        # rewritten each step in _bounds). Under the full deceleration a, q ± v² / (2 a) stays constant: the set
        # is invariant, and the rows enforce the position limits over the whole braking horizon.
        self._viable = np.zeros(0, dtype=int)
        if self.brake_acceleration is not None:
            ok = np.isfinite(self.v_max) & (np.isfinite(self.q_min) | np.isfinite(self.q_max))
            self._viable = np.flatnonzero(ok)
            rows = np.zeros((2 * self._viable.size, nz))
            for r, j in enumerate(self._viable):  # the pattern (the values are the step's)
                rows[2 * r : 2 * r + 2, np.arange(nb) * n + j] = Pq[N - 1] + Pv[N - 1]
            S = np.vstack([S, rows])
            state.append(("brake", rows))
            self._brake_cols = np.arange(nb)[None, :] * n + self._viable[:, None]  # (nv_j, nb)
            self._pq_end, self._pv_end = Pq[N - 1].copy(), Pv[N - 1].copy()
        self._S_scale = 1.0 / np.linalg.norm(S, axis=1) if S.shape[0] else np.zeros(0)
        m = nz + S.shape[0]
        self._C = np.zeros((m, nz))
        self._C[nz:] = S * self._S_scale[:, None]
        self._S = self._C[nz:]
        self._C_tau = self._C[:nz]  # views: the torque rows are written in place each step
        self._C_tau4 = self._C_tau.reshape(nb, n, nb, n)
        self._lo, self._hi = np.zeros(m), np.zeros(m)
        self._lo_tau, self._hi_tau = self._lo[:nz], self._hi[:nz]
        self._lo_tau2, self._hi_tau2 = self._lo_tau.reshape(nb, n), self._hi_tau.reshape(nb, n)
        self._H, self._nb, self._nz = c.H, nb, nz
        self._bb, self._il = np.arange(nb), np.tril_indices(n, -1)
        self._t_end = (self.dt * ends)[:, None]  # (nb, 1) [s]
        self._times = self.dt * np.arange(N + 1)  # reference sample offsets [s]
        self._E = np.empty((2 * N, n))
        self._block_of = np.searchsorted(ends, np.arange(N), side="right")  # block of each step
        self._shift = np.minimum(starts + 1, N - 1)  # step of the previous plan each block starts at, one on
        self._rest: Sample | None = None  # reference samples once the reference rests at its goal
        pattern = np.vstack([np.kron(np.eye(nb), np.ones((n, n))), np.abs(S)]) > 0
        self._qp_tau = make_solver(solver, self._H, pattern[:nz], eps_abs=EPS_ABS, shortcut=False)
        self._qp_full = make_solver(solver, self._H, pattern, eps_abs=EPS_ABS, shortcut=False) if state else None
        self._prev: dict[str, np.ndarray | None] = {"x": None, "z_tau": None, "z_full": None}

    def _samples(self, t: float) -> Sample:
        if self._rest is None or t <= self.reference.duration:
            ref = self.reference.sample_many(t + self._times)
            self._rest = ref if t > self.reference.duration else None  # at rest from now on: keep it
            return ref
        return self._rest

    def _bounds(self, q: np.ndarray, v: np.ndarray, nle: np.ndarray) -> None:
        self._lo_tau2[:] = self.tau_min - nle + TORQUE_BACKOFF  # the same bound on every block
        self._hi_tau2[:] = self.tau_max - nle - TORQUE_BACKOFF
        nz = self._nz
        for b, kind in enumerate(self._kinds):
            sl = slice(nz * (b + 1), nz * (b + 2))
            s = self._S_scale[nz * b : nz * (b + 1)].reshape(self._nb, self.n)
            if kind == "v":
                lo, hi = -self.v_max - v, self.v_max - v
            else:
                free = q[None, :] + self._t_end * v[None, :]  # (nb, n): q at the block ends without input
                lo, hi = self.q_min - free, self.q_max - free
            self._lo[sl].reshape(self._nb, self.n)[:] = lo * s
            self._hi[sl].reshape(self._nb, self.n)[:] = hi * s
        if self._viable.size:
            self._brake_rows(q, v)

    def _brake_rows(self, q: np.ndarray, v: np.ndarray) -> None:
        """The viability rows at the horizon's end, linearized at v̄_N of the previous plan (else of no input)."""
        j, base, a = self._viable, self._nz * (len(self._kinds) + 1), self.brake_acceleration
        assert a is not None
        x = self._prev["x"]
        v_end = v[j] + (self._pv_end @ x.reshape(self._nb, self.n)[:, j] if x is not None else 0.0)
        a_j = a[j]
        t_end = self.N * self.dt
        for side, sign in ((0, 1.0), (1, -1.0)):  # upper limit (v̄ >= 0), lower limit (v̄ <= 0)
            k = np.maximum(sign * v_end, 0.0) / a_j  # [s]: q_N + k v_N vs the limit ± a k² / 2
            coef = self._pq_end[None, :] + k[:, None] * self._pv_end[None, :]  # (nv_j, nb)
            scale = 1.0 / np.linalg.norm(coef, axis=1)
            r = base + 2 * np.arange(j.size) + side
            self._C[r[:, None], self._brake_cols] = coef * scale[:, None]
            free = q[j] + (t_end + k) * v[j]
            if sign > 0:
                self._lo[r], self._hi[r] = -np.inf, (self.q_max[j] + 0.5 * a_j * k * k - free) * scale
            else:
                self._lo[r], self._hi[r] = (self.q_min[j] - 0.5 * a_j * k * k - free) * scale, np.inf

    @property
    def _n_inputs(self) -> int:
        return self.n  # one acceleration per joint and block

    def _state_rows_ok(self, x: np.ndarray) -> bool:
        if self._native is None:
            return super()._state_rows_ok(x)
        return self._native.state_rows_ok(x)

    def _unconstrained_ok(self, x: np.ndarray) -> bool:
        """Arm: the torque rows strictly, the other rows within the solver tolerance."""
        cx = self._C_tau @ x
        return bool(np.all(cx >= self._lo_tau) and np.all(cx <= self._hi_tau)) and self._within(
            x, slice(self._nz, None)
        )

    # --- Controller protocol ---------------------------------------------------------------------
    def predict(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) after ``delay`` under the torque sent last: RK4 of the model's forward dynamics."""
        model, data, tau = self._model, self._data, self.sent
        steps = max(1, math.ceil(self.delay / 1e-3 - 1e-9))
        h = self.delay / steps

        def f(q: np.ndarray, v: np.ndarray) -> np.ndarray:
            return pin.aba(model, data, q, v, tau)

        for _ in range(steps):
            a1 = f(q, v)
            q2, v2 = q + 0.5 * h * v, v + 0.5 * h * a1
            a2 = f(q2, v2)
            q3, v3 = q + 0.5 * h * v2, v + 0.5 * h * a2
            a3 = f(q3, v3)
            q4, v4 = q + h * v3, v + h * a3
            a4 = f(q4, v4)
            q, v = q + h / 6.0 * (v + 2 * v2 + 2 * v3 + v4), v + h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        return q, v

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        self.sent = np.zeros(self.n)
        self._prev = {"x": None, "z_tau": None, "z_full": None}
        self.stats = Stats()
        self(t0, q, w)

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        if self._native is not None:
            return self._native(self, t, q, v)
        t_start, c_start = time.perf_counter(), time.thread_time()
        measured = q
        if self.delay > 0.0:
            q, v = self.predict(q, v)
            t = t + self.delay
        ref = self._samples(t)
        if self.feedforward == "mean":
            mean = np.diff(ref.vel, axis=0) / self.dt
            ref = Sample(ref.pos, ref.vel, np.vstack([mean, mean[-1:]]))
        model, data = self._model, self._data
        M = pin.crba(model, data, q)
        M[self._il] = M.T[self._il]  # CRBA fills the upper triangle
        nle = pin.nonLinearEffects(model, data, q, v)
        g = gradient(self._c, q, v, ref, self._E)
        self._C_tau4[self._bb, :, self._bb, :] = M
        self._bounds(q, v, nle)
        rec = self.record_times
        t_solve, c_solve = (time.perf_counter(), time.thread_time()) if rec else (0.0, 0.0)
        sol = self._solve(g)
        if rec:
            self.stats.solve_times.append(time.perf_counter() - t_solve)
            self.stats.solve_cpu.append(time.thread_time() - c_solve)
        self.stats.steps += 1
        self.last, self._prev["x"] = sol, sol.x
        self.a_cmd[:] = sol.x[: self.n]
        tau = pin.rnea(model, data, q, v, self.a_cmd)
        self.tau_unclipped[:] = tau
        excess = max(float(np.max(tau - self.tau_max)), float(np.max(self.tau_min - tau)))
        self.stats.tau_excess = max(self.stats.tau_excess, excess)
        self.y[:], self.y_ref[:], self.v_ref[:] = measured, ref.pos[0], ref.vel[0]
        out = np.minimum(np.maximum(tau, self.tau_min), self.tau_max)
        self.sent = out
        if rec:
            self.stats.step_times.append(time.perf_counter() - t_start)
            self.stats.step_cpu.append(time.thread_time() - c_start)
            self.stats.active.append(sol.status != "unconstrained")
        return out
