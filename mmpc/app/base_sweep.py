"""Graphical ω0 tuning of the differential-drive base (thesis section 3.4.3, Figs. 3.7–3.9).

For each ω0 of the grid the base task of the spec (``[task] kind = "base"``) runs with the predictive law
at that ω0 (and the spec's ζ and cost), and the wheel torque extrema and the tracking-error settling time
(``tracking_settling_time`` of :mod:`mmpc.app.tasks.base`: the thesis's T_r±5% ≤ 1 s read on the tracking
error while the reference moves) are collected into the same :class:`~mmpc.tune.sweep.SweepResult` as the
arm's sweep, so the feasible band, the choice rule and the figures are shared.

:func:`sweep_base` runs the grid serially in this process; :func:`sweep_base_batched` (``mmpc tune``) runs it as a
batch of candidates over worker processes (:class:`mmpc.app.base_tune.BaseEvaluator`: one kernel run per ω0),
with the same runs and the same numbers bit for bit. The
peak torque happens at the start (the line's velocity step) and the tracking error settles within a few
seconds, so the sweep runs ``duration`` seconds (default 5 s) of the task, not the whole 60 s.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mmpc.app.base_tune import BaseCandidates, BaseEvaluator
from mmpc.app.spec import Spec
from mmpc.app.tasks.base import BaseTask, base_metrics, base_task, build_base_controller, simulate_base
from mmpc.control.gains import settling_time_estimate
from mmpc.errors import DivergenceError, MmpcError
from mmpc.tune import SweepResult, feasible_mask

__all__ = ["sweep_base", "sweep_base_batched", "sweep_result"]


def sweep_base(
    spec: Spec | BaseTask,
    omega0: np.ndarray,
    zeta: float,
    *,
    tau_limit: float | None = None,
    settling_limit: float | None = None,
    duration: float | None = 5.0,
) -> SweepResult:
    """Run the base task at every ω0 of the grid and read torques and tracking settling (Figs. 3.7–3.9).

    ``spec``: a base-task spec or its :class:`BaseTask`; ``duration`` [s] replaces the task's (None: keep it).
    The controller at each ω0 is the spec's ``[controller]`` with ``omega0`` and ``zeta`` replaced.
    """
    task = base_task(spec) if isinstance(spec, Spec) else spec
    section = task.spec.controller
    if getattr(section.config, "omega0", None) is None:
        raise task.spec.error("controller", "omega0", "missing: the base sweep replaces omega0 (give omega0 + zeta)")
    if duration is not None:
        task = dataclasses.replace(task, settings=dataclasses.replace(task.settings, duration=float(duration)))
    omega0 = np.asarray(omega0, dtype=float).ravel()
    k = omega0.size
    kp, kd = np.empty((k, 2)), np.empty((k, 2))
    tmax, tmin, settle = np.empty((k, 2)), np.empty((k, 2)), np.empty((k, 2))
    diverged = np.zeros(k, dtype=bool)
    for i, w in enumerate(omega0):
        config = dataclasses.replace(section.config, omega0=float(w), zeta=float(zeta))
        try:
            built = build_base_controller(task, dataclasses.replace(section, config=config))
            rec = simulate_base(task, built.controller)
        except DivergenceError:
            diverged[i] = True
            kp[i] = kd[i] = tmax[i] = tmin[i] = settle[i] = np.nan
            continue
        m = base_metrics(rec, task.plant, task.p_goal, 150.0, task.band, task.band_mode, task.reference.duration)
        kp[i], kd[i] = built.report.kp, built.report.kd
        tmax[i], tmin[i] = m.step.tau_max, m.step.tau_min
        settle[i] = [np.nan if s is None else s for s in m.tracking_settling_time]
    cost = getattr(section.config, "cost", "velocity")
    return sweep_result(omega0, zeta, cost, kp, kd, tmax, tmin, settle, diverged, tau_limit, settling_limit)


def sweep_base_batched(
    evaluator: BaseEvaluator,
    omega0: np.ndarray,
    zeta: float,
    *,
    tau_limit: float | None = None,
    settling_limit: float | None = None,
) -> SweepResult:
    """:func:`sweep_base` on the evaluator's problem, the grid as one batch (``evaluator.workers`` processes)."""
    from mmpc.app.base_tune import task_for

    task = task_for(evaluator.problem)
    section = task.spec.controller
    if getattr(section.config, "omega0", None) is None:
        raise task.spec.error("controller", "omega0", "missing: the base sweep replaces omega0 (give omega0 + zeta)")
    omega0 = np.asarray(omega0, dtype=float).ravel()
    m: BaseCandidates = evaluator([{"omega0": float(w), "zeta": float(zeta)} for w in omega0])
    kp, kd = m.kp.copy(), m.kd.copy()
    kp[m.diverged] = kd[m.diverged] = np.nan
    cost = getattr(section.config, "cost", "velocity")
    return sweep_result(
        omega0, zeta, cost, kp, kd, m.tau_max, m.tau_min, m.settling_time, m.diverged, tau_limit, settling_limit
    )


def sweep_result(
    omega0: np.ndarray,
    zeta: float,
    cost: str,
    kp: np.ndarray,
    kd: np.ndarray,
    tmax: np.ndarray,
    tmin: np.ndarray,
    settle: np.ndarray,
    diverged: np.ndarray,
    tau_limit: float | tuple[float, ...] | None,
    settling_limit: float | None,
) -> SweepResult:
    """The :class:`~mmpc.tune.SweepResult` of K runs' gains, torque extrema and settling (K, n), with the feasible
    band on the measured settling and on eq. 2.93's estimate (the base's and the mobile manipulator's sweeps)."""
    k = omega0.size
    try:
        estimate = np.array([settling_time_estimate(w, zeta) for w in omega0])
    except MmpcError:
        estimate = np.full(k, np.nan)
    ok = feasible_mask(tmax, tmin, settle, diverged, tau_limit, settling_limit)
    thesis = feasible_mask(tmax, tmin, np.repeat(estimate[:, None], 2, axis=1), diverged, tau_limit, settling_limit)
    return SweepResult(
        omega0=omega0,
        zeta=float(zeta),
        cost=cost,
        kp=kp,
        kd=kd,
        tau_max=tmax,
        tau_min=tmin,
        settling_time=settle,
        settling_estimate=estimate,
        diverged=diverged,
        tau_limit=tau_limit,
        settling_limit=settling_limit,
        feasible=ok,
        thesis_feasible=thesis,
    )
