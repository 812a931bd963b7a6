"""The dynamics of a batch of arms (:func:`mmpc.sim.simulate_batch`): batched Pinocchio calls on one model, or one
model per candidate."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from mmpc.errors import ParameterError
from mmpc.robot import Robot

__all__ = ["PerCandidateDynamics", "PooledDynamics", "plant_dynamics"]


class PooledDynamics:
    """One model, batched RNEA/ABA over the columns of (n, B) matrices (in place)."""

    def __init__(self, model: pin.Model, num_threads: int) -> None:
        """``num_threads``: OpenMP threads of the batched calls."""
        self.threads = num_threads
        self.pool = pin.ModelPool(model, num_threads)

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray, out: np.ndarray) -> None:
        """``out`` = RNEA of every (B, n) row [N m]."""
        pin.rneaInParallel(self.threads, self.pool, q.T, v.T, a.T, out.T)

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, out: np.ndarray) -> None:
        """``out`` = ABA of every (B, n) row [rad/s²]."""
        pin.abaInParallel(self.threads, self.pool, q.T, v.T, tau.T, out.T)


class PerCandidateDynamics:
    """One plant model per candidate (perturbed models): B ABA calls per stage, there is no batched form."""

    def __init__(self, models: Sequence[pin.Model]) -> None:
        self.models = list(models)
        self.datas = [m.createData() for m in self.models]

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, out: np.ndarray) -> None:
        """``out`` = ABA of every (B, n) row, each on its candidate's model [rad/s²]."""
        for b, (m, d) in enumerate(zip(self.models, self.datas, strict=True)):
            out[b] = pin.aba(m, d, q[b], v[b], tau[b])


def plant_dynamics(
    robot: Robot, plant: Robot | Sequence[Robot] | None, batch: int, pool: PooledDynamics, num_threads: int
) -> PooledDynamics | PerCandidateDynamics:
    """The plant's dynamics of a batch: ``pool`` (the controller's model), one other model for all candidates, or
    one per candidate.

    Raises:
        ParameterError: a plant model of another size, or not one per candidate.
    """
    if plant is None or plant is robot:
        return pool
    robots = [plant] if isinstance(plant, Robot) else list(plant)
    for r in robots:
        if r.nq != robot.nq or r.nv != robot.nv:
            raise ParameterError(f"plant model has nq={r.nq}, nv={r.nv}; the controller's has {robot.nq}, {robot.nv}")
    if isinstance(plant, Robot):
        return PooledDynamics(plant.model, num_threads)
    if len(robots) != batch:
        raise ParameterError(f"{len(robots)} plant models for {batch} candidates (one each, or one for all)")
    return PerCandidateDynamics([r.model for r in robots])
