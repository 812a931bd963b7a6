"""Wall time of COPSO at the thesis's settings and of a 100-point ω0 sweep.

COPSO (sect. 4.5–4.7): the 6-DOF arm (urdf/arm_6dof.urdf), θ_init → θ_d of sect. 4.6, 3 s at 1 kHz,
100 particles × 50 iterations = 5000 closed loops of 3000 steps (1.5e7 robot-steps), constraints
|τ_i| ≤ 100 N m and T_r±5% ≤ 1.7 s (sect. 4.4), velocity cost, one batch per iteration split over the cores.
The sweep: the 3-DOF arm of sect. 2.6.3, 100 values of ω0 in [1, 10] rad/s, 3 s at 1 kHz, one batch.
Target for COPSO on the 2-core machine: 20 s.

    .venv/bin/python bench/tuning.py [--integrator semi_implicit_euler|rk4] [--jobs -1] [--profile]

The wall time depends on how many cores the shared host really gives the workers: the script reads the
hypervisor's steal time during the run (/proc/stat) and prints what the run should take on the cores it got.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import time
from pathlib import Path

import numpy as np

from mmpc import load_robot
from mmpc.sim import SimSettings
from mmpc.tune import ArmConstraints, PSOSettings, SerialEvaluator, TuningProblem, make_evaluator, tune_gains
from mmpc.tune.sweep import sweep_omega0

ROOT = Path(__file__).resolve().parents[1]
THETA_INIT = np.array([0.0, -np.pi / 3, np.pi / 7, 3 * np.pi / 4, np.pi / 8, np.pi / 5])
THETA_D = np.array([0.5321, 0.0, 1.5669, np.pi, np.pi / 4, np.pi / 6])
TABLE_4_1 = {"kp": [21, 21, 25, 17, 25, 25], "kd": [9, 9, 10, 7, 10, 10]}


def copso_problem(integrator: str) -> TuningProblem:
    robot = load_robot(ROOT / "urdf" / "arm_6dof.urdf", load_visuals=False)
    settings = SimSettings(dt=1e-3, duration=3.0, integrator=integrator)
    return TuningProblem(robot.source, THETA_INIT, THETA_D, settings, cost="velocity", label="arm_6dof")


def cpu_ticks() -> tuple[int, int] | None:
    """(steal, total) jiffies of all vCPUs from /proc/stat (Linux), or None."""
    try:
        fields = [int(x) for x in Path("/proc/stat").read_text().split("\n")[0].split()[1:9]]
    except (OSError, ValueError, IndexError):
        return None
    return fields[7], sum(fields)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--integrator", default="semi_implicit_euler", choices=["semi_implicit_euler", "rk4"])
    ap.add_argument("--jobs", type=int, default=-1)
    ap.add_argument("--particles", type=int, default=100)
    ap.add_argument("--iterations", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--profile", action="store_true", help="cProfile one COPSO iteration's batch (serial)")
    args = ap.parse_args()

    problem = copso_problem(args.integrator)
    if args.profile:
        ev = SerialEvaluator(problem)
        kp = np.tile(TABLE_4_1["kp"], (args.particles, 1)).astype(float)
        kd = np.tile(TABLE_4_1["kd"], (args.particles, 1)).astype(float)
        prof = cProfile.Profile()
        prof.runcall(ev, kp, kd)
        pstats.Stats(prof).sort_stats("tottime").print_stats(8)

    # CPU time of one iteration's batch in this process: what the run costs on an idle machine
    rng = np.random.default_rng(args.seed)
    kp = rng.uniform(1.0, 100.0, (args.particles, 6))
    kd = np.maximum(rng.uniform(1.0, 30.0, (args.particles, 6)), np.sqrt(2.0 * kp))
    c0 = time.process_time()
    SerialEvaluator(problem)(kp, kd)
    cpu_iteration = time.process_time() - c0
    load_before = os.getloadavg()[0]

    t0, c0, ticks0 = time.perf_counter(), time.process_time(), cpu_ticks()
    evaluator = make_evaluator(problem, args.jobs)
    try:
        t_ready = time.perf_counter()
        res = tune_gains(
            problem,
            evaluator,
            constraints=ArmConstraints(tau_max=100.0, settling_max=1.7),
            settings=PSOSettings(particles=args.particles, iterations=args.iterations),
            seed=args.seed,
            progress=True,
        )
    finally:
        evaluator.close()
    wall = time.perf_counter() - t0
    ticks1 = cpu_ticks()
    steps = args.particles * args.iterations * problem.settings.n_steps
    print(
        f"COPSO {args.particles} x {args.iterations}, 6-DOF, 3 s at 1 kHz, {args.integrator}, "
        f"{evaluator.workers} worker(s): {wall:.2f} s wall (pool start {t_ready - t0:.2f} s), "
        f"{1e6 * wall / steps:.2f} us/robot-step, main-process CPU {time.process_time() - c0:.2f} s; target 20 s"
    )
    idle = args.iterations * cpu_iteration / evaluator.workers
    print(
        f"  one iteration's batch: {cpu_iteration:.3f} s CPU ({1e6 * cpu_iteration / (steps / args.iterations):.2f} "
        f"us/robot-step) -> {idle:.1f} s for the run on {evaluator.workers} idle core(s); "
        f"load average {load_before:.1f} before, {os.getloadavg()[0]:.1f} after (other processes share the cores)"
    )
    if ticks0 is not None and ticks1 is not None and ticks1[1] > ticks0[1]:
        steal = (ticks1[0] - ticks0[0]) / (ticks1[1] - ticks0[1])
        cores = (os.cpu_count() or 1) * (1.0 - steal)
        print(
            f"  the hypervisor took {100 * steal:.0f} % of the vCPUs' time during the run (steal, /proc/stat): "
            f"{cores:.2f} cores left -> {args.iterations * cpu_iteration / min(cores, evaluator.workers):.1f} s "
            "expected for the run on them"
        )
    print(f"  kp  = {np.round(res.kp, 2).tolist()}   (Table 4.1: {TABLE_4_1['kp']})")
    print(f"  kd  = {np.round(res.kd, 2).tolist()}   (Table 4.1: {TABLE_4_1['kd']})")
    print(f"  h   = {[round(x.h, 4) if x else None for x in res.horizons]}")
    print(f"  rho = {[round(x.rho, 4) if x else None for x in res.horizons]}")
    peak = np.maximum(np.abs(res.metrics.tau_min[0]), np.abs(res.metrics.tau_max[0]))
    print(f"  fitness {res.pso.fitness:.6g}, feasible {res.pso.feasible}, max|tau| {np.round(peak, 1).tolist()} N m,")
    print(f"  settling {np.round(res.metrics.settling_time[0], 3).tolist()} s")
    table = SerialEvaluator(problem)(np.array([TABLE_4_1["kp"]], dtype=float), np.array([TABLE_4_1["kd"]], dtype=float))
    print(
        f"  Table 4.1 gains on the same loop: fitness {table.fitness[0]:.6g}, "
        f"max|tau| {np.round(np.maximum(np.abs(table.tau_min[0]), np.abs(table.tau_max[0])), 1).tolist()} N m, "
        f"settling {np.round(table.settling_time[0], 3).tolist()} s"
    )

    robot3 = load_robot(ROOT / "urdf" / "arm_3dof.urdf", load_visuals=False)
    q0, qd = np.array([np.pi / 4, np.pi / 3, 0.0]), np.array([-np.pi / 2, np.pi / 4, np.pi / 6])
    for integrator in ("semi_implicit_euler", "rk4"):
        settings = SimSettings(dt=1e-3, duration=3.0, integrator=integrator)
        sweep_problem = TuningProblem(robot3.source, q0, qd, settings, cost="effort", label="arm_3dof")
        t0 = time.perf_counter()
        sw = sweep_omega0(
            sweep_problem,
            SerialEvaluator(sweep_problem),
            np.linspace(1.0, 10.0, 100),
            0.999 / np.sqrt(2.0),
            tau_limit=100.0,
            settling_limit=1.7,
        )
        wall = time.perf_counter() - t0
        print(
            f"sweep 100 x omega0, 3-DOF, 3 s at 1 kHz, {integrator}, one batch: {wall:.2f} s wall; "
            f"feasible {[tuple(round(x, 3) for x in iv) for iv in sw.intervals]}"
        )


if __name__ == "__main__":
    main()
