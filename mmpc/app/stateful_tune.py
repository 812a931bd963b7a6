"""``mmpc tune`` of the controller kinds with state (``fl-mpci``, ``fl-dob``, ``fl-adaptive``; issue #18).

The batched simulator (:func:`mmpc.sim.batch.simulate_batch`) runs a PD law on many candidates at once; a
controller with state (an integral, an observer, adapted parameters) cannot share it. Here each candidate
(kp, kd) of the sweep or of COPSO becomes the spec's ``[controller]`` with its gains replaced
(:func:`candidate_change`), built **fresh** by the registry (so its state starts from its reset, never from the
previous candidate's run) and run in the simulator's general loop on the spec's plant — the run ``mmpc run``
makes for the spec with those gains, bit for bit (tests/test_stateful_tune.py). Its metrics are those
:class:`~mmpc.sim.BatchMetrics` defines (:func:`recording_metrics`), so the sweep and COPSO use them unchanged.

How a candidate's (kp, kd) per joint becomes the kind's keys, by the keys its config has (a capability, not a kind
name):

* ``kp`` and ``kd`` (``fl-dob``: the thesis law of its outer loop): set, the other gain pairs cleared (gains that
  are no predictive law of the config's ``cost``, eq. 4.11, are not run);
* ``h`` and ``rho`` (``fl-mpci``): the (h, ρ) of the thesis's law with these gains (eq. 4.11, cost "velocity",
  :func:`~mmpc.control.gains.horizon_from_gains`); σ and the integral band stay the spec's, so the integral law
  is the one that extends the thesis law (kp, kd) — its own kp, kd, ki follow from (h, ρ, σ);
* ``lam`` and ``k_s`` (``fl-adaptive``): its nominal loop is ë + (Λ + k_s) ė + Λ k_s e = 0, so Λ and k_s are the
  roots of x² − kd x + kp (Λ the smaller), real when kd² >= 4 kp (ζ >= 1).

A candidate with no such keys' values (gains off the cost's domain, ζ < 1 for ``fl-adaptive``) is not run: it is
reported as diverged (infinite fitness), as the batched path reports a diverged candidate.

Candidates are split into contiguous chunks over joblib's loky processes (:class:`StatefulEvaluator`); each worker
loads the spec once (:func:`task_for`). Each candidate's run is independent, so every ``jobs`` gives the same
metrics.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mmpc.app.controllers.keys import horizons_of
from mmpc.app.spec import Spec, load_spec
from mmpc.control.gains import horizon_from_gains
from mmpc.errors import DivergenceError, MmpcError, ParameterError
from mmpc.metrics import relative_tolerance
from mmpc.plan.trajectory import Reference
from mmpc.sim.batch_metrics import BatchMetrics
from mmpc.sim.recording import Recording
from mmpc.tune.parallel import check_jobs, chunk_bounds

__all__ = [
    "StatefulEvaluator",
    "StatefulTuningProblem",
    "candidate_change",
    "evaluate_stateful",
    "has_gain_keys",
    "is_stateful",
    "recording_metrics",
    "task_for",
]

_OTHER_PAIRS = ("omega0", "zeta", "h", "rho", "kp", "kd", "lam", "k_s")


def is_stateful(spec: Spec) -> bool:
    """Whether the spec's controller kind has no plain law (``law`` of its registration) the batched simulator
    runs, i.e. it is tuned here."""
    return spec.controller.registration.law is None


def _names(config: Any) -> set[str]:
    return {f.name for f in dataclasses.fields(config)}


def has_gain_keys(config: Any) -> bool:
    """Whether a candidate's gains can be set in this config (one of the key pairs of :func:`candidate_change`)."""
    names = _names(config) if dataclasses.is_dataclass(config) else set()
    return any(pair <= names for pair in ({"kp", "kd"}, {"h", "rho"}, {"lam", "k_s"}))


def candidate_change(config: Any, kp: np.ndarray, kd: np.ndarray, where: str) -> dict[str, Any] | None:
    """The ``[controller]`` change giving a config these gains (n,) per joint (module docstring); None when the
    gains are no law of the config's keys.

    Raises:
        ParameterError: the config has none of the key pairs kp+kd, h+rho, lam+k_s (naming ``where``).
    """
    names = _names(config)
    kp, kd = np.asarray(kp, dtype=float), np.asarray(kd, dtype=float)
    change: dict[str, Any] = {k: None for k in _OTHER_PAIRS if k in names}
    if {"kp", "kd"} <= names:
        cost = getattr(config, "cost", None)  # a predictive outer law: the gains must be one of its cost (eq. 4.11)
        if cost is not None and any(h is None for h in horizons_of(kp, kd, cost)):
            return None
        change.update(kp=tuple(kp.tolist()), kd=tuple(kd.tolist()))
    elif {"h", "rho"} <= names:
        try:
            hz = [horizon_from_gains(float(a), float(b), "velocity") for a, b in zip(kp, kd, strict=True)]
        except MmpcError:
            return None
        change.update(h=tuple(x.h for x in hz), rho=tuple(x.rho for x in hz))
    elif {"lam", "k_s"} <= names:
        disc = kd * kd - 4.0 * kp
        # ζ = 1 (Λ = k_s) computed from ω0 and ζ lands a few ulps either side of kd² = 4 kp: that is the double root
        if np.any(disc < -1e-9 * kd * kd) or np.any(kp <= 0.0) or np.any(kd <= 0.0):
            return None
        root = np.sqrt(np.maximum(disc, 0.0))
        change.update(lam=tuple(((kd - root) / 2.0).tolist()), k_s=tuple(((kd + root) / 2.0).tolist()))
    else:
        raise ParameterError(
            f"{where}: mmpc tune sets a candidate's gains through kp+kd, h+rho or lam+k_s; "
            f"the controller's config {type(config).__name__} has none of them"
        )
    return change


@dataclass(frozen=True)
class StatefulTuningProblem:
    """A joint-task spec to tune with fresh controllers: its file and ``--set`` overrides (picklable)."""

    spec: str
    sets: tuple[str, ...] = ()


_TASKS: dict[StatefulTuningProblem, Any] = {}


def task_for(problem: StatefulTuningProblem) -> Any:
    """The problem's :class:`~mmpc.app.tasks.joint.JointTask`, built once per process."""
    from mmpc.app.tasks.joint import joint_task

    hit = _TASKS.get(problem)
    if hit is None:
        hit = _TASKS[problem] = joint_task(load_spec(Path(problem.spec), list(problem.sets)), what="tuning")
    return hit


def recording_metrics(rec: Recording, target: Any, q_goal: np.ndarray, band: float, band_mode: str) -> dict[str, Any]:
    """One run's :class:`~mmpc.sim.BatchMetrics` fields (rows of one candidate) from its recording at every step,
    with the batched simulator's definitions: e = q_ref − q and ė = q̇_ref − q̇ summed squared over the samples in
    order (against q_goal for a set point), settling from q_goal − q (the last exit from the band, NaN when outside
    at the end), overshoot beyond q_goal in the step's direction, the applied torque's extrema and ∫ τᵀτ dt
    (trapezoidal)."""
    t, q, v, tau = rec.t, rec.q, rec.w, rec.tau
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    eg = q_goal - q
    if isinstance(target, Reference):
        s = target.sample_many(t)
        e, ed = s.pos - q, s.vel - v
    else:
        e, ed = eg, -v
    step = q_goal - q[0]
    tol = relative_tolerance(step, band) if band_mode == "relative" else np.full(q.shape[1], float(band))
    outside = np.abs(eg) > tol
    last = np.where(outside.any(axis=0), q.shape[0] - 1 - np.argmax(outside[::-1], axis=0), -1)
    settling = np.where(last < 0, 0.0, (last + 1) * dt)
    settling = np.where(last >= q.shape[0] - 1, np.nan, settling)
    power = np.cumsum(tau * tau, axis=1)[:, -1]
    return {
        "q": q[-1],
        "v": v[-1],
        "tau_min": tau.min(axis=0),
        "tau_max": tau.max(axis=0),
        "max_abs_tau": float(np.abs(tau).max()),
        "settling_time": settling,
        "sum_e2": np.cumsum(e * e, axis=0)[-1],
        "sum_edot2": np.cumsum(ed * ed, axis=0)[-1],
        "energy": dt * (np.cumsum(power)[-1] - 0.5 * power[0] - 0.5 * power[-1]),
        "overshoot": np.maximum((eg * -np.sign(step)).max(axis=0), 0.0),
        "final_error": eg[-1],
        "diverged": False,
        "t_diverged": math.nan,
    }


def _nan_row(n: int, t_div: float) -> dict[str, Any]:
    nan = np.full(n, np.nan)
    keys = ("q", "v", "tau_min", "tau_max", "settling_time", "sum_e2", "sum_edot2", "overshoot", "final_error")
    return {
        **{k: nan for k in keys},
        "max_abs_tau": math.nan,
        "energy": math.nan,
        "diverged": True,
        "t_diverged": t_div,
    }


def evaluate_stateful(problem: StatefulTuningProblem, kp: np.ndarray, kd: np.ndarray) -> BatchMetrics:
    """Run the candidates (B, n) of one block in this process, each with a freshly built controller."""
    from mmpc.app.tasks.joint import build_controller, simulate_joint

    task = task_for(problem)
    section = task.spec.controller
    where = task.where("controller")
    settings = dataclasses.replace(task.settings, record_every=1)
    run_task = dataclasses.replace(task, settings=settings)
    target = task.reference if task.spec.task.reference != "step" else task.q_goal
    kp, kd = np.atleast_2d(np.asarray(kp, dtype=float)), np.atleast_2d(np.asarray(kd, dtype=float))
    rows: list[dict[str, Any]] = []
    for a, b in zip(kp, kd, strict=True):
        change = candidate_change(section.config, a, b, where)
        if change is None:
            rows.append(_nan_row(task.n, math.nan))
            continue
        config = dataclasses.replace(section.config, **change)
        controller = build_controller(run_task, dataclasses.replace(section, config=config)).controller
        try:
            rec = simulate_joint(run_task, controller)
        except DivergenceError as exc:
            r = exc.recording
            rows.append(_nan_row(task.n, float(r.t[-1]) if isinstance(r, Recording) and len(r) else math.nan))
            continue
        rows.append(recording_metrics(rec, target, task.q_goal, task.band, task.band_mode))
    b, n = len(rows), task.n

    def col(key: str, shape: tuple[int, ...]) -> np.ndarray:
        return np.array([r[key] for r in rows], dtype=float).reshape(shape)

    return BatchMetrics(
        q=col("q", (b, n)),
        v=col("v", (b, n)),
        tau_min=col("tau_min", (b, n)),
        tau_max=col("tau_max", (b, n)),
        max_abs_tau=col("max_abs_tau", (b,)),
        settling_time=col("settling_time", (b, n)),
        sum_e2=col("sum_e2", (b, n)),
        sum_edot2=col("sum_edot2", (b, n)),
        energy=col("energy", (b,)),
        overshoot=col("overshoot", (b, n)),
        final_error=col("final_error", (b, n)),
        diverged=np.array([r["diverged"] for r in rows], dtype=bool).reshape(b),
        t_diverged=col("t_diverged", (b,)),
        duration=settings.n_steps * settings.dt,
        dt=settings.dt,
    )


class StatefulEvaluator:
    """``evaluator(kp, kd) -> BatchMetrics`` for the stateful kinds: contiguous chunks of candidates, one per
    worker, over joblib's loky processes (kept between calls); ``jobs = 1`` runs them in this process."""

    def __init__(self, problem: StatefulTuningProblem, jobs: int = -1) -> None:
        import joblib

        check_jobs(jobs)
        self.workers = jobs if jobs > 0 else max(1, joblib.cpu_count() + 1 + jobs)
        self.problem = problem
        task_for(problem)  # a bad spec fails here, before the first batch
        self._parallel: Any = None
        if self.workers > 1:
            self._parallel = joblib.Parallel(n_jobs=self.workers, backend="loky")
            self._parallel.__enter__()

    def __call__(self, kp: np.ndarray, kd: np.ndarray) -> BatchMetrics:
        kp, kd = np.atleast_2d(np.asarray(kp, dtype=float)), np.atleast_2d(np.asarray(kd, dtype=float))
        if self._parallel is None or kp.shape[0] < 2:
            return evaluate_stateful(self.problem, kp, kd)
        from joblib import delayed

        blocks = chunk_bounds(kp.shape[0], self.workers)
        parts = self._parallel(delayed(evaluate_stateful)(self.problem, kp[a:b], kd[a:b]) for a, b in blocks)
        return BatchMetrics.concatenate(list(parts))

    def close(self) -> None:
        if self._parallel is not None:
            self._parallel.__exit__(None, None, None)
            self._parallel = None
