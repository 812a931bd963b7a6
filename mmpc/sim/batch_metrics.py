"""What :func:`mmpc.sim.batch.simulate_batch` returns: per-candidate metrics, and the full trajectories when asked."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mmpc.errors import ParameterError

__all__ = ["BatchMetrics", "BatchTrajectory", "TrajectoryRecorder"]


@dataclass(frozen=True)
class BatchTrajectory:
    """Full trajectories (only with ``record=True``): ``t`` (N+1,) [s]; ``q``, ``v``, ``tau`` (N+1, B, n)."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray


@dataclass(frozen=True)
class BatchMetrics:
    """Per-candidate results of :func:`simulate_batch` (B candidates, n joints).

    Attributes:
        q, v: final state (B, n) [rad, rad/s].
        tau_min, tau_max: extrema of the applied torque per joint (B, n) [N m].
        max_abs_tau: max |τ| over joints and time (B,) [N m].
        settling_time: per joint (B, n) [s]; NaN when the joint is outside the band at the last sample.
        sum_e2, sum_edot2: Σ_k e_k², Σ_k ė_k² per joint over the N+1 samples (B, n) [rad², rad²/s²].
        energy: ∫ τᵀτ dt (B,) [N² m² s].
        overshoot: largest excursion beyond the goal in the direction of the step (B, n) [rad].
        final_error: q_goal − q at the end (B, n) [rad].
        diverged: (B,) bool; t_diverged: (B,) [s], NaN when the candidate did not diverge.
        duration: simulated time [s]; dt: step [s].
        trajectory: full trajectories when requested, else None.
    """

    q: np.ndarray
    v: np.ndarray
    tau_min: np.ndarray
    tau_max: np.ndarray
    max_abs_tau: np.ndarray
    settling_time: np.ndarray
    sum_e2: np.ndarray
    sum_edot2: np.ndarray
    energy: np.ndarray
    overshoot: np.ndarray
    final_error: np.ndarray
    diverged: np.ndarray
    t_diverged: np.ndarray
    duration: float
    dt: float
    trajectory: BatchTrajectory | None = None

    @property
    def size(self) -> int:
        return int(self.diverged.size)

    @property
    def fitness(self) -> np.ndarray:
        """Eq. 4.9, δ = Σe² + Σė² summed over the joints (B,); inf for a diverged candidate."""
        f = self.sum_e2.sum(axis=1) + self.sum_edot2.sum(axis=1)
        return np.where(self.diverged, np.inf, f)

    @staticmethod
    def concatenate(parts: Sequence[BatchMetrics]) -> BatchMetrics:
        """Join the metrics of consecutive chunks (trajectories dropped)."""
        if not parts:
            raise ParameterError("no batch results to concatenate")
        fields: dict[str, Any] = {k: np.concatenate([getattr(p, k) for p in parts]) for k in _PER_CANDIDATE}
        return BatchMetrics(**fields, duration=parts[0].duration, dt=parts[0].dt)


_PER_CANDIDATE = "q v tau_min tau_max max_abs_tau settling_time sum_e2 sum_edot2 energy overshoot final_error".split()
_PER_CANDIDATE += ["diverged", "t_diverged"]


class TrajectoryRecorder:
    """Preallocated full trajectories of a batch, filled sample by sample (``simulate_batch(record=True)``)."""

    def __init__(self, rows: int, batch: int, n: int) -> None:
        self.t = np.empty(rows)
        self.q = np.empty((rows, batch, n))
        self.v = np.empty((rows, batch, n))
        self.tau = np.empty((rows, batch, n))

    def row(self, k: int, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> None:
        self.t[k] = t
        self.q[k] = q
        self.v[k] = v
        self.tau[k] = tau

    def result(self) -> BatchTrajectory:
        return BatchTrajectory(self.t, self.q, self.v, self.tau)
