"""What ``mmpc tune`` prints: the JSON fields of a sweep's and a COPSO's answer, the text report, the plots.

Shared by the arm's, the base's and the mobile manipulator's tuners (:mod:`mmpc.app.tune_cli`).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from mmpc.control.gains import horizon_from_natural
from mmpc.tune.pso import PSOSettings, plot_convergence
from mmpc.tune.sweep import plot_sweep

__all__ = [
    "batched_pso_output",
    "constraints_text",
    "fmt",
    "intervals_text",
    "print_ee",
    "print_result",
    "pso_fields",
    "staged_plots",
    "sweep_output",
]


def fmt(values: Any, digits: int = 4) -> str:
    if values is None:
        return "-"
    if isinstance(values, list | tuple | np.ndarray):
        return "[" + ", ".join(fmt(v, digits) for v in values) + "]"
    if isinstance(values, float | np.floating):
        return f"{float(values):.{digits}g}"
    return str(values)


def intervals_text(items: list[tuple[float, float]]) -> str:
    return ", ".join(f"[{a:.4g}, {b:.4g}]" for a, b in items) or "none"


def constraints_text(tau_max: float | tuple[float, ...] | None, settling_max: float | None) -> str:
    parts = []
    if tau_max is not None:
        parts.append(f"|tau| <= {fmt(list(tau_max)) if isinstance(tau_max, list | tuple) else f'{tau_max:g}'} N m")
    if settling_max is not None:
        parts.append(f"T <= {settling_max:g} s")
    return ", ".join(parts) or "none"


def sweep_output(args: argparse.Namespace, res: Any, label: str) -> dict[str, Any]:
    zeta = res.zeta
    out: dict[str, Any] = {
        "method": "sweep",
        "omega0": res.omega0.tolist(),
        "zeta": res.zeta,
        "cost": res.cost,
        "constraints": {"tau_max": args.tau_max, "settling_max": args.settling_max},
        "intervals": [list(x) for x in res.intervals],
        "thesis_intervals": [list(x) for x in res.thesis_intervals],
        "choice": res.choice,
        "tau_max": res.tau_max.tolist(),
        "tau_min": res.tau_min.tolist(),
        "settling_time": res.settling_time.tolist(),
        "settling_estimate": res.settling_estimate.tolist(),
        "diverged": res.diverged.tolist(),
    }
    if res.choice is not None:
        i = res.index(res.choice)
        hz = horizon_from_natural(res.choice, zeta, res.cost)
        peak = np.maximum(np.abs(res.tau_min[i]), np.abs(res.tau_max[i]))
        out["at_choice"] = {
            "kp": res.kp[i].tolist(),
            "kd": res.kd[i].tolist(),
            "h": hz.h,
            "rho": hz.rho,
            "tau_max": res.tau_max[i].tolist(),
            "tau_min": res.tau_min[i].tolist(),
            "settling_time": res.settling_time[i].tolist(),
            "margins": {
                "tau": None if args.tau_max is None else (np.asarray(args.tau_max, dtype=float) - peak).tolist(),
                "settling": None if args.settling_max is None else (args.settling_max - res.settling_time[i]).tolist(),
            },
        }
    if args.plots:
        out["written"] = staged_plots(args.plots, lambda d: plot_sweep(res, d, label))
    return out


def staged_plots(directory: str, write: Callable[[Path], list[Path]]) -> list[str]:
    """Figures written into a staging directory and renamed into ``directory`` together (mmpc.atomic.Outputs):
    a failure part-way leaves none of them."""
    from mmpc.atomic import Outputs

    with Outputs() as out:
        written = [out.final(p) for p in write(out.directory(directory, "the plots"))]
        out.commit()
    return [str(p) for p in written]


def print_result(out: dict[str, Any], label: str, workers: int, wall: float) -> None:
    c = out["constraints"]
    part = f"  part {out['part']}" if "part" in out else ""
    print(f"tune        {out['method']}  {label}{part}  cost {out['cost']}  ({workers} worker(s), {wall:.2f} s)")
    print(f"constraints {constraints_text(c['tau_max'], c['settling_max'])}")
    if out["method"] == "sweep":
        grid = out["omega0"]
        print(f"grid        omega0 {grid[0]:.4g} .. {grid[-1]:.4g} rad/s ({len(grid)} points), zeta {out['zeta']:.4g}")
        print(f"feasible    {intervals_text(out['intervals'])} rad/s (measured settling)")
        print(f"eq. 2.93    {intervals_text(out['thesis_intervals'])} rad/s (thesis's settling estimate)")
        if out["choice"] is None:
            print("choice      none: no omega0 of the grid satisfies the constraints")
            return
        a = out["at_choice"]
        print(f"choice      omega0 = {out['choice']:.4g} rad/s (largest feasible)")
        print(f"gains       kp={fmt(a['kp'])}  kd={fmt(a['kd'])}  h={a['h']:.4g} s  rho={a['rho']:.4g}")
        print(f"tau_max     {fmt(a['tau_max'])} N m")
        print(f"tau_min     {fmt(a['tau_min'])} N m")
        print(f"settling    {fmt(a['settling_time'])} s")
        print(f"margins     tau {fmt(a['margins']['tau'])} N m, settling {fmt(a['margins']['settling'])} s")
        print_ee(a)
    else:
        print(f"swarm       {out['particles']} particles x {out['iterations']} iterations, seed {out['seed']}")
        print(f"kp          {fmt(out['kp'])}")
        print(f"kd          {fmt(out['kd'])}")
        print(f"h           {fmt(out['h'])} s")
        print(f"rho         {fmt(out['rho'])}")
        feasible = "feasible" if out["feasible"] else f"INFEASIBLE (violation {out['violation']:.4g})"
        eq = out.get("equation", "4.9")
        print(f"fitness     {out['fitness']:.6g} (eq. {eq}, sum e^2 + sum edot^2), {feasible}")
        print(f"margins     tau {fmt(out['margins']['tau'])} N m, settling {fmt(out['margins']['settling'])} s")
        print_ee(out)
    for path in out.get("written", []):
        print(f"wrote       {path}")


def print_ee(out: dict[str, Any]) -> None:
    """A mobile manipulator's run: the end effector's final error to N, the switch and task times."""
    if out.get("ee_final_error") is None:
        return
    times = ", ".join(f"{name} {fmt(out[key])} s" for name, key in (("switch", "switch_time"), ("task", "task_time")))
    print(f"ee error    {out['ee_final_error']:.4g} m (end effector to the target N at the end), {times}")


def pso_fields(args: argparse.Namespace, res: Any, settings: PSOSettings) -> dict[str, Any]:
    """The JSON fields of a COPSO answer (an arm's :class:`~mmpc.tune.pso.GainTuning` or the base's
    :class:`~mmpc.app.base_tune.BaseTuning`: the same attributes)."""
    m = res.metrics
    return {
        "method": "pso",
        "cost": res.cost,
        "seed": args.seed,
        "particles": settings.particles,
        "iterations": settings.iterations,
        "constraints": {"tau_max": args.tau_max, "settling_max": args.settling_max, "identifiable": True},
        "kp": res.kp.tolist(),
        "kd": res.kd.tolist(),
        "h": [None if x is None else x.h for x in res.horizons],
        "rho": [None if x is None else x.rho for x in res.horizons],
        "fitness": res.pso.fitness,
        "violation": res.pso.violation,
        "feasible": res.pso.feasible,
        "margins": res.margins(),
        "tau_max": m.tau_max[0].tolist(),
        "tau_min": m.tau_min[0].tolist(),
        "settling_time": m.settling_time[0].tolist(),
        "history": {"best_fitness": res.pso.best_fitness.tolist(), "best_violation": res.pso.best_violation.tolist()},
    }


def batched_pso_output(
    args: argparse.Namespace, res: Any, settings: PSOSettings, label: str, equation: str
) -> dict[str, Any]:
    out = {"method": "pso", "equation": equation, **pso_fields(args, res, settings)}
    if args.plots:
        name = f"{label}_copso_convergence.png"
        title = f"COPSO fitness convergence ({label})"
        out["written"] = staged_plots(args.plots, lambda d: [plot_convergence(res.pso, d / name, title)])
    return out
