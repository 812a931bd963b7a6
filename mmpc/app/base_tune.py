"""Batched tuning of a differential-drive base (``mmpc tune BASE_SPEC``): the ω0 sweep and COPSO of its gains.

A batch of candidates is a list of ``[controller]`` changes (the sweep: ``omega0`` and ``zeta``; COPSO: ``kp`` and
``kd`` per output of C, the other gain pairs cleared). Each candidate is one whole run of the spec's base task with
its ``[controller]`` changed — the controller built by the registry, the closed loop of
:func:`mmpc.app.tasks.base.simulate_base`, i.e. one call of the kernel's tracking loop
(``mmpc_base_track_run``, mmpc/native/base_track.hpp) when the controller and the plant offer it — so a candidate's
recording is the one ``mmpc run`` gives for the spec with those gains, bit for bit (tests/test_base_tune.py).
The batch is split into contiguous chunks over joblib's loky processes (:class:`BaseEvaluator`); each worker loads
the spec once (:func:`task_for`, keyed by the picklable :class:`BaseTuningProblem`).

Per candidate (:class:`BaseCandidates`): the gains the controller used, the wheel torque extrema (``tau_min``,
``tau_max`` of ``mmpc run``'s metrics), the tracking settling time per output (``tracking_settling_time``: the
thesis's T_r±5% read on the tracking error while the reference moves), and the fitness — eq. 4.9 carried to the
base's outputs, the counterpart the thesis gives as eq. 4.10: δ = Σ‖e‖² + Σ‖ė‖² over the recorded samples,
e = y_ref − y of C [m], ė = ẏ_ref − ẏ [m/s] with ẏ = Γ(q) η (eq. 3.31).

COPSO (:func:`tune_base`) searches (kp_x, kp_y, kd_x, kd_y) (or one pair for both outputs) with Deb's rules
(:func:`mmpc.tune.pso.copso`); the violation sums max(0, max|τ_i|/τ_max − 1) over the two wheels,
max(0, T_j/T_max − 1) over the two outputs (an output that has not settled counting T_j = t_end × max(1,
|e_end|/band), t_end the end of the moving window) and the identifiability of the gains (as the arm's:
kd² ≥ 2 kp for the "velocity" cost, ≤ for "effort"). A candidate whose gains are no law of the spec's kind
(fl-mpc off its cost's domain) is not run: fitness inf, its identifiability violation.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mmpc.app.controllers import keys as ck
from mmpc.app.plant_engine import base_plant
from mmpc.app.spec import load_spec
from mmpc.app.tasks.base import (
    BaseTask,
    base_task,
    build_base_controller,
    controller_io,
    initial_state,
    n_wheels,
    simulate_base,
    tracking_settling,
)
from mmpc.base import DiffDriveModel
from mmpc.control.gains import COSTS, Horizon
from mmpc.control.io_linearization import IOLinearization
from mmpc.errors import DivergenceError, ParameterError
from mmpc.sim.base_batch import ClosedFormBatch
from mmpc.sim.recording import Recording
from mmpc.tune.parallel import BlockEvaluator, check_jobs
from mmpc.tune.pso import ArmConstraints, Evaluation, GainBounds, PSOResult, PSOSettings, copso

__all__ = [
    "BaseCandidates",
    "BaseEvaluator",
    "BaseTuning",
    "BaseTuningProblem",
    "CandidateRows",
    "base_evaluation",
    "candidate_metrics",
    "closed_form_batch",
    "evaluate_base",
    "gain_changes",
    "output_velocities",
    "task_for",
    "tune_base",
    "tune_outputs",
]


@dataclass(frozen=True)
class BaseTuningProblem:
    """A base-task spec to tune: its file, its ``--set`` overrides and the run's duration (None: the spec's).

    ``closed_form``: run the candidates as one batch on the base's closed-form dynamics
    (:class:`mmpc.sim.base_batch.ClosedFormBatch`: equal to whole Pinocchio runs to round-off, ~30x cheaper) when
    the task offers it; ``False``, or a task without it: each candidate is a whole run of the spec (``mmpc run``'s
    numbers bit for bit). Picklable (a path and strings): each worker process loads the spec once
    (:func:`task_for`).
    """

    spec: str
    sets: tuple[str, ...] = ()
    duration: float | None = None
    label: str = ""
    closed_form: bool = True


_TASKS: dict[BaseTuningProblem, BaseTask] = {}
_BATCHES: dict[BaseTuningProblem, tuple[ClosedFormBatch | None, Any]] = {}


def task_for(problem: BaseTuningProblem) -> BaseTask:
    """The problem's :class:`~mmpc.app.tasks.base.BaseTask` (its duration replaced), built once per process."""
    hit = _TASKS.get(problem)
    if hit is None:
        task = base_task(load_spec(Path(problem.spec), list(problem.sets)))
        if problem.duration is not None:
            settings = dataclasses.replace(task.settings, duration=float(problem.duration))
            task = dataclasses.replace(task, settings=settings)
        hit = _TASKS[problem] = task
    return hit


class CandidateRows:
    """Rows of a frozen dataclass of per-candidate arrays (first axis: the candidate): size, join, one row."""

    fitness: np.ndarray

    @property
    def size(self) -> int:
        return int(self.fitness.size)

    @classmethod
    def concatenate(cls, parts: list[Any]) -> Any:
        names = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
        return cls(**{n: np.concatenate([getattr(p, n) for p in parts]) for n in names})

    def row(self, i: int) -> Any:
        names = [f.name for f in dataclasses.fields(self)]  # type: ignore[arg-type]
        return type(self)(**{n: getattr(self, n)[i : i + 1] for n in names})


@dataclass(frozen=True)
class BaseCandidates(CandidateRows):
    """Metrics of B candidate runs (rows). NaN rows: diverged, or not run (``ran`` False)."""

    kp: np.ndarray  # (B, 2) [1/s²], the gains the controller used
    kd: np.ndarray  # (B, 2) [1/s]
    tau_max: np.ndarray  # (B, 2) [N m], wheels [R, L]
    tau_min: np.ndarray  # (B, 2) [N m]
    settling_time: np.ndarray  # (B, 2) [s], tracking settling per output of C (NaN: not settled)
    final_error: np.ndarray  # (B, 2) [m], |e| at the end of the moving window
    window_end: np.ndarray  # (B,) [s], the last sample of the moving window
    fitness: np.ndarray  # (B,) Σ‖e‖² + Σ‖ė‖²
    diverged: np.ndarray  # (B,) bool
    ran: np.ndarray  # (B,) bool


def output_velocities(io: Any, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """ẏ = Γ(q) η of C on every row (N, 2) [m/s]: vectorized for the differential drive's closed form (eq. 3.31:
    ẏ = Rot(θ) (v − θ̇ y_c^a, θ̇ x_c^a), v and θ̇ linear in the wheel rates), equal to
    :meth:`~mmpc.control.io_linearization.IOLinearization.output_velocity` row by row to round-off; else that
    method on each row."""
    base = getattr(io, "base", None)
    # a subclass keeps the closed form unless it overrides a method the closed form replaces
    if (
        isinstance(io, IOLinearization)
        and type(io).output_velocity is IOLinearization.output_velocity
        and isinstance(base, DiffDriveModel)
        and type(base).unicycle_velocity is DiffDriveModel.unicycle_velocity
    ):
        (v0, w0), (v1, w1) = base.unicycle_velocity(np.array([1.0, 0.0])), base.unicycle_velocity(np.array([0.0, 1.0]))
        er, el = eta[:, 0], eta[:, 1]
        fwd, thd = v0 * er + v1 * el, w0 * er + w1 * el
        bx, by = fwd - thd * io.y_ca, thd * io.x_ca
        th = q[:, base.geometry.yaw_q_index]
        c, s = np.cos(th), np.sin(th)
        return np.column_stack([c * bx - s * by, s * bx + c * by])
    return np.array([io.output_velocity(a, b) for a, b in zip(q, eta, strict=True)]).reshape(len(q), 2)


def candidate_metrics(task: BaseTask, rec: Recording, io: Any) -> dict[str, Any]:
    """One run's tuning metrics (the module docstring): torques, tracking settling, fitness."""
    wheels = rec.tau[:, : n_wheels(task.plant)]
    err = rec.y_ref - rec.y
    yd = output_velocities(io, rec.q, rec.w)
    derr = rec.v_ref - yd
    moving = rec.t < task.reference.duration
    if moving.sum() < 2:
        moving = np.ones(rec.t.size, dtype=bool)
    settle = tracking_settling(rec.t[moving], err[moving], task.band, task.band_mode)
    last = np.flatnonzero(moving)[-1]
    return {
        "tau_max": wheels.max(axis=0),
        "tau_min": wheels.min(axis=0),
        "settling_time": np.array([np.nan if s is None else s for s in settle]),
        "final_error": np.abs(err[last]),
        "window_end": float(rec.t[last]),
        "fitness": float(np.sum(err * err) + np.sum(derr * derr)),
    }


def _nan_row() -> dict[str, Any]:
    nan2 = np.full(2, np.nan)
    return {
        "tau_max": nan2,
        "tau_min": nan2,
        "settling_time": nan2,
        "final_error": nan2,
        "window_end": np.nan,
        "fitness": np.inf,
    }


def closed_form_batch(problem: BaseTuningProblem, controller: Any) -> ClosedFormBatch | None:
    """The problem's closed-form batch runner (built once per process with the first candidate's controller), or
    ``None``: ``problem.closed_form`` is off, or the task does not offer it (:class:`ClosedFormBatch`)."""
    if not problem.closed_form:
        return None
    hit = _BATCHES.get(problem)
    if hit is None:
        task = task_for(problem)
        batch = ClosedFormBatch.create(base_plant(task.spec, task.plant), controller, task.settings)
        terms = controller.tracking_terms() if batch is not None else None
        hit = _BATCHES[problem] = (batch, terms)
    return hit[0]


def _same_but_gains(a: Any, b: Any) -> bool:
    """Two controllers' tracking terms differ in their gains only (the batch's constants are the first's)."""
    return (
        a.base is b.base
        and a.point == b.point
        and a.feedforward == b.feedforward
        and np.array_equal(a.ff, b.ff)
        and all(np.array_equal(x, y) for x, y in zip(a.line[:2], b.line[:2], strict=True))
        and a.line[2:] == b.line[2:]
    )


def _evaluate_closed_form(problem: BaseTuningProblem, task: BaseTask, builts: list[Any]) -> BaseCandidates | None:
    """The block's candidates as one closed-form batch, or ``None`` when it does not apply."""
    if not builts:
        return None
    batch = closed_form_batch(problem, builts[0].controller)
    if batch is None:
        return None
    first = _BATCHES[problem][1]
    terms = [b.controller.tracking_terms() for b in builts]
    if any(t is None or not _same_but_gains(first, t) for t in terms):
        return None
    q0, eta0 = initial_state(controller_io(task, builts[0].controller), task.p_start, task.theta0)
    kp, kd = (np.array([getattr(t, n) for t in terms], dtype=float) for n in ("kp", "kd"))
    r = batch.run(q0, eta0, kp, kd, task.reference.duration, task.band, task.band_mode == "relative")
    return BaseCandidates(
        kp=np.array([b.report.kp for b in builts], dtype=float),
        kd=np.array([b.report.kd for b in builts], dtype=float),
        tau_max=r.tau_max,
        tau_min=r.tau_min,
        settling_time=r.settling_time,
        final_error=r.final_error,
        window_end=r.window_end,
        fitness=r.fitness,
        diverged=r.diverged,
        ran=np.ones(len(builts), dtype=bool),
    )


def evaluate_base(problem: BaseTuningProblem, changes: list[dict[str, Any]]) -> BaseCandidates:
    """Run every candidate (``[controller]`` changes) of one block in this process: one closed-form batch when
    the problem allows it (:func:`closed_form_batch`), else a whole run each."""
    task = task_for(problem)
    section = task.spec.controller
    builts = [
        build_base_controller(task, dataclasses.replace(section, config=dataclasses.replace(section.config, **c)))
        for c in changes
    ]
    batched = _evaluate_closed_form(problem, task, builts)
    if batched is not None:
        return batched
    rows: list[dict[str, Any]] = []
    for built in builts:
        row: dict[str, Any] = {"kp": np.asarray(built.report.kp, float), "kd": np.asarray(built.report.kd, float)}
        try:
            rec = simulate_base(task, built.controller)
        except DivergenceError:
            row.update(_nan_row(), diverged=True, ran=True)
        else:
            row.update(candidate_metrics(task, rec, controller_io(task, built.controller)), diverged=False, ran=True)
        rows.append(row)
    names = [f.name for f in dataclasses.fields(BaseCandidates)]
    if not rows:
        empty2 = np.empty((0, 2))
        return BaseCandidates(
            **{
                n: empty2 if n in ("kp", "kd", "tau_max", "tau_min", "settling_time", "final_error") else np.empty(0)
                for n in names
            }
        )
    return BaseCandidates(**{n: np.array([r[n] for r in rows]) for n in names})


class BaseEvaluator(BlockEvaluator[BaseTuningProblem, BaseCandidates]):
    """``evaluator(changes) -> BaseCandidates``: the candidates in contiguous chunks, one per worker, over joblib's
    loky processes (:class:`mmpc.tune.parallel.BlockEvaluator`); ``jobs = 1`` (or a 1-core machine) runs them in
    this process. Each candidate's run is independent of the others, so every ``jobs`` gives the same metrics bit
    for bit."""

    def __init__(self, problem: BaseTuningProblem, jobs: int = -1) -> None:
        check_jobs(jobs)
        task_for(problem)  # a bad spec fails here, before the first batch
        super().__init__(problem, evaluate_base, BaseCandidates.concatenate, jobs)


def gain_changes(config: Any, kp: np.ndarray, kd: np.ndarray) -> dict[str, Any]:
    """The ``[controller]`` change that sets these gains (2,) of the outputs: kp, kd given, other pairs cleared."""
    names = {f.name for f in dataclasses.fields(config)}
    if not {"kp", "kd"} <= names:
        raise ParameterError(f"COPSO sets kp and kd: the controller's config {type(config).__name__} has none")
    change: dict[str, Any] = {"kp": tuple(float(x) for x in kp), "kd": tuple(float(x) for x in kd)}
    for other in ("omega0", "zeta", "h", "rho"):
        if other in names:
            change[other] = None
    return change


def base_evaluation(
    m: BaseCandidates,
    kp: np.ndarray,
    kd: np.ndarray,
    cost: str | None,
    constraints: ArmConstraints,
    tolerance: np.ndarray,
) -> Evaluation:
    """Fitness and total normalised violation of each candidate (module docstring); ``cost`` None: no
    identifiability term (a law without a predictive form); ``tolerance`` (2,) [m]: the band an unsettled
    output's error is counted against."""
    g = np.zeros(m.size)
    if constraints.tau_max is not None:
        peak = np.maximum(np.abs(m.tau_min), np.abs(m.tau_max))
        g += np.maximum(peak / np.asarray(constraints.tau_max, dtype=float) - 1.0, 0.0).sum(axis=1)
    if constraints.settling_max is not None:
        unsettled = m.window_end[:, None] * np.maximum(1.0, m.final_error / np.asarray(tolerance, dtype=float))
        ts = np.where(np.isnan(m.settling_time), unsettled, m.settling_time)
        g += np.maximum(ts / constraints.settling_max - 1.0, 0.0).sum(axis=1)
    if constraints.identifiable and cost is not None:
        g += _identifiability(kp, kd, cost)
    g = np.where(m.ran & ~m.diverged, np.nan_to_num(g, nan=np.inf), np.inf)
    if cost is not None and constraints.identifiable:  # not run: ranked by how far off the cost's domain
        g = np.where(m.ran, g, _identifiability(kp, kd, cost) + 1.0)
    return Evaluation(np.where(m.ran & ~m.diverged, m.fitness, np.inf), g)


def _identifiability(kp: np.ndarray, kd: np.ndarray, cost: str) -> np.ndarray:
    ratio = kd * kd / (2.0 * kp)
    return (np.maximum(1.0 - ratio, 0.0) if cost == "velocity" else np.maximum(ratio - 1.0, 0.0)).sum(axis=1)


@dataclass(frozen=True)
class BaseTuning:
    """COPSO's answer for the base (the gains per output of C) or a part of the mobile manipulator (its law's
    outputs): the gains, their (h, ρ), the best run's metrics, the history."""

    kp: np.ndarray
    kd: np.ndarray
    horizons: list[Horizon | None]
    cost: str | None
    metrics: Any  # the best candidate's run (size 1): BaseCandidates, or mmpc.app.mm_tune.MMCandidates
    pso: PSOResult
    constraints: ArmConstraints
    seed: int

    def margins(self) -> dict[str, list[float] | None]:
        """tau_max − max|τ_i| [N m] per actuator and settling_max − T_j [s] per output (positive: satisfied)."""
        m, c = self.metrics, self.constraints
        peak = np.maximum(np.abs(m.tau_min[0]), np.abs(m.tau_max[0]))
        return {
            "tau": None if c.tau_max is None else (np.asarray(c.tau_max, dtype=float) - peak).tolist(),
            "settling": None if c.settling_max is None else (c.settling_max - m.settling_time[0]).tolist(),
        }


def tune_base(
    problem: BaseTuningProblem,
    evaluator: BaseEvaluator,
    bounds: GainBounds | None = None,
    constraints: ArmConstraints | None = None,
    settings: PSOSettings | None = None,
    seed: int = 0,
    *,
    per_output: bool = True,
    progress: bool = False,
    checkpoint: str | Path | None = None,
) -> BaseTuning:
    """COPSO over (kp, kd) of the two outputs of C (``per_output``) or one pair for both, on the base task.

    ``bounds``, ``constraints``, ``settings``: default :class:`GainBounds`, :class:`ArmConstraints` (none but
    identifiability), :class:`PSOSettings` (100 x 50); ``checkpoint``: as :func:`mmpc.tune.pso.copso`'s.
    """
    task = task_for(problem)
    # the band of the unsettled count: the absolute band (metres), or band x the step of C (relative) — a scale
    # for ranking infeasible candidates only
    step = np.abs(task.p_goal - task.p_start)
    tol = np.maximum(task.band * step if task.band_mode == "relative" else np.full(2, task.band), 1e-12)
    constraints = ArmConstraints() if constraints is None else constraints
    bounds = GainBounds() if bounds is None else bounds
    # a checkpoint resumes only the same problem: the spec's text (not only its path), overrides, box, constraints
    key = repr((problem, Path(problem.spec).read_text(), constraints, per_output, bounds))
    return tune_outputs(
        task.spec.controller.config,
        2,
        lambda m: tol,
        evaluator,
        key,
        bounds,
        constraints,
        settings,
        seed,
        per_output=per_output,
        progress=progress,
        checkpoint=checkpoint,
    )


def tune_outputs(
    config: Any,
    n: int,
    tolerance: Any,
    evaluator: Any,
    key: str,
    bounds: GainBounds | None = None,
    constraints: ArmConstraints | None = None,
    settings: PSOSettings | None = None,
    seed: int = 0,
    *,
    per_output: bool = True,
    progress: bool = False,
    checkpoint: str | Path | None = None,
) -> BaseTuning:
    """COPSO over (kp, kd) of a law's ``n`` outputs (``per_output``) or one pair for all, each candidate a
    ``[section]`` change (:func:`gain_changes` of ``config``) run by ``evaluator(changes) -> rows`` (rows with
    :class:`BaseCandidates`'s metric fields); Deb's rules on :func:`base_evaluation`. ``tolerance(rows)``: the
    band (n,) or (B, n) an unsettled output's final error is counted against; ``key``: what a checkpoint must
    match. The base's (:func:`tune_base`) and the mobile manipulator's (:func:`mmpc.app.mm_tune.tune_mm`) COPSO.
    """
    bounds = GainBounds() if bounds is None else bounds
    constraints = ArmConstraints() if constraints is None else constraints
    settings = PSOSettings() if settings is None else settings
    cost = getattr(config, "cost", None)
    if cost is not None and cost not in COSTS:
        raise ParameterError(f"cost = {cost!r} is not one of {COSTS}")
    predictive = {"omega0", "h"} <= {f.name for f in dataclasses.fields(config)}  # fl-mpc: gains must be a law
    d = n if per_output else 1
    lower = np.r_[np.full(d, bounds.kp_min), np.full(d, bounds.kd_min)]
    upper = np.r_[np.full(d, bounds.kp_max), np.full(d, bounds.kd_max)]

    def gains(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        kp, kd = x[:, :d], x[:, d:]
        if not per_output:
            kp, kd = np.repeat(kp, n, axis=1), np.repeat(kd, n, axis=1)
        return np.ascontiguousarray(kp), np.ascontiguousarray(kd)

    def runnable(kp: np.ndarray, kd: np.ndarray) -> np.ndarray:
        if not predictive or cost is None:
            return np.ones(kp.shape[0], dtype=bool)
        return np.array([all(h is not None for h in ck.horizons_of(a, b, cost)) for a, b in zip(kp, kd, strict=True)])

    def evaluate(x: np.ndarray) -> Evaluation:
        kp, kd = gains(x)
        ok = runnable(kp, kd)
        idx = np.flatnonzero(ok)
        got = evaluator([gain_changes(config, kp[i], kd[i]) for i in idx])
        m = _scatter(got, idx, kp, kd)
        return base_evaluation(m, kp, kd, cost if predictive else None, constraints, tolerance(m))

    result = copso(evaluate, lower, upper, settings, seed, progress=progress, checkpoint=checkpoint, checkpoint_key=key)
    kp, kd = gains(result.x[None, :])
    best = (
        evaluator([gain_changes(config, kp[0], kd[0])])
        if runnable(kp, kd)[0]
        else _scatter(evaluator([]), np.empty(0, int), kp, kd)
    )
    horizons: list[Horizon | None] = ck.horizons_of(kp[0], kd[0], cost) if cost is not None else [None] * n
    return BaseTuning(kp[0], kd[0], horizons, cost, best, result, constraints, seed)


def _scatter(got: Any, idx: np.ndarray, kp: np.ndarray, kd: np.ndarray) -> Any:
    """The B candidates' metrics with the run ones (``idx``) from ``got`` and the rest not run."""
    b = kp.shape[0]
    out: dict[str, Any] = {}
    for f in dataclasses.fields(got):
        part = getattr(got, f.name)
        if f.name in ("kp", "kd"):
            full = (kp if f.name == "kp" else kd).astype(float).copy()
        elif f.name in ("diverged", "ran"):
            full = np.zeros(b, dtype=bool)
        elif f.name == "fitness":
            full = np.full(b, math.inf)
        else:
            full = np.full((b, *part.shape[1:]), np.nan)
        if idx.size:
            full[idx] = part
        out[f.name] = full
    return type(got)(**out)
