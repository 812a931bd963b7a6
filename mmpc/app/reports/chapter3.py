"""Thesis chapter 3 (differential-drive base, sect. 3.4-3.5) next to mmpc's numbers.

Three parts:

1. the gains of sect. 3.4.3 — the printed k1 = 72.26, k2 = 12 "for ω0 = 9 rad/s, h = 0.157 s, ρ = 1.9e-6" —
   against what the thesis's own formulas give (eq. 3.43 gains, eq. 3.46 (h, ρ)); they match ω0 = 8.5 rad/s;
2. the tracking runs of sect. 3.5 (``controllers/thesis_ddmr_mpc.toml`` and its PD baseline
   ``controllers/thesis_ddmr_pd.toml``): max / RMS tracking error, max |τ|, settling, beside the thesis's claims;
3. the thesis's literal law, eq. 3.43 v1 = k1 (x_cd − x_c) − k2 ẋ_c (no feed-forward), on the same line speed:
   its steady lag kd/kp · |ẏ_ref| (analytic) and as simulated.

The graphical tuning interval (eq. 3.47-3.49) is checked by the tuning module, not here.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from mmpc.app.experiment import run_spec
from mmpc.app.resources import specs_dir, urdf_dir
from mmpc.app.spec import load_spec
from mmpc.app.tasks.base import initial_state
from mmpc.base import DiffDriveModel
from mmpc.control.base_tracking import IOTracking
from mmpc.control.gains import gains_from_horizon, horizon_from_natural, natural_from_gains
from mmpc.control.io_linearization import IOLinearization
from mmpc.control.laws import PDLaw
from mmpc.plan.trajectory import StraightLine
from mmpc.robot import load_robot
from mmpc.sim import SimSettings, simulate

__all__ = ["THESIS_GAINS", "chapter3_report", "gain_table", "literal_law", "tracking_table"]

SPECS = {"mpc": specs_dir() / "thesis_ddmr_mpc.toml", "pd": specs_dir() / "thesis_ddmr_pd.toml"}
#: Sect. 3.4.3 as printed.
THESIS_GAINS = {"omega0": 9.0, "zeta": 0.999 / math.sqrt(2.0), "h": 0.157, "rho": 1.9e-6, "k1": 72.26, "k2": 12.0}
#: What sect. 3.5 claims of the runs (no tracking number is printed).
THESIS_CLAIMS = {
    "mpc": {
        "settling": "T_r±5% < 1 s (eq. 3.47 'well respected')",
        "tau": "|tau| <= 150 N m (Fig. 3.19)",
        "error": "converges 'towards a very small value' (Fig. 3.17)",
        "overshoot": "'without any overshoot or oscillations' (Fig. 3.20)",
    },
    "pd": {
        "settling": "slower than the MPC (Fig. 3.16, qualitative)",
        "tau": "not given",
        "error": "not given",
        "overshoot": "not given",
    },
}


def gain_table() -> dict[str, Any]:
    """Sect. 3.4.3's gains against eq. 3.43 / 3.46 evaluated at the thesis's (ω0, ζ) and (h, ρ)."""
    t = THESIS_GAINS
    hz9 = horizon_from_natural(t["omega0"], t["zeta"], "effort")
    hz85 = horizon_from_natural(8.5, t["zeta"], "effort")
    rows = {
        "printed": {"omega0": t["omega0"], "h": t["h"], "rho": t["rho"], "k1": t["k1"], "k2": t["k2"]},
        "eq_3_43_at_printed_h_rho": {
            "h": t["h"],
            "rho": t["rho"],
            **_k(gains_from_horizon(t["h"], t["rho"], "effort")),
        },
        "eq_3_46_at_omega0_9": {"omega0": 9.0, "h": hz9.h, "rho": hz9.rho, **_k(gains_from_horizon(*hz9, "effort"))},
        "eq_3_46_at_omega0_8.5": {
            "omega0": 8.5,
            "h": hz85.h,
            "rho": hz85.rho,
            **_k(gains_from_horizon(*hz85, "effort")),
        },
        # the ω0 = 8.5 horizon rounded the way the thesis prints (h to 4 decimals, ρ to 2 significant digits)
        "eq_3_43_at_omega0_8.5_rounded": {
            "h": (h := round(hz85.h, 4)),
            "rho": (rho := float(f"{hz85.rho:.2g}")),
            **_k(gains_from_horizon(h, rho, "effort")),
        },
    }
    back = natural_from_gains(t["k1"], t["k2"])
    return {"rows": rows, "printed_gains_are": {"omega0": back.omega0, "zeta": back.zeta}}


def _k(g: Any) -> dict[str, float]:
    return {"k1": g.kp, "k2": g.kd}


def tracking_table(duration: float | None = None) -> dict[str, Any]:
    """Run the sect. 3.5 MPC and PD specs (``duration`` [s] overrides theirs) and collect their metrics."""
    out: dict[str, Any] = {}
    for name, path in SPECS.items():
        overrides = [] if duration is None else [f"task.duration={duration}"]
        res = run_spec(load_spec(path, overrides))
        m, c = res.summary["metrics"], res.summary["controller"]
        out[name] = {
            "spec": f"controllers/{path.name}",
            "duration": float(res.recording.t[-1]),
            "kp": c["kp"][0],
            "kd": c["kd"][0],
            "max_tracking_distance": m["max_tracking_distance"],
            "max_tracking_error": m["max_tracking_error"],
            "tracking_rms": m["tracking_rms"],
            "tracking_settling_time": m["tracking_settling_time"],
            "max_abs_tau": m["max_abs_tau"],
            "tau_limit": m["tau_limit"],
            "within_tau_limit": m["within_tau_limit"],
            "overshoot_abs": m["overshoot_abs"],
            "final_error": m["final_error"],
            "max_lateral_slip": m["max_lateral_slip"],
            "thesis": THESIS_CLAIMS[name],
        }
    return out


def literal_law(travel: float = 20.0, settle: float = 5.0, dt: float = 1e-3) -> dict[str, Any]:
    """Eq. 3.43 without feed-forward on the sect. 3.5 line speed: steady lag and overshoot past the end [m].

    The line is shortened to ``travel`` [s] at the same velocity (the error dynamics are translation
    invariant); the lag is read at its end, where the transient of the start has died out, and the overshoot
    past the end point along the line over the following ``settle`` [s].
    """
    robot = load_robot(urdf_dir() / "ddmr.urdf", root_joint="planar", load_visuals=True)
    base = DiffDriveModel(robot)
    io = IOLinearization(base, 0.1, 0.0)
    p0, p1, T = np.array([1.0, 1.0]), np.array([40.0, 60.0]), 60.0
    vel = (p1 - p0) / T
    ref = StraightLine(p0, p0 + travel * vel, travel)
    hz = horizon_from_natural(THESIS_GAINS["omega0"], THESIS_GAINS["zeta"], "effort")
    gains = {"mpc": gains_from_horizon(*hz, "effort"), "pd": (2.0, 5.0)}
    out: dict[str, Any] = {"speed": float(np.linalg.norm(vel))}
    for name, (kp, kd) in gains.items():
        ctrl = IOTracking(io, PDLaw.create(kp, kd, 2), ref, feedforward=False)
        q0, eta0 = initial_state(io, p0, math.atan2(vel[1], vel[0]))
        rec = simulate(base, ctrl, q0, eta0, SimSettings(dt=dt, duration=travel + settle))
        k = int(np.searchsorted(rec.t, travel))
        u = vel / np.linalg.norm(vel)
        out[name] = {
            "kp": float(kp),
            "kd": float(kd),
            "lag_analytic": float(kd / kp * np.linalg.norm(vel)),
            "lag_simulated": float(np.linalg.norm(rec.y_ref[k] - rec.y[k])),
            "overshoot": float(max(0.0, ((rec.y - ref.goal) @ u).max())),
        }
    return out


def chapter3_report(json_output: bool, *, duration: float | None = None) -> str:
    """The chapter 3 report as text (or one JSON object with ``json_output``).

    Args:
        json_output: return JSON instead of the text tables.
        duration: override the runs' duration [s] (default: the specs', 62 s; the tests use a short one).
    """
    gains = gain_table()
    tracking = tracking_table(duration)
    literal = literal_law() if duration is None else literal_law(travel=duration, settle=duration)
    if json_output:
        return json.dumps({"gains": gains, "tracking": tracking, "literal_law": literal}, allow_nan=False)
    lines = ["Chapter 3: differential-drive base (sect. 3.4-3.5)", "", "Gains of sect. 3.4.3 (effort cost):"]
    lines.append(f"  {'':34}{'omega0':>8}{'h [s]':>10}{'rho [s3]':>11}{'k1':>9}{'k2':>8}")
    for name, r in gains["rows"].items():
        w = f"{r['omega0']:.2f}" if "omega0" in r else "-"
        lines.append(f"  {name:34}{w:>8}{r['h']:>10.4f}{r['rho']:>11.3g}{r['k1']:>9.2f}{r['k2']:>8.2f}")
    b = gains["printed_gains_are"]
    lines.append(
        f"  printed k1, k2 = 72.26, 12 are omega0 = {b['omega0']:.3f} rad/s, zeta = {b['zeta']:.4f}: the gains of "
        "omega0 = 8.5, not 9 (h, rho are right for 9)"
    )
    lines += ["", "Tracking of sect. 3.5 (C: (1, 1) -> (40, 60) in 60 s; ours / thesis):"]
    for name, r in tracking.items():
        ts = ", ".join("-" if x is None else f"{x:.3f}" for x in r["tracking_settling_time"])
        lines += [
            f"  {name.upper()} (kp = {r['kp']:.4g}, kd = {r['kd']:.4g}; {r['spec']}, {r['duration']:.1f} s)",
            f"    max |e| = {r['max_tracking_distance']:.4f} m, RMS e = "
            f"[{r['tracking_rms'][0]:.4f}, {r['tracking_rms'][1]:.4f}] m  | thesis: {r['thesis']['error']}",
            f"    tracking settling (5 % of peak) = [{ts}] s  | thesis: {r['thesis']['settling']}",
            f"    max |tau| = {r['max_abs_tau']:.3f} N m (limit {r['tau_limit']:g}) | thesis: {r['thesis']['tau']}",
            f"    overshoot past P_des = [{r['overshoot_abs'][0]:.4f}, {r['overshoot_abs'][1]:.4f}] m  | "
            f"thesis: {r['thesis']['overshoot']}",
        ]
    lines += ["", f"Literal eq. 3.43 (no feed-forward) at the line speed {literal['speed']:.4f} m/s:"]
    for name in ("mpc", "pd"):
        r = literal[name]
        lines.append(
            f"  {name.upper():4} steady lag kd/kp |v| = {r['lag_analytic']:.4f} m, simulated "
            f"{r['lag_simulated']:.4f} m; overshoot past the end {r['overshoot']:.2e} m"
        )
    return "\n".join(lines)
