"""Graphical ω0 tuning of the differential-drive base (thesis section 3.4.3, Figs. 3.7–3.9).

For each ω0 of the grid the base task of the spec (``[task] kind = "base"``) runs with the predictive law
at that ω0 (and the spec's ζ and cost), and the wheel torque extrema and the tracking-error settling time
(``tracking_settling_time`` of :mod:`mmpc.app.tasks.base`: the thesis's T_r±5% ≤ 1 s read on the tracking
error while the reference moves) are collected into the same :class:`~mmpc.tune.sweep.SweepResult` as the
arm's sweep, so the feasible band, the choice rule and the figures are shared.

The base has no batched loop: the runs are serial closed loops of the nonlinear nonholonomic plant. The
peak torque happens at the start (the line's velocity step) and the tracking error settles within a few
seconds, so the sweep runs ``duration`` seconds (default 5 s) of the task, not the whole 60 s.
"""

from __future__ import annotations

import numpy as np

from mmpc.app.spec import Spec, load_spec
from mmpc.control.gains import settling_time_estimate
from mmpc.errors import DivergenceError, MmpcError
from mmpc.tune.sweep import SweepResult, _feasible

__all__ = ["sweep_base"]


def sweep_base(
    spec: Spec,
    omega0: np.ndarray,
    zeta: float,
    *,
    tau_limit: float | None = None,
    settling_limit: float | None = None,
    duration: float = 5.0,
    overrides: list[str] | None = None,
) -> SweepResult:
    """Run the base task at every ω0 of the grid and read torques and tracking settling (Figs. 3.7–3.9)."""
    from mmpc.app.experiment import run_spec

    if "omega0" not in spec.section("controller"):
        raise spec.error("controller", "omega0", "missing: the base sweep replaces omega0 (give omega0 + zeta)")
    omega0 = np.asarray(omega0, dtype=float).ravel()
    k = omega0.size
    kp, kd = np.empty((k, 2)), np.empty((k, 2))
    tmax, tmin, settle = np.empty((k, 2)), np.empty((k, 2)), np.empty((k, 2))
    diverged = np.zeros(k, dtype=bool)
    base = list(overrides or [])
    for i, w in enumerate(omega0):
        # the user's --set (e.g. task.duration) wins over the sweep's default duration
        sets = [
            f"task.duration={float(duration)!r}",
            *base,
            f"controller.omega0={float(w)!r}",
            f"controller.zeta={float(zeta)!r}",
        ]
        try:
            res = run_spec(load_spec(spec.path, sets))
        except DivergenceError:
            diverged[i] = True
            kp[i] = kd[i] = tmax[i] = tmin[i] = settle[i] = np.nan
            continue
        m, c = res.summary["metrics"], res.summary["controller"]
        kp[i], kd[i] = c["kp"], c["kd"]
        tmax[i], tmin[i] = m["tau_max"], m["tau_min"]
        settle[i] = [np.nan if s is None else s for s in m["tracking_settling_time"]]
    try:
        estimate = np.array([settling_time_estimate(w, zeta) for w in omega0])
    except MmpcError:
        estimate = np.full(k, np.nan)
    cost = spec.section("controller").get("cost", "velocity")
    feasible = _feasible(tmax, tmin, settle, diverged, tau_limit, settling_limit)
    thesis = _feasible(tmax, tmin, np.repeat(estimate[:, None], 2, axis=1), diverged, tau_limit, settling_limit)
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
        feasible=feasible,
        thesis_feasible=thesis,
    )
