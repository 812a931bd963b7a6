"""``mmpc reproduce chapter4``: the mobile manipulator of thesis chapter 4 next to the thesis's numbers.

* Table 4.2: (h, ρ) identified from the COPSO gains of Table 4.1 by eq. 4.11 (corrected sign, docs/errata.md).
* The base gains of section 4.5 (the spec's h = 0.1483, ρ = 1e-4): printed kp, kd vs the effort cost's formula.
* The plan of section 4.6: the standoff point M and α (eq. 4.12–4.16), the desired posture θ_d (eq. 4.21–4.24).
* The two-phase run of controllers/thesis_mmr_6dof.toml on the coupled plant: phases, end-effector error,
  torques; and the same task with the coupled controller and in whole-body mode (beyond the thesis).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from mmpc.app.controllers.laws import PredictiveConfig
from mmpc.app.resources import specs_dir
from mmpc.app.spec import Spec, load_spec, vector
from mmpc.app.tasks.mobile_manipulator import MobileManipulatorConfig
from mmpc.control.gains import Gains, gains_from_horizon, horizon_from_gains
from mmpc.plan.standoff import standoff_point, standoff_point_as_printed
from mmpc.plan.two_phase import THESIS_ARM_LENGTHS

SPEC = specs_dir() / "thesis_mmr_6dof.toml"

TABLE_4_1 = {"kp": [21, 21, 25, 17, 25, 25], "kd": [9, 9, 10, 7, 10, 10]}
TABLE_4_2 = {
    "h": [0.1311, 0.1311, 0.1171, 0.1839, 0.1171, 0.1171],
    "rho": [0.0195, 0.0195, 0.0165, 0.0209, 0.0165, 0.0165],
}
PRINTED_M = (29.1349, 49.4907)
PRINTED_THETA_D = [0.5321, 0.0, 1.5669]
PRINTED_BASE_GAINS = (89.31, 13.36)
VARIANTS = {
    "thesis (decoupled models)": [],
    "coupled computed torque": ['controller.model="coupled"'],
    "whole-body": ['task.mode="whole_body"'],
}


def table_4_2() -> list[dict[str, float]]:
    rows = []
    for kp, kd, h_p, r_p in zip(TABLE_4_1["kp"], TABLE_4_1["kd"], TABLE_4_2["h"], TABLE_4_2["rho"], strict=True):
        hz = horizon_from_gains(kp, kd, "velocity")
        rows.append({"kp": kp, "kd": kd, "h": hz.h, "rho": hz.rho, "h_printed": h_p, "rho_printed": r_p})
    return rows


def _thesis_spec() -> Spec:
    return load_spec(SPEC)


def plan_inputs(spec: Spec) -> tuple[tuple[float, ...], tuple[float, ...], float]:
    """A, N and R of the spec's task (R: its ``standoff_radius``, else (l2 + l3)/2 of section 4.6)."""
    task: MobileManipulatorConfig = spec.task
    radius = float(sum(THESIS_ARM_LENGTHS[1:]) / 2 if task.standoff_radius is None else task.standoff_radius)
    a = tuple(vector(spec, "task", "base_start", 2, task.base_start))
    return a, tuple(vector(spec, "task", "target", 3, task.target)), radius


def base_gains(spec: Spec) -> tuple[Gains, dict[str, Any]]:
    """The base's gains from the spec's [base_controller] horizon (sect. 4.5), with the inputs used."""
    section = spec.base_controller
    c = None if section is None else section.config
    if not isinstance(c, PredictiveConfig) or c.h is None or isinstance(c.h, tuple) or isinstance(c.rho, tuple):
        raise spec.error("base_controller", "h", "missing: the report reads the base's horizon h and weight rho")
    return gains_from_horizon(c.h, c.rho, c.cost), {"h": c.h, "rho": c.rho, "cost": c.cost}


def plan_table(spec: Spec | None = None) -> dict[str, Any]:
    a, n, r = plan_inputs(spec or _thesis_spec())
    right, literal = standoff_point(a, n, r), standoff_point_as_printed(a, n, r)
    return {
        "A": list(a),
        "N": list(n),
        "R": r,
        "M": right.point.tolist(),
        "alpha_deg": float(np.degrees(right.alpha)),
        "M_literal_eq_4_14": literal.point.tolist(),
        "alpha_literal_deg": float(np.degrees(literal.alpha)),
        "M_printed": list(PRINTED_M),
        "alpha_printed_deg": 60.0,
    }


def runs(duration: float | None = None) -> dict[str, dict[str, Any]]:
    from mmpc.app.experiment import run_spec
    from mmpc.app.spec import load_spec

    out: dict[str, dict[str, Any]] = {}
    extra = [] if duration is None else [f"task.duration={duration!r}"]
    for name, sets in VARIANTS.items():
        s = run_spec(load_spec(SPEC, sets + extra)).summary
        m = s["metrics"]
        out[name] = {
            "phases": s["plan"]["phases"],
            "switch_pose": s["plan"]["switch_pose"],
            "q_arm_goal": s["plan"]["q_arm_goal"],
            **{
                k: m[k]
                for k in (
                    "ee_final_error",
                    "base_final_error",
                    "task_time",
                    "wheel_max_abs_tau",
                    "arm_max_abs_tau",
                    "base_tracking_rms",
                )
            },
        }
    return out


def chapter4_report(json_output: bool, *, duration: float | None = None) -> str:
    """The chapter 4 report as text (or one JSON object with ``json_output``)."""
    spec = _thesis_spec()
    t42, plan, results = table_4_2(), plan_table(spec), runs(duration)
    base, used = base_gains(spec)
    if json_output:
        return json.dumps(
            {
                "table_4_2": t42,
                "base_gains": {"kp": base.kp, "kd": base.kd, **used, "printed": PRINTED_BASE_GAINS},
                "plan": plan,
                "runs": results,
            },
            allow_nan=False,
        )
    lines = [
        "Chapter 4: 6-DOF mobile manipulator",
        "",
        "Table 4.2: (h, rho) from Table 4.1's gains by eq. 4.11 (sign corrected), ours / printed:",
    ]
    for i, r in enumerate(t42, start=1):
        lines.append(
            f"  joint {i}: kp {r['kp']:>3} kd {r['kd']:>3} -> h {r['h']:.4f} / {r['h_printed']:.4f} s, "
            f"rho {r['rho']:.4f} / {r['rho_printed']:.4f}"
        )
    lines += [
        "",
        f"Base gains of sect. 4.5 (h = {used['h']:g}, rho = {used['rho']:g}, {used['cost']} cost): "
        f"kp = {base.kp:.2f}, kd = {base.kd:.2f}"
        f" | printed {PRINTED_BASE_GAINS[0]}, {PRINTED_BASE_GAINS[1]} (the velocity-cost formula)",
        "",
    ]
    lines.append(
        f"Standoff point (A = {tuple(plan['A'])}, N = {tuple(plan['N'])}, R = {plan['R']:g} m): "
        f"M = ({plan['M'][0]:.4f}, {plan['M'][1]:.4f})"
        f", alpha = {plan['alpha_deg']:.2f} deg"
    )
    lines.append(
        f"  printed M = {PRINTED_M}, alpha ~ 60 deg; eq. 4.14 as printed (atan2 arguments swapped) gives "
        f"({plan['M_literal_eq_4_14'][0]:.4f}, {plan['M_literal_eq_4_14'][1]:.4f}): the printed x has two "
        "digits transposed (docs/reproduction.md)"
    )
    lines += ["", "Two-phase task on the coupled plant (controllers/thesis_mmr_6dof.toml):"]
    for name, run in results.items():
        phases = ", ".join(f"{p['name']} {p['t_start']:.2f}-{p['t_end']:.2f} s" for p in run["phases"])
        task = "-" if run["task_time"] is None else f"{run['task_time']:.2f} s"
        lines.append(
            f"  {name}: {phases}; |ee - N| = {run['ee_final_error'] * 1e3:.2f} mm, task done at {task}, "
            f"max |tau| wheels {run['wheel_max_abs_tau']:.2f} / arm {run['arm_max_abs_tau']:.2f} N m"
        )
    lines.append(f"  thesis: theta_d = {PRINTED_THETA_D} + wrist (computed at its printed M with heading 0)")
    return "\n".join(lines)
