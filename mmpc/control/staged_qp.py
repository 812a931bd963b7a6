"""The staged solve shared by the condensed constrained MPCs (arm: mmpc.control.constrained, base:
mmpc.control.base_constrained): unconstrained minimiser, then the torque-only QP, then the full QP — the first
whose solution meets every row — each warm-started from the previous plan shifted by one step.

A class using :class:`StagedSolve` provides: ``_C``, ``_lo``, ``_hi`` (all constraint rows, the first ``_nz``
being the torque rows), ``_qp_tau``/``_qp_full`` (solvers; ``_qp_full`` None when there are no other rows),
``_prev`` (previous plan and duals), ``warm_start``, ``_nb``, ``_nz``, ``_block_of``, ``_shift``, ``stats``
(with counters unconstrained, torque_qp, full_qp, iterations, fallbacks), ``_n_inputs`` (inputs per block)
and ``_unconstrained_ok(x)``.

fl-cmpc's kernel step runs the QP stage (:meth:`StagedSolve._solve_qp`) in compiled code when its solver is DAQP
(mmpc/native/cmpc_qp.hpp, statement for statement: the same solves, counters and fallbacks); this class is its
oracle (tests/test_cmpc_native.py) and the path of every other solver.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mmpc.control.qp import QPSolution, QPSolver

__all__ = ["EPS_ABS", "StagedSolve", "Stats"]

#: Solver tolerance on a row (torque rows in N m, state rows normalised).
EPS_ABS = 1e-6


@dataclass
class Stats:
    """Counters of a run (cleared by ``reset``): ``tau_excess`` is the largest excess of the unclipped torque
    over its limits [N m] (<= 0: always within); steps settled by each stage of ``_solve``; infeasible full QPs
    (``fallbacks``; ``cold_retries``: full QPs solved again without warm start); with ``record_times``, per step:
    solve wall and CPU time, call wall and CPU time [s], QP or not. The solve is ``_solve`` on the Python path and
    the kernel's step with the QPs on the kernel's (it then includes CRBA, the gradient and the bounds); the call
    is the whole controller call on both."""

    steps: int = 0
    tau_excess: float = -math.inf
    unconstrained: int = 0
    torque_qp: int = 0
    full_qp: int = 0
    fallbacks: int = 0
    cold_retries: int = 0
    iterations: int = 0
    solve_times: list[float] = field(default_factory=list)
    solve_cpu: list[float] = field(default_factory=list)
    step_times: list[float] = field(default_factory=list)
    step_cpu: list[float] = field(default_factory=list)
    active: list[bool] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        """The counters as JSON-ready numbers (``mmpc run --json`` prints them as ``solver``): steps, how each
        was settled, QP iterations, ``fallbacks`` (QPs not solved: the previous stage's solution applied, the limits
        held by the safety clip), ``cold_retries``, ``tau_excess`` [N m] (None before the first step)."""
        return {
            "steps": self.steps,
            "unconstrained": self.unconstrained,
            "torque_qp": self.torque_qp,
            "full_qp": self.full_qp,
            "fallbacks": self.fallbacks,
            "cold_retries": self.cold_retries,
            "iterations": self.iterations,
            "tau_excess": None if math.isinf(self.tau_excess) else float(self.tau_excess),
        }


class StagedSolve:
    """Mixin: :meth:`_solve` for a condensed MPC (see the module docstring for what the host provides)."""

    # provided by the host class (module docstring)
    _C: np.ndarray
    _lo: np.ndarray
    _hi: np.ndarray
    _qp_tau: QPSolver
    _qp_full: QPSolver | None
    _prev: dict[str, np.ndarray | None]
    warm_start: bool
    _nb: int
    _nz: int
    _block_of: np.ndarray
    _shift: np.ndarray
    stats: Stats

    @property
    def _n_inputs(self) -> int:
        """Inputs per block (the host's)."""
        raise NotImplementedError

    def _unconstrained_ok(self, x: np.ndarray) -> bool:
        """Whether the unconstrained minimiser ``x`` meets every row (the host's)."""
        raise NotImplementedError

    def _warm(self, key: str) -> tuple[np.ndarray | None, np.ndarray | None]:
        x, z = self._prev["x"], self._prev[key]
        if not self.warm_start or x is None:
            return None, None
        idx = self._warm_index(z.size if z is not None else 0)
        x0 = x[idx[: self._nz]]  # the previous plan, one step on
        return (x0, None) if z is None else (x0, z[idx])

    def _warm_index(self, m: int) -> np.ndarray:
        """The flat index of the shifted warm start: entry (b, j) of the torque rows (and inputs) takes the previous
        plan's entry of the block the step after block b's start was in; the other rows of an m-row QP are kept."""
        cache: dict[int, np.ndarray] = self.__dict__.setdefault("_warm_idx", {})
        idx = cache.get(m)
        if idx is None:
            n, nz = self._n_inputs, self._nz
            shift = self._block_of[self._shift]  # the block of the previous plan each block starts in, one step on
            torque = (shift[:, None] * n + np.arange(n)[None, :]).ravel()
            idx = cache[m] = np.concatenate([torque, np.arange(nz, max(m, nz))])
        return idx

    def solver_summary(self) -> dict[str, object]:
        """The run's QP counters (:meth:`Stats.summary`), for the run's report."""
        return self.stats.summary()

    def _within(self, x: np.ndarray, rows: slice) -> bool:
        cx = self._C[rows] @ x
        return bool(np.all(cx >= self._lo[rows] - EPS_ABS) and np.all(cx <= self._hi[rows] + EPS_ABS))

    def _state_rows_ok(self, x: np.ndarray) -> bool:
        """Whether ``x`` meets the rows after the torque rows within :data:`EPS_ABS`."""
        return self._within(x, slice(self._nz, None))

    def _solve(self, g: np.ndarray) -> QPSolution:
        """Unconstrained, then torque-only, then full QP: the first whose solution meets every row."""
        x = self._qp_tau.unconstrained(g)
        if self._unconstrained_ok(x):
            self.stats.unconstrained += 1
            return QPSolution(x, np.zeros(0), 0, "unconstrained", 0.0)
        return self._solve_qp(g)

    def _solve_qp(self, g: np.ndarray) -> QPSolution:
        """The QP stages of :meth:`_solve` (the unconstrained minimiser has failed a row): torque-only, then full."""
        st, nz = self.stats, self._nz
        x0, z0 = self._warm("z_tau")
        sol = self._qp_tau.solve(g, self._C[:nz], self._lo[:nz], self._hi[:nz], x0, z0)
        self._prev["z_tau"] = sol.z
        st.iterations += sol.iterations
        if not sol.ok:  # not converged: the limits hold only through the safety clip; counted, not hidden
            st.fallbacks += 1
        if self._qp_full is None or self._state_rows_ok(sol.x):
            st.torque_qp += 1
            return sol
        x0, z0 = self._warm("z_full")
        full = self._qp_full.solve(g, self._C, self._lo, self._hi, x0, z0)
        st.iterations += full.iterations
        st.full_qp += 1
        if not full.ok and x0 is not None:
            # a warm start can make ProxQP declare a feasible QP infeasible (seen with the viability rows: 4
            # iterations warm, solved in 11 cold): one cold solve before the fallback
            full = self._qp_full.solve(g, self._C, self._lo, self._hi, None, None)
            st.iterations += full.iterations
            st.cold_retries += 1
        if not full.ok:
            st.fallbacks += 1
            return sol
        self._prev["z_full"] = full.z
        return full
