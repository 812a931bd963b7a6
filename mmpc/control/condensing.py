r"""Condensing of the blocked double-integrator MPC shared by the arm's and the base's constrained MPC.

n decoupled double integrators :math:`\ddot y_j = a_j` (computed torque, eq. 2.28–2.29; the I/O-linearized
point C, eq. 3.38–3.39), over N steps of length Δ with a held on each step (exact zero-order hold) and on
blocks of steps (move blocking):

.. math::

    y_k = y_0 + kΔ\,\dot y_0 + Δ^2 \sum_{i<k} (k - i - \tfrac12)\, a_i, \qquad
    \dot y_k = \dot y_0 + Δ \sum_{i<k} a_i .

The cost (module docstring of :mod:`mmpc.control.constrained`) has stage weights w_e, w_v, input weight 1 and
the terminal Riccati weight P of :func:`mpc_weights`. :func:`condense` gives the prediction matrices, the
constant Hessian, the gradient map and the unconstrained gains; :func:`gradient` the gradient of one step.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import scipy.linalg

from mmpc.control.qp import SOLVERS
from mmpc.errors import ParameterError

if TYPE_CHECKING:
    from mmpc.plan.trajectory import Sample

__all__ = [
    "Condensed",
    "MpcHorizon",
    "MpcWeights",
    "condense",
    "default_blocks",
    "gradient",
    "mpc_horizon",
    "mpc_weights",
]


class MpcWeights(NamedTuple):
    """Per-joint weights of the MPC cost (input weight 1) and the discrete LQ law they give.

    Attributes:
        w_e, w_v: (n,) position- and velocity-error weights [1/s⁴, 1/s²].
        P: (n, 2, 2) terminal weight: the discrete Riccati solution of (w_e Δ, w_v Δ, Δ), divided by Δ.
        kp, kd: (n,) gains of the discrete LQ law a = a_ref + kp e + kd ė [1/s², 1/s].
    """

    w_e: np.ndarray
    w_v: np.ndarray
    P: np.ndarray
    kp: np.ndarray
    kd: np.ndarray


def mpc_weights(kp: np.ndarray, kd: np.ndarray, dt: float) -> MpcWeights:
    """Weights whose unconstrained MPC is the LQ law of gains (kp, kd) (eq. 2.53 inverted), sampled at ``dt``.

    Args:
        kp: (n,) position gains [1/s²], > 0 (e.g. eq. 2.38 of the thesis's (h, ρ)).
        kd: (n,) velocity gains [1/s], > 0.
        dt: prediction step Δ [s], > 0.

    Returns:
        :class:`MpcWeights`; its ``kp``, ``kd`` (discrete LQ) are the arguments up to O(Δ) if kd² ≥ 2 kp.

    Raises:
        ParameterError: a gain <= 0 or not finite, dt <= 0.
    """
    kp, kd = np.atleast_1d(np.asarray(kp, float)), np.atleast_1d(np.asarray(kd, float))
    if kp.shape != kd.shape or not (np.all(np.isfinite(kp)) and np.all(np.isfinite(kd))):
        raise ParameterError(f"kp = {kp.tolist()}, kd = {kd.tolist()} must be finite vectors of one size")
    if np.any(kp <= 0) or np.any(kd <= 0):
        raise ParameterError(f"kp = {kp.tolist()}, kd = {kd.tolist()} must be > 0")
    if not (math.isfinite(dt) and dt > 0):
        raise ParameterError(f"step_period = {dt!r} must be a finite number > 0 [s]")
    w_e, w_v = kp**2, np.maximum(kd**2 - 2.0 * kp, 0.0)
    A = np.array([[1.0, dt], [0.0, 1.0]])
    B = np.array([[0.5 * dt * dt], [dt]])
    P, K = np.empty((kp.size, 2, 2)), np.empty((kp.size, 2))
    for j in range(kp.size):
        Pj = scipy.linalg.solve_discrete_are(A, B, np.diag([w_e[j], w_v[j]]) * dt, np.array([[dt]]))
        K[j] = np.linalg.solve(dt + B.T @ Pj @ B, B.T @ Pj @ A).ravel()
        P[j] = Pj / dt
    return MpcWeights(w_e, w_v, P, K[:, 0].copy(), K[:, 1].copy())


def default_blocks(N: int) -> tuple[int, ...]:
    """Move blocking of an N-step horizon: sizes 1, 1, 2, 4, 8, …, the last one what is left (N = 20: 6 blocks)."""
    sizes, nxt = [1], 1
    while sum(sizes) < N:
        sizes.append(min(nxt, N - sum(sizes)))
        nxt *= 2
    return tuple(sizes[:N])


class MpcHorizon(NamedTuple):
    """A checked horizon: ``N`` steps of ``dt`` [s] in input blocks of ``blocks`` steps."""

    N: int
    dt: float
    blocks: tuple[int, ...]


def mpc_horizon(
    horizon_steps: int, step_period: float, blocks: tuple[int, ...] | list[int] | None, solver: str
) -> MpcHorizon:
    """The constrained MPCs' shared options, checked: N > 0 steps of Δ > 0 [s], blocks of integer sizes > 0
    summing to N (default :func:`default_blocks`), ``solver`` one of :data:`mmpc.control.qp.SOLVERS`.

    Raises:
        ParameterError: naming the option and its value.
    """
    if isinstance(horizon_steps, bool) or not isinstance(horizon_steps, int | np.integer) or horizon_steps <= 0:
        raise ParameterError(f"horizon_steps = {horizon_steps!r} must be an integer > 0")
    N = int(horizon_steps)
    if isinstance(step_period, bool) or not (
        isinstance(step_period, int | float) and math.isfinite(step_period) and step_period > 0
    ):
        raise ParameterError(f"step_period = {step_period!r} must be a finite number > 0 [s]")
    sizes = default_blocks(N) if blocks is None else tuple(blocks)
    if any(isinstance(b, bool) or not isinstance(b, int | np.integer) or b < 1 for b in sizes) or sum(sizes) != N:
        raise ParameterError(f"blocks = {list(sizes)} must be integers > 0 summing to horizon_steps = {N}")
    if solver not in SOLVERS:
        raise ParameterError(f"solver = {solver!r} is not one of {', '.join(SOLVERS)}")
    return MpcHorizon(N, float(step_period), sizes)


class Condensed(NamedTuple):
    """The condensed prediction and cost of n double integrators over N steps, inputs held on blocks.

    Decision x = [c_0, …, c_{nb−1}] block-major ((b, j) at b n + j), y_k = y_0 + kΔ ẏ_0 + Pq c,
    ẏ_k = ẏ_0 + Pv c.

    Attributes:
        T: (N, nb) step k uses block b where T[k, b] = 1.
        Pq: (N, nb) [s²] position of steps 1..N per unit block input.
        Pv: (N, nb) [s] velocity of steps 1..N per unit block input.
        G: (n, nb, 2N) Φᵀ W_j per output (Φ = [Pq; Pv], W_j the stage and terminal weights / Δ), so the
            gradient is g = G E − Tᵀ a_ref with E = (y_0 + kΔ ẏ_0 − y_ref,k ; ẏ_0 − ẏ_ref,k).
        H: (n nb, n nb) constant Hessian (cost / Δ).
        kp, kd: (n,) gains of the unconstrained law a₀ = a_ref + kp e + kd ė [1/s², 1/s].
        ends: (nb,) step (1..N) at the end of each block.
        kdt: (N, 1) [s] the times kΔ of steps 1..N.
    """

    T: np.ndarray
    Pq: np.ndarray
    Pv: np.ndarray
    G: np.ndarray
    H: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    ends: np.ndarray
    kdt: np.ndarray


def condense(weights: MpcWeights, horizon_steps: int, step_period: float, blocks: tuple[int, ...]) -> Condensed:
    """Prediction matrices, Hessian and unconstrained gains of the blocked MPC (stage weights w_e, w_v, input 1,
    terminal P: :func:`mpc_weights`), zero-order hold of Δ = ``step_period`` [s]."""
    n, N, dt = weights.w_e.size, int(horizon_steps), float(step_period)
    nb = len(blocks)
    ends = np.cumsum(blocks)  # step (1..N) of the state after each block
    starts = ends - np.asarray(blocks)
    T = np.zeros((N, nb))  # a_k = c_b for the steps k of block b
    for b, (s0, s1) in enumerate(zip(starts, ends, strict=True)):
        T[s0:s1, b] = 1.0
    k, i = np.arange(1, N + 1)[:, None], np.arange(N)[None, :]
    Pq = np.where(i < k, dt * dt * (k - i - 0.5), 0.0) @ T  # (N, nb): q_k - q_0 - kΔ v_0
    Pv = np.where(i < k, dt, 0.0) @ T  # (N, nb): v_k - v_0
    Phi = np.vstack([Pq, Pv])
    W = np.zeros((n, 2 * N, 2 * N))  # per output: stages 1..N-1, terminal P on (q_N, v_N); cost / Δ
    d = np.arange(N - 1)
    W[:, d, d], W[:, N + d, N + d] = weights.w_e[:, None], weights.w_v[:, None]
    W[:, N - 1, N - 1], W[:, 2 * N - 1, 2 * N - 1] = weights.P[:, 0, 0], weights.P[:, 1, 1]
    W[:, N - 1, 2 * N - 1] = W[:, 2 * N - 1, N - 1] = weights.P[:, 0, 1]
    G = np.einsum("lb,jlm->jbm", Phi, W)  # (n, nb, 2N): Φᵀ W_j
    Hj = np.einsum("jbm,mc->jbc", G, Phi) + (T.T @ T)[None]
    H, jj = np.zeros((nb, n, nb, n)), np.arange(n)
    H[:, jj, :, jj] = Hj  # block-major ordering: H[(b, j), (c, j)] = Hj[j, b, c]
    # the unconstrained law: a_0 = -(Hj⁻¹ Φᵀ W_j E)_0, E per unit (y_0 − y_ref, ẏ_0 − ẏ_ref) of a constant reference
    dE = np.zeros((2 * N, 2))
    dE[:N, 0], dE[:N, 1], dE[N:, 1] = 1.0, dt * k[:, 0], 1.0
    K = np.linalg.solve(Hj, G)[:, 0, :] @ dE
    return Condensed(T, Pq, Pv, G, H.reshape(n * nb, n * nb), K[:, 0].copy(), K[:, 1].copy(), ends, dt * k)


def gradient(c: Condensed, y: np.ndarray, yd: np.ndarray, ref: Sample, E: np.ndarray) -> np.ndarray:
    """The QP gradient g = G E − Tᵀ a_ref (block-major, (nb n,)) at the state (y, ẏ) for the reference samples
    ``ref`` at t + kΔ (k = 0..N); ``E`` is a (2N, n) scratch array, filled with the free-response errors."""
    N = c.T.shape[0]
    E[:N] = y[None, :] + c.kdt * yd[None, :] - ref.pos[1:]
    E[N:] = yd[None, :] - ref.vel[1:]
    return (np.einsum("jbm,mj->bj", c.G, E) - c.T.T @ ref.acc[:N]).ravel()
