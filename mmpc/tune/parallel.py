"""Evaluate many gain candidates of one tuning problem: in this process, over local cores, or on a Dask cluster.

A :class:`TuningProblem` is everything a worker needs to run the batched closed loop
(:func:`mmpc.sim.batch.simulate_batch`) for a block of candidates: where the robot comes from
(:class:`~mmpc.robot.RobotSource`, picklable), the plant change of a mismatch study, the task (q0, target),
the simulation settings and the settling band. It carries no Pinocchio object, so it pickles in a few hundred
bytes; each worker process rebuilds the robot once and keeps it in :data:`_ROBOTS`, keyed by
(RobotSource, PlantChange), so the URDF is never re-parsed per evaluation.

Evaluators (all callables ``evaluator(kp, kd) -> BatchMetrics`` on (B, n) gains):

* :class:`SerialEvaluator`: one batch in this process;
* :class:`JoblibEvaluator`: the B candidates split into contiguous chunks, one batch per chunk, over joblib's
  loky worker processes (default: all cores);
* :class:`DaskEvaluator`: the same chunks sent to an existing ``distributed`` scheduler (``tcp://HOST:PORT``);
  an unreachable address fails after :data:`SCHEDULER_TIMEOUT` (10 s) with one line.

Each candidate's arithmetic is independent of the rest of its batch, so the three give bit-identical metrics.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Generic, Protocol, TypeVar

import numpy as np

from mmpc.errors import MmpcError, ParameterError
from mmpc.metrics import BandMode
from mmpc.plan.trajectory import Reference
from mmpc.robot import Robot, RobotSource, reload_robot
from mmpc.sim.batch import BatchMetrics, simulate_batch
from mmpc.sim.closed_loop import SimSettings
from mmpc.validate import require

__all__ = [
    "BlockEvaluator",
    "DaskEvaluator",
    "Evaluator",
    "JoblibEvaluator",
    "PlantChange",
    "SerialEvaluator",
    "TuningProblem",
    "chunk_bounds",
    "evaluate_chunk",
    "make_evaluator",
    "robot_for",
]


@dataclass(frozen=True)
class PlantChange:
    """The plant's difference from the controller's model (``[plant]`` of a spec): payload [kg] at the end
    effector, mass/inertia scale per body (or one for all). The default is no change."""

    payload: float = 0.0
    inertia_scale: float | tuple[float, ...] | None = None

    @property
    def is_identity(self) -> bool:
        return self.payload == 0.0 and self.inertia_scale is None

    def apply(self, robot: Robot) -> Robot:
        out = robot
        if self.inertia_scale is not None:
            out = out.with_scaled_inertias(np.asarray(self.inertia_scale, dtype=float))
        if self.payload > 0:
            out = out.with_payload(self.payload)
        return out


@dataclass(frozen=True)
class TuningProblem:
    """One arm, one move, one simulation setting: what every candidate's closed loop shares.

    Attributes:
        source: the robot (rebuilt with :func:`~mmpc.robot.reload_robot` in workers).
        q0: initial configuration (n,) [rad]; v0: initial velocity (n,) [rad/s].
        target: set point q_goal (n,) [rad] or a picklable :class:`~mmpc.plan.Reference`.
        settings: the closed loop's :class:`~mmpc.sim.SimSettings` (dt, duration, integrator, ZOH, saturation).
        plant: plant/model mismatch (default none: the plant is the controller's model).
        band, band_mode: settling band of :func:`mmpc.metrics.settling_time`.
        cost: the predictive cost ("velocity" or "effort") whose (h, ρ) the gains are identified with.
        label: a name for reports.
    """

    source: RobotSource
    q0: np.ndarray
    target: Any  # np.ndarray | Reference (dataclass fields cannot hold a Protocol union cleanly)
    settings: SimSettings
    v0: np.ndarray | None = None
    plant: PlantChange = field(default_factory=PlantChange)
    band: float = 0.05
    band_mode: BandMode = "relative"
    cost: str = "velocity"
    label: str = ""

    @property
    def goal(self) -> np.ndarray:
        if isinstance(self.target, Reference):
            t = max(self.settings.duration, self.target.duration)
            return np.asarray(self.target.sample(t).pos, dtype=float)
        return np.asarray(self.target, dtype=float)

    @property
    def n(self) -> int:
        return int(np.asarray(self.q0).size)


#: Seconds a :class:`DaskEvaluator` waits for its scheduler before it fails with one line.
SCHEDULER_TIMEOUT = 10.0

#: Per-process robot cache: (RobotSource, PlantChange) -> (controller robot, plant robot or None).
_ROBOTS: dict[tuple[RobotSource, PlantChange], tuple[Robot, Robot | None]] = {}


def robot_for(problem: TuningProblem) -> tuple[Robot, Robot | None]:
    """The problem's (controller robot, plant robot or None), built once per process."""
    key = (problem.source, problem.plant)
    hit = _ROBOTS.get(key)
    if hit is None:
        robot = reload_robot(problem.source)
        plant = None if problem.plant.is_identity else problem.plant.apply(robot)
        hit = _ROBOTS[key] = (robot, plant)
    return hit


def evaluate_chunk(problem: TuningProblem, kp: np.ndarray, kd: np.ndarray) -> BatchMetrics:
    """Simulate one block of candidates (the unit of work of every evaluator)."""
    robot, plant = robot_for(problem)
    return simulate_batch(
        robot,
        kp,
        kd,
        problem.q0,
        problem.target,
        problem.settings,
        v0=problem.v0,
        plant=plant,
        band=problem.band,
        band_mode=problem.band_mode,
    )


def chunk_bounds(batch: int, chunks: int) -> list[tuple[int, int]]:
    """Contiguous [start, stop) blocks splitting ``batch`` candidates into at most ``chunks`` near-equal parts."""
    chunks = max(1, min(int(chunks), batch))
    edges = np.linspace(0, batch, chunks + 1).round().astype(int)
    return [(int(a), int(b)) for a, b in itertools.pairwise(edges) if b > a]


def _check_gains(kp: np.ndarray, kd: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    kp, kd = np.atleast_2d(np.asarray(kp, dtype=float)), np.atleast_2d(np.asarray(kd, dtype=float))
    ok = kp.shape == kd.shape and kp.ndim == 2 and kp.shape[1] == n
    require(ok, ParameterError, f"kp {kp.shape} and kd {kd.shape} must both be (B, {n})")
    return kp, kd


class Evaluator(Protocol):
    """``evaluator(kp, kd)`` with (B, n) gains returns the B candidates' :class:`BatchMetrics`."""

    workers: int

    def __call__(self, kp: np.ndarray, kd: np.ndarray) -> BatchMetrics: ...

    def close(self) -> None: ...


class SerialEvaluator:
    """All candidates as one batch in this process."""

    def __init__(self, problem: TuningProblem) -> None:
        self.problem = problem
        self.workers = 1
        robot_for(problem)  # load now, so that a bad robot fails before the first iteration

    def __call__(self, kp: np.ndarray, kd: np.ndarray) -> BatchMetrics:
        kp, kd = _check_gains(kp, kd, self.problem.n)
        return evaluate_chunk(self.problem, kp, kd)

    def close(self) -> None:
        pass


def check_jobs(jobs: object) -> int:
    """joblib's worker count: a non-zero integer (-1 all cores, -2 all but one, ...)."""
    if not isinstance(jobs, int) or isinstance(jobs, bool) or jobs == 0:  # an isinstance test narrows the type
        raise ParameterError(f"--jobs = {jobs!r} must be a non-zero integer (-1: all cores)")
    return jobs


P = TypeVar("P")
R = TypeVar("R")


class BlockEvaluator(Generic[P, R]):
    """``evaluator(items) -> R``: a list of candidates (any picklable items, e.g. spec changes) split into contiguous
    chunks, one per worker, over joblib's loky processes (workers kept between calls); ``jobs = 1`` (or a 1-core
    machine) runs them in this process. ``evaluate(problem, items) -> R`` runs one block (a module-level function:
    it is pickled by name), ``concatenate([R, ...]) -> R`` joins the blocks in order. Each candidate's run must be
    independent of the others (a whole closed-loop run each): every ``jobs`` then gives the same rows bit for bit.

    The base's and the mobile manipulator's tuners (:mod:`mmpc.app.base_tune`, :mod:`mmpc.app.mm_tune`) use it.
    """

    def __init__(
        self, problem: P, evaluate: Callable[[P, list[Any]], R], concatenate: Callable[[list[R]], R], jobs: int = -1
    ) -> None:
        import joblib

        check_jobs(jobs)
        cores = joblib.cpu_count()
        self.workers = jobs if jobs > 0 else max(1, cores + 1 + jobs)
        self.problem = problem
        self.runs = 0  # candidates run so far
        self._evaluate, self._concatenate = evaluate, concatenate
        self._parallel: Any = None
        if self.workers > 1:
            self._parallel = joblib.Parallel(n_jobs=self.workers, backend="loky")
            self._parallel.__enter__()

    def __call__(self, items: list[Any]) -> R:
        self.runs += len(items)
        if self._parallel is None or len(items) < 2:
            return self._evaluate(self.problem, items)
        from joblib import delayed

        blocks = chunk_bounds(len(items), self.workers)
        parts = self._parallel(delayed(self._evaluate)(self.problem, items[a:b]) for a, b in blocks)
        return self._concatenate(list(parts))

    def close(self) -> None:
        if self._parallel is not None:
            self._parallel.__exit__(None, None, None)
            self._parallel = None


class JoblibEvaluator:
    """Chunks of candidates over joblib's loky processes (workers kept between calls).

    Args:
        problem: the tuning problem.
        jobs: worker processes; -1 (default) all cores, -2 all but one, ... (joblib's convention).
        chunks: number of batches per call (default: one per worker).
    """

    def __init__(self, problem: TuningProblem, jobs: int = -1, chunks: int | None = None) -> None:
        import joblib

        check_jobs(jobs)
        cores = joblib.cpu_count()
        self.workers = jobs if jobs > 0 else max(1, cores + 1 + jobs)
        self.chunks = self.workers if chunks is None else int(chunks)
        require(self.chunks >= 1, ParameterError, f"chunks = {chunks!r} must be >= 1")
        self.problem = problem
        robot_for(problem)
        self._parallel = joblib.Parallel(n_jobs=self.workers, backend="loky")
        self._parallel.__enter__()

    def __call__(self, kp: np.ndarray, kd: np.ndarray) -> BatchMetrics:
        from joblib import delayed

        kp, kd = _check_gains(kp, kd, self.problem.n)
        blocks = chunk_bounds(kp.shape[0], self.chunks)
        parts = self._parallel(delayed(evaluate_chunk)(self.problem, kp[a:b], kd[a:b]) for a, b in blocks)
        return BatchMetrics.concatenate(parts)

    def close(self) -> None:
        self._parallel.__exit__(None, None, None)


class DaskEvaluator:
    """Chunks of candidates on an existing Dask ``distributed`` cluster.

    Args:
        problem: the tuning problem (sent once to every worker).
        address: the scheduler, ``tcp://HOST:PORT``; or an existing ``distributed.Client``.
        chunks: batches per call (default: one per worker thread of the cluster).
    """

    def __init__(self, problem: TuningProblem, address: Any, chunks: int | None = None) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise MmpcError("--scheduler needs Dask: pip install 'mmpc[dask]'") from None
        self.problem = problem
        self._own = not isinstance(address, Client)
        if self._own:
            try:
                self.client = Client(address, timeout=f"{SCHEDULER_TIMEOUT:g}s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise MmpcError(
                    f"cannot reach the Dask scheduler at {address} within {SCHEDULER_TIMEOUT:g} s: {exc}"
                ) from None
        else:
            self.client = address
        threads = sum(self.client.nthreads().values())
        if threads < 1:
            raise MmpcError(f"the Dask cluster at {self.client.scheduler.address} has no workers")
        self.workers = threads
        self.chunks = threads if chunks is None else int(chunks)
        self._problem = self.client.scatter(problem, broadcast=True)

    def __call__(self, kp: np.ndarray, kd: np.ndarray) -> BatchMetrics:
        kp, kd = _check_gains(kp, kd, self.problem.n)
        blocks = chunk_bounds(kp.shape[0], self.chunks)
        futures = [self.client.submit(evaluate_chunk, self._problem, kp[a:b], kd[a:b], pure=False) for a, b in blocks]
        return BatchMetrics.concatenate(self.client.gather(futures))

    def close(self) -> None:
        if self._own:
            self.client.close()


def make_evaluator(problem: TuningProblem, jobs: int = -1, scheduler: Any = None) -> Evaluator:
    """Dask when ``scheduler`` is given; else serial for ``jobs == 1`` (or a 1-core machine); else joblib."""
    if scheduler is not None:
        return DaskEvaluator(problem, scheduler)
    import joblib

    if jobs == 1 or (jobs < 0 and joblib.cpu_count() + 1 + jobs <= 1):
        return SerialEvaluator(problem)
    return JoblibEvaluator(problem, jobs)
