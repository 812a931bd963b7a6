"""The constrained MPC (``fl-cmpc``) against the thesis's controllers and the time-optimal bound, and its QP cost.

Sections (all by default; name some to run only those):

* ``bound``: the TOPP-RA minimum time of the thesis 2-DOF move of section 2.4.2 under |τ_i| <= 100 N m along
  the straight joint path (grid convergence), and the best ruckig profile with constant joint limits.
* ``table``: thesis MPC (h = 0.1961, ρ = 0.0312; and ω0 = 4), LQ (R = 1/150) and the constrained MPC on that
  move, run with ``run_spec(load_spec(...))``: settling into 1 %, max |τ|, energy ∫τᵀτ dt, overshoot.
  ``--figure PATH`` overlays their joint angles and torques (docs/figures/cmpc_overlay.png).
* ``ablation``: the constrained MPC with other reference margins and prediction steps Δ.
* ``solvers``: the same 6-DOF closed loop with proxsuite and with OSQP, warm- and cold-started.
* ``steps``: per-step solve time on the 6-DOF arm (urdf/arm_6dof.urdf), N = 20, median and p99.

Times are wall (``perf_counter``) and this thread's CPU (``thread_time``, less sensitive to other load) per
control step, in µs; the load average is printed with them.

    .venv/bin/python bench/cmpc.py [bound table ablation solvers steps] [--figure docs/figures/cmpc_overlay.png]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from mmpc import metrics
from mmpc.app.experiment import run_spec
from mmpc.app.spec import Spec, load_spec, validate
from mmpc.app.tasks.joint import build_controller, joint_task
from mmpc.plan.time_optimal import minimum_time, time_optimal_path
from mmpc.plan.trajectory import RuckigProfile
from mmpc.robot import load_robot
from mmpc.sim import ArmPlant, simulate

ROOT = Path(__file__).resolve().parents[1]
Q0 = np.array([np.pi / 2, -np.pi / 2])  # thesis section 2.4.2
QG = -Q0
TAU = 100.0  # [N m]
SPECS = {  # name: (spec file, overrides)
    "thesis MPC (h = 0.1961, ρ = 0.0312)": ("thesis_2dof_mpc_97nm.toml", []),
    "thesis MPC (ω0 = 4, ζ = 0.707)": ("thesis_2dof_mpc.toml", []),
    "thesis LQ (R = 1/150)": ("thesis_2dof_lq.toml", []),
    "constrained MPC (fl-cmpc)": ("thesis_2dof_cmpc.toml", []),
    "constrained MPC, step reference": ("thesis_2dof_cmpc.toml", ["controller.params={reference='given'}"]),
}
# 6-DOF arm, thesis section 4.6: theta_init -> theta_d (as printed), the arm gains of Table 4.1
ARM6 = {
    "robot": {"urdf": "../urdf/arm_6dof.urdf"},
    "task": {
        "q0": [0.0, -np.pi / 3, np.pi / 7, 3 * np.pi / 4, np.pi / 8, np.pi / 5],
        "q_goal": [0.5321, 0.0, 1.5669, np.pi, np.pi / 4, np.pi / 6],
        "duration": 2.0,
    },
    "controller": {
        "kind": "fl-cmpc",
        "cost": "velocity",
        "kp": [21.0, 21.0, 25.0, 17.0, 25.0, 25.0],
        "kd": [9.0, 9.0, 10.0, 7.0, 10.0, 10.0],
        "horizon_steps": 20,
    },
    "sim": {"dt": 1e-3},
}


def load() -> str:
    return "load average " + " ".join(f"{x:.1f}" for x in os.getloadavg()) + f" on {os.cpu_count()} cores"


# --- bound ------------------------------------------------------------------------------------------
def best_constant_ruckig(robot, tau: float) -> float:
    """Duration of the fastest ruckig profile with one (v, a, j) per joint whose torques stay within ``tau``."""
    model, data = robot.model, robot.model.createData()

    def peak(a: float, j: float) -> float:
        p = RuckigProfile(Q0, QG, 20.0, a, j)
        s = p.sample_many(np.linspace(0.0, p.duration, 1501))
        return max(np.abs(pin.rnea(model, data, s.pos[i], s.vel[i], s.acc[i])).max() for i in range(len(s.pos)))

    best = np.inf
    for j in (1e3, 1e4, 1e5):
        lo, hi = 1.0, 100.0
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if peak(mid, j) <= tau else (lo, mid)
        best = min(best, RuckigProfile(Q0, QG, 20.0, lo, j).duration)
    return best


def section_bound() -> float:
    robot = load_robot(str(ROOT / "urdf/planar_2dof.urdf"), load_visuals=False)
    print("## Time-optimal bound: (π/2, −π/2) → (−π/2, π/2), |τ_i| ≤ 100 N m, straight joint path (TOPP-RA)")
    for grid in (250, 500, 1000, 2000):
        t0 = time.perf_counter()
        T = minimum_time(robot, Q0, QG, TAU, gridpoints=grid)
        print(f"  grid {grid:5d}: T_min = {T:.4f} s   ({1e3 * (time.perf_counter() - t0):.0f} ms)")
    bound = minimum_time(robot, Q0, QG, TAU)
    ref = time_optimal_path(robot, Q0, QG, TAU, margin=0.95)
    print(f"  bound (grid 1000): {bound:.4f} s; 1.15 × bound = {1.15 * bound:.4f} s")
    print(f"  reference at 95 % of the limits: {ref.duration:.4f} s ({ref.duration / bound:.3f} × bound)")
    ruck = best_constant_ruckig(robot, TAU)
    print(f"  best ruckig with constant joint limits: {ruck:.4f} s ({ruck / bound:.3f} × bound)")
    return bound


# --- table and figure -------------------------------------------------------------------------------
def section_table(figure: Path | None) -> None:
    robot = load_robot(str(ROOT / "urdf/planar_2dof.urdf"), load_visuals=False)
    bound = minimum_time(robot, Q0, QG, TAU)
    print("\n## Section 2.4.2 move, 5 s, settling into the 1 % band (max over the joints)")
    print("| controller | settling [s] | / bound | max abs tau [N m] | energy [N² m² s] | overshoot [%] |")
    print("|---|---|---|---|---|---|")
    runs = {}
    for name, (file, extra) in SPECS.items():
        res = run_spec(load_spec(ROOT / "controllers" / file, ["metrics.band=0.01", "task.duration=5.0", *extra]))
        m = res.summary["metrics"]
        ts = max(x if x is not None else np.inf for x in m["settling_time"])
        print(
            f"| {name} | {ts:.3f} | {ts / bound:.2f} | {m['max_abs_tau']:.2f} | {m['energy']:.0f} "
            f"| {max(m['overshoot']):.2f} |"
        )
        runs[name] = res.recording
    print(f"(time-optimal bound {bound:.4f} s)")
    if figure is not None:
        overlay(runs, figure, bound)


def overlay(runs: dict, path: Path, bound: float) -> None:
    """Joint angles and torques of the thesis MPC, LQ and the constrained MPC on one figure (Agg)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    keep = ["thesis MPC (h = 0.1961, ρ = 0.0312)", "thesis LQ (R = 1/150)", "constrained MPC (fl-cmpc)"]
    styles = {keep[0]: ("#0072B2", "-"), keep[1]: ("#D55E00", "--"), keep[2]: ("#009E73", "-")}
    fig = Figure(figsize=(9.0, 5.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2, sharex=True)
    for name in keep:
        rec = runs[name]
        colour, ls = styles[name]
        sel = rec.t <= 2.5
        for j in range(2):
            axes[0, j].plot(rec.t[sel], rec.q[sel, j], color=colour, linestyle=ls, linewidth=1.4, label=name)
            axes[1, j].plot(rec.t[sel], rec.tau[sel, j], color=colour, linestyle=ls, linewidth=1.2)
    for j in range(2):
        axes[0, j].axhline(QG[j], color="0.5", linewidth=0.8, linestyle=":")
        axes[0, j].axvline(bound, color="0.3", linewidth=0.8, linestyle="-.")
        axes[0, j].set_ylabel(f"θ{j + 1} [rad]")
        axes[1, j].set_ylabel(f"τ{j + 1} [N m]")
        axes[1, j].set_xlabel("t [s]")
        for lim in (-TAU, TAU):
            axes[1, j].axhline(lim, color="0.3", linewidth=0.8, linestyle=":")
    axes[0, 0].legend(fontsize=8, loc="best")
    axes[0, 1].text(bound, 0.0, " time-optimal bound", fontsize=8, color="0.3")
    fig.suptitle("Section 2.4.2 move under |τ| ≤ 100 N m", fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    print(f"wrote {path} ({path.stat().st_size / 1e3:.0f} kB)")


def section_ablation() -> None:
    robot = load_robot(str(ROOT / "urdf/planar_2dof.urdf"), load_visuals=False)
    bound = minimum_time(robot, Q0, QG, TAU)
    print("\n## Ablation on the section 2.4.2 move: reference margin, prediction step Δ (NΔ: horizon length)")
    print("| torque_margin | Δ [ms] | NΔ [ms] | settling [s] | / bound | max abs tau [N m] | QP steps | full QPs |")
    print("|---|---|---|---|---|---|---|---|")
    for margin, dt in ((0.9, 1), (0.95, 1), (0.98, 1), (1.0, 1), (0.95, 3), (0.95, 10)):
        spec = load_spec(
            ROOT / "controllers/thesis_2dof_cmpc.toml",
            ["task.duration=2.0", f"controller.params={{torque_margin={margin}, step_period={dt * 1e-3}}}"],
        )
        ctrl, rec = run_closed_loop(spec)
        ts = max(x if x is not None else np.inf for x in metrics.settling_time(rec.t, rec.q, QG, 0.01))
        st = ctrl.stats
        print(
            f"| {margin} | {dt} | {20 * dt} | {ts:.3f} | {ts / bound:.2f} | {np.abs(rec.tau).max():.2f} "
            f"| {st.torque_qp + st.full_qp} | {st.full_qp} |"
        )


# --- 6-DOF closed loops -----------------------------------------------------------------------------
def arm6_spec(tau_limit: float | None, reference: str, extra: dict | None = None) -> Spec:
    data = {k: dict(v) for k, v in ARM6.items()}
    data["controller"]["params"] = {"reference": reference, **(extra or {})}
    if tau_limit is not None:
        data["sim"]["tau_limit"] = tau_limit
    return validate(ROOT / "controllers" / "bench_arm6_cmpc.toml", data)


def run_closed_loop(spec: Spec, **overrides) -> tuple[object, object]:
    task = joint_task(spec)
    ctrl = build_controller(task).controller
    for key, value in overrides.items():
        setattr(ctrl, key, value)
    ctrl.record_times = True
    rec = simulate(ArmPlant(task.robot), ctrl, task.q0, np.zeros(task.n), task.settings)
    return ctrl, rec


def quantiles(x: list[float]) -> str:
    if not x:
        return "     -  /      -"
    a = 1e6 * np.asarray(x)
    return f"{np.median(a):6.0f} / {np.percentile(a, 99):6.0f}"


def section_solvers() -> None:
    print(f"\n## QP solvers: 6-DOF arm, N = 20, step reference, |τ| ≤ 15 N m ({load()})")
    print("QP steps only, median / p99 [µs]; iterations per QP; same closed loop each time")
    print("| solver | start | blocks | QP steps | wall | CPU | iterations | max(τ − limit) [N m] | final error |")
    print("|---|---|---|---|---|---|---|---|---|")
    for blocks in (None, [1] * 20):
        for solver in ("proxsuite", "osqp"):
            for warm in (True, False):
                spec = arm6_spec(15.0, "given", {"solver": solver} | ({"blocks": blocks} if blocks else {}))
                ctrl, rec = run_closed_loop(spec, warm_start=warm)
                st = ctrl.stats
                act = np.asarray(st.active)
                qp = st.torque_qp + st.full_qp
                wall = [x for x, a in zip(st.solve_times, act, strict=True) if a]
                cpu = [x for x, a in zip(st.solve_cpu, act, strict=True) if a]
                err = np.abs(rec.q[-1] - np.array(ARM6["task"]["q_goal"])).max()
                print(
                    f"| {solver} | {'warm' if warm else 'cold'} | {len(ctrl.blocks)} | {qp} | {quantiles(wall)} "
                    f"| {quantiles(cpu)} | {st.iterations / max(qp, 1):.1f} | "
                    f"{st.tau_excess:.2e} | {err:.1e} |"
                )


def section_steps() -> None:
    print(f"\n## Per-step solve time: 6-DOF arm (urdf/arm_6dof.urdf), N = 20, proxsuite ({load()})")
    print("median / p99 [µs] over the 2001 steps of a 2 s run; 'QP steps': those that called the solver")
    print("| reference, limits | blocks (variables) | QP steps | solve wall | solve CPU | QP steps wall | call wall |")
    print("|---|---|---|---|---|---|---|")
    for label, tau, ref in (("time-optimal, URDF 100 N m", None, "time_optimal"), ("step, 15 N m", 15.0, "given")):
        for blocks in (None, [1] * 20):
            spec = arm6_spec(tau, ref, {"blocks": blocks} if blocks else {})
            ctrl, _ = run_closed_loop(spec)
            st = ctrl.stats
            act = np.asarray(st.active)
            wall_qp = [x for x, a in zip(st.solve_times, act, strict=True) if a]
            print(
                f"| {label} | {len(ctrl.blocks)} ({6 * len(ctrl.blocks)}) | {int(act.sum())} / {st.steps} "
                f"| {quantiles(st.solve_times)} | {quantiles(st.solve_cpu)} | {quantiles(wall_qp)} "
                f"| {quantiles(st.step_times)} |"
            )


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("sections", nargs="*", default=["bound", "table", "ablation", "solvers", "steps"])
    p.add_argument("--figure", type=Path, default=None, help="write the overlay figure (table section)")
    args = p.parse_args(argv)
    for s in args.sections:
        {
            "bound": section_bound,
            "table": lambda: section_table(args.figure),
            "ablation": section_ablation,
            "solvers": section_solvers,
            "steps": section_steps,
        }[s]()


if __name__ == "__main__":
    main()
