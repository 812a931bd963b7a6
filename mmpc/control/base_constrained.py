r"""Constrained predictive control of the differential-drive base: an N-step MPC on the I/O-linearized point C.

The input-output linearization about C (thesis eq. 3.30–3.37, :mod:`mmpc.control.io_linearization`) makes
the outputs y = (x_c, y_c) two decoupled double integrators ÿ = a_cmd (eq. 3.38–3.39), the same model as a
computed-torque joint. This module runs on them the condensed, move-blocked MPC of
:mod:`mmpc.control.constrained` (the same prediction, cost and weights: :mod:`mmpc.control.condensing`), with the
wheel torques as the constraints. The wheel torques are affine in the commanded output acceleration:

.. math::

    τ = \bar M \begin{bmatrix} Γ^{-1}(a_{cmd} - \dot Γ η) \\ \ddot q_{other} \end{bmatrix} + \bar V
      = A(q)\, a_{cmd} + b(q, η), \qquad A = \bar M_{:,w} Γ^{-1}, \quad b = τ(a_{cmd} = 0)

(eq. 3.36–3.37; ``w`` the wheel columns; the other joints of a base with an arm are held by the PD of
:class:`~mmpc.control.base_tracking.IOTracking`, their acceleration fixed in the map). :func:`wheel_torque_map`
computes (A, b) from three calls of :meth:`IOLinearization.wheel_torques` (three RNEA): b = τ(0) and the
columns A e_i = τ(e_i) − b. Evaluated at the current state and held over the horizon, exactly as the arm's
M and n (exact at k = 0, a linearisation beyond), they give per block b of the horizon

.. math::

    -τ_{max} \le A\, a_b + b \le τ_{max}, \qquad |Γ^{-1} \dot y_k| \le \dot φ_{max}

(wheel torques, thesis eq. 3.47 with ``[sim] tau_limit``; optional wheel-speed limits at the block ends with
Γ held, η_wheels = Γ⁻¹ ẏ by eq. 3.31). A is invertible (M̄ > 0, x_c^a ≠ 0), so a_cmd = −A⁻¹ b (τ = 0) is
always feasible: the torque-only QP never fails; an infeasible speed row falls back to it.

Why this and not the thesis's law with saturation: clipping each wheel torque on its own changes the ratio of
the two, so the commanded ÿ is no longer a_cmd in magnitude *or direction* — the linearization is broken and
the heading (the internal dynamics) is disturbed. The QP instead chooses, inside the torque polytope, the
a_cmd that is best for the tracking cost, and the linearization stays exact.

Prediction step: Δ = 20 ms by default (N Δ = 0.4 s), not the arm's 1 ms. A lateral motion of C is a yaw of
the base (C is x_c^a ahead of the axle), and a yaw rate built up at the torque limit takes a few tenths of a
second to brake: a 20 ms horizon cannot see that, and C leaves the path (docs/beyond.md, ablation). Holding
A and b is mild here: A depends on the heading only, b on η. Without a binding limit the law is the discrete
LQ law of the thesis's gains at Δ (kp = 72.4, kd = 12.2 for the thesis's 81, 12.7 at Δ = 20 ms).

Only a₀* is applied: τ = A a₀* + b, which is IOLinearization.wheel_torques(q, η, a₀*) (the map is exact),
within ±τ_max up to the solver's tolerance, which a 1e-4 N m back-off absorbs; the clip after it is a safety net
(``tau_unclipped``, ``stats.tau_excess``). The heading is outside the prediction, as in the thesis.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from mmpc.control.base_tracking import IOTracking
from mmpc.control.block_rows import fill_torque_rows, rate_rows
from mmpc.control.condensing import condense, gradient, mpc_horizon, mpc_weights
from mmpc.control.gains import Gains
from mmpc.control.io_linearization import IOLinearization
from mmpc.control.laws import PDLaw
from mmpc.control.qp import QPSolution, make_solver
from mmpc.control.staged_qp import EPS_ABS, StagedSolve, Stats
from mmpc.errors import ParameterError
from mmpc.plan.trajectory import Reference, Sample

__all__ = [
    "DEFAULT_STEP_PERIOD",
    "THESIS_TAU_LIMIT",
    "BaseConstrainedMPC",
    "WheelTorqueMap",
    "wheel_torque_map",
]

#: Wheel torque limit of the thesis's tuning, |τ_i| <= 150 N m (eq. 3.47): the default without [sim] tau_limit.
THESIS_TAU_LIMIT = 150.0
#: Default prediction step Δ [s]: with N = 20 a horizon of 0.4 s, about the time the base needs to brake its
#: yaw at a few N m (module docstring; docs/beyond.md, ablation).
DEFAULT_STEP_PERIOD = 0.02


class WheelTorqueMap(NamedTuple):
    """τ = A a_cmd + b (eq. 3.36–3.37), ordered like η: wheels [τ_R, τ_L] first, then the other joints.

    Attributes:
        A: (n_eta, 2) [N m s²/m] = M̄[:, wheels] Γ⁻¹(q): depends on q only.
        b: (n_eta,) [N m], the torques at a_cmd = 0 (drift −Γ̇η, V̄ and the other joints' held acceleration).
    """

    A: np.ndarray
    b: np.ndarray


def wheel_torque_map(
    io: IOLinearization, q: np.ndarray, eta: np.ndarray, joint_acc: np.ndarray | None = None
) -> WheelTorqueMap:
    """The affine map a_cmd [m/s²] → τ [N m] of the I/O linearization at (q, η), from three RNEA calls.

    Args:
        io: the linearization about C.
        q: configuration (nq,).
        eta: reduced velocity (n_eta,) [rad/s].
        joint_acc: accelerations of the other joints (n_eta − n_drive,) [rad/s²], fixed in the map; default 0.
    """
    b = io.wheel_torques(q, eta, np.zeros(2), joint_acc)
    A = np.empty((b.size, 2))
    for i, e in enumerate(np.eye(2)):
        A[:, i] = io.wheel_torques(q, eta, e, joint_acc) - b
    return WheelTorqueMap(A, b)


def _pair(name: str, value: float | np.ndarray, unit: str) -> np.ndarray:
    """The one validation helper: a positive finite scalar or pair (right, left)."""
    arr = np.full(2, float(value)) if np.ndim(value) == 0 else np.asarray(value, dtype=float).reshape(-1)
    if arr.size != 2 or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ParameterError(f"{name} = {arr.tolist()} must be one or two (right, left) finite values > 0 [{unit}]")
    return arr


class BaseConstrainedMPC(StagedSolve):
    """I/O linearization of C + a wheel-torque-constrained N-step MPC on (x_c, y_c) (module docstring).

    A :class:`~mmpc.control.protocol.Controller` for a plant :class:`~mmpc.base.MobileBase` with two drive
    inputs (the differential drive :class:`~mmpc.base.DiffDriveModel`: its torque rows are the two wheels'; a
    base with more drive inputs is refused, since Γ must be square for the map A below to be invertible) (w = η);
    after each call it keeps ``y``, ``y_ref`` [m], ``v_ref`` [m/s], ``a_cmd`` [m/s²] (like IOTracking) and
    ``tau_unclipped`` [N m] (all n_eta torques before the safety clip of the wheels).

    Args:
        io: the linearization about C (its base is the controller's model).
        reference: C's reference, sampled at t + kΔ (k = 0..N) every step [m, m/s, m/s²].
        kp, kd: gains (scalar or (2,)) the unconstrained law reproduces [1/s², 1/s].
        horizon_steps: N, > 0.
        step_period: Δ [s], > 0 (the spec's default :data:`DEFAULT_STEP_PERIOD`; it need not be the control
            period: only a₀ is applied, at every control step).
        tau_max: wheel torque limits |τ_R|, |τ_L| <= tau_max [N m], scalar or (2,).
        wheel_speed_max: wheel-speed limits [rad/s], scalar or (2,); None: not constrained.
        blocks: input block sizes summing to N (default :func:`~mmpc.control.condensing.default_blocks`).
        solver: one of :data:`mmpc.control.qp.SOLVERS` (``"proxsuite"``, ``"osqp"``, ``"daqp"``).
        warm_start: start the solvers from the previous plan shifted by one step.
        hold_gains: PD gains holding the other joints (an arm on the base), as IOTracking's.

    Raises:
        ParameterError: N <= 0, Δ <= 0, gains <= 0, limits <= 0 or not finite, bad blocks, an unknown solver,
            a reference that is not 2-D, a base whose number of drive inputs is not 2.
    """

    def __init__(
        self,
        io: IOLinearization,
        reference: Reference,
        kp: float | np.ndarray,
        kd: float | np.ndarray,
        horizon_steps: int,
        step_period: float,
        tau_max: float | np.ndarray,
        wheel_speed_max: float | np.ndarray | None = None,
        blocks: tuple[int, ...] | list[int] | None = None,
        solver: str = "proxsuite",
        warm_start: bool = True,
        hold_gains: Gains | None = None,
    ) -> None:
        N, dt, sizes = mpc_horizon(horizon_steps, step_period, blocks, solver)
        if reference.dim != 2:
            raise ParameterError(f"the reference of C has dimension {reference.dim}, expected 2 (x_c, y_c)")
        if io.base.n_drive != 2:
            raise ParameterError(
                f"BaseConstrainedMPC needs a base with 2 drive inputs (a differential drive), this one has "
                f"{io.base.n_drive}"
            )
        self.tau_max = _pair("tau_max", tau_max, "N m")
        self.wheel_speed_max = None if wheel_speed_max is None else _pair("wheel_speed_max", wheel_speed_max, "rad/s")
        law = PDLaw.create(kp, kd, 2)  # validates the gains; IOTracking below only holds the other joints
        self._hold = IOTracking(io, law, reference, hold_gains=hold_gains)
        self.weights = mpc_weights(law.kp, law.kd, dt)
        self.io, self.reference = io, reference
        self.N, self.dt, self.blocks = N, dt, sizes
        self.warm_start = bool(warm_start)
        self._build(solver)
        self.y, self.y_ref, self.v_ref, self.a_cmd = (np.zeros(2) for _ in range(4))
        self.tau_unclipped = np.zeros(io.base.n_eta)
        self.last: QPSolution | None = None
        self.stats = Stats()

    @property
    def gains(self) -> tuple[np.ndarray, np.ndarray]:
        """(kp, kd) [1/s², 1/s] of the unconstrained law a₀ = a_ref + kp e + kd ė (this N, Δ and blocking)."""
        return self._c.kp.copy(), self._c.kd.copy()

    def _build(self, solver: str) -> None:
        self._c = c = condense(self.weights, self.N, self.dt, self.blocks)
        N, nb = self.N, len(self.blocks)
        nz = 2 * nb
        speed = self.wheel_speed_max is not None
        self._Pv_end = c.Pv[c.ends - 1]  # (nb, nb) ẏ at block ends per unit block input [s]
        m = nz + (nz if speed else 0)
        self._C = np.zeros((m, nz))
        self._C_tau4 = self._C[:nz].reshape(nb, 2, nb, 2)  # view: torque rows, block-diagonal A
        self._lo, self._hi = np.zeros(m), np.zeros(m)
        self._nb, self._nz = nb, nz
        self._times = self.dt * np.arange(N + 1)
        self._E = np.empty((2 * N, 2))
        self._block_of = np.searchsorted(c.ends, np.arange(N), side="right")
        self._shift = np.minimum(c.ends - np.asarray(self.blocks) + 1, N - 1)
        self._rest: Sample | None = None
        pattern_tau = np.kron(np.eye(nb), np.ones((2, 2))) > 0
        self._qp_tau = make_solver(solver, c.H, pattern_tau, eps_abs=EPS_ABS, shortcut=False)
        self._qp_full = None
        if speed:
            pattern = np.vstack([pattern_tau, np.kron(self._Pv_end != 0, np.ones((2, 2))) > 0])
            self._qp_full = make_solver(solver, c.H, pattern, eps_abs=EPS_ABS, shortcut=False)
        self._prev: dict[str, np.ndarray | None] = {"x": None, "z_tau": None, "z_full": None}

    def _samples(self, t: float) -> Sample:
        if self._rest is None or t <= self.reference.duration:
            ref = self.reference.sample_many(t + self._times)
            self._rest = ref if t > self.reference.duration else None  # at rest from now on: keep it
            return ref
        return self._rest

    def _rows(self, A: np.ndarray, b: np.ndarray, q: np.ndarray, eta: np.ndarray) -> None:
        """Torque rows and bounds (A, b held), then the wheel-speed rows (Γ held) at the block ends."""
        nz = self._nz
        fill_torque_rows(self._C_tau4, self._lo[:nz], self._hi[:nz], A, b, self.tau_max)
        if self.wheel_speed_max is None:
            return
        g_inv = np.linalg.inv(self.io.decoupling_matrix(q))  # wheel rates per m/s of C (eq. 3.31)
        w0 = np.asarray(eta[:2], dtype=float)
        self._C[nz:], self._lo[nz:], self._hi[nz:] = rate_rows(self._Pv_end, g_inv, w0, self.wheel_speed_max)

    @property
    def _n_inputs(self) -> int:
        return 2  # (ẍ_c, ÿ_c) per block

    def _unconstrained_ok(self, x: np.ndarray) -> bool:
        """Base: every row within the solver tolerance."""
        return self._within(x, slice(None))

    # --- Controller protocol ---------------------------------------------------------------------
    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        """Forget the previous plan and the statistics, remember the posture of the other joints, fill y, …"""
        self._prev = {"x": None, "z_tau": None, "z_full": None}
        self.stats = Stats()
        self._hold.reset(t0, q, w)
        self(t0, q, w)

    def __call__(self, t: float, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """τ = [τ_R, τ_L, other joints] [N m] at time t [s] for the state (q, w = η)."""
        eta = w
        io = self.io
        ref = self._samples(t)
        y, yd = io.output(q), io.output_velocity(q, eta)
        g = gradient(self._c, y, yd, ref, self._E)
        joint_acc = self._hold.hold_acceleration(q, eta) if self._hold.n_other else None
        A, b = wheel_torque_map(io, q, eta, joint_acc)
        self._rows(A[:2], b[:2], q, eta)
        sol = self._solve(g)
        self.stats.steps += 1
        self.last, self._prev["x"] = sol, sol.x
        self.a_cmd[:] = sol.x[:2]
        tau = A @ self.a_cmd + b  # = io.wheel_torques(q, eta, a_cmd, joint_acc): the map is exact (affine)
        self.tau_unclipped[:] = tau
        self.stats.tau_excess = max(self.stats.tau_excess, float(np.max(np.abs(tau[:2]) - self.tau_max)))
        self.y[:], self.y_ref[:], self.v_ref[:] = y, ref.pos[0], ref.vel[0]
        tau[:2] = np.clip(tau[:2], -self.tau_max, self.tau_max)  # safety net only
        return tau
