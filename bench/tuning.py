"""Wall time of COPSO at the thesis's settings and of a 100-point ω0 sweep.

COPSO (sect. 4.5–4.7): the 6-DOF arm (urdf/arm_6dof.urdf), θ_init → θ_d of sect. 4.6, 3 s at 1 kHz,
100 particles × 50 iterations = 5000 closed loops of 3000 steps (1.5e7 robot-steps), constraints
|τ_i| ≤ 100 N m and T_r±5% ≤ 1.7 s (sect. 4.4), velocity cost, one batch per iteration split over the cores.
The sweep: the 3-DOF arm of sect. 2.6.3, 100 values of ω0 in [1, 10] rad/s, 3 s at 1 kHz, one batch.
Target for COPSO on the 2-core machine: 20 s.

    .venv/bin/python bench/tuning.py [--integrator semi_implicit_euler|rk4] [--jobs -1] [--profile]
    .venv/bin/python bench/tuning.py --base [--particles 100 --iterations 50] [--base-duration 20]
    .venv/bin/python bench/tuning.py --mm [--part arm|base] --particles 6 --iterations 3 --jobs 2

``--base``: COPSO of the base's gains (controllers/thesis_ddmr_mpc.toml, RK4 at 1 ms, ``--base-duration`` s of
the task, |τ| ≤ 150 N m, T_r±5% ≤ 1 s, the thesis's constraints eq. 3.47), one closed-form batch per worker and
iteration (mmpc.sim.base_batch; ``--whole-runs``: a whole kernel run of the spec per candidate, mmpc.app.base_tune),
against one ``mmpc run`` of the same spec, the tuner's cost per candidate in this process (a whole run; the closed
form alone and in a batch of 50), and the kernel's simulation alone; the row prints the wall time of the swarm given
(``--particles`` x ``--iterations``) and what 100 x 50 costs at the measured rate. Issue 23's target: 100 x 50 on
a 20 s base task <= 60 s wall on 2 cores.

``--mm``: the mobile manipulator's tuner (controllers/thesis_mmr_6dof.toml, mmpc.app.mm_tune, ``--part arm`` or
``base``): one candidate (the whole two-phase task, 70 s at 1 ms RK4, with the part's gains changed) against one
``mmpc run`` of the spec (CPU, best of 2, interleaved), then COPSO of the part's gains, ``--particles`` x
``--iterations`` (e.g. 6 x 3) on ``--jobs`` workers, |τ| ≤ ``--mm-tau-max`` N m, arm settling ≤ 1.7 s (the arm's
section 4.4 constraints; the base: T_r±5% ≤ 1 s), its wall time and the swarm's answer with the end effector's
final error to N. ``--mm-set`` shortens the task (``task.duration=...``) for a quick look.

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
    ap.add_argument("--base", action="store_true", help="COPSO of the base's gains instead (module docstring)")
    ap.add_argument("--base-duration", type=float, default=20.0, help="seconds of the base task per run")
    ap.add_argument("--whole-runs", action="store_true", help="--base: whole Pinocchio runs, not the closed form")
    ap.add_argument("--mm", action="store_true", help="the mobile manipulator's tuner instead (module docstring)")
    ap.add_argument("--part", default="arm", choices=["arm", "base"], help="--mm: the arm's or the base's gains")
    ap.add_argument("--mm-tau-max", type=float, default=100.0, help="--mm: the part's torque limit [N m]")
    ap.add_argument("--mm-set", action="append", default=[], help="--mm: a spec override (SECTION.KEY=VALUE)")
    args = ap.parse_args()
    if args.mm:
        mm_copso(args)
        return
    if args.base:
        base_copso(args)
        return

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


def base_copso(args: argparse.Namespace) -> None:
    """The ``--base`` rows (module docstring)."""
    from mmpc.app.base_tune import BaseEvaluator, BaseTuningProblem, evaluate_base, gain_changes, task_for, tune_base
    from mmpc.app.experiment import run_spec
    from mmpc.app.spec import load_spec
    from mmpc.app.tasks.base import build_base_controller, simulate_base
    from mmpc.tune import GainBounds

    spec_path = ROOT / "controllers" / "thesis_ddmr_mpc.toml"
    sets = (f"task.duration={args.base_duration!r}",)
    whole = BaseTuningProblem(str(spec_path), sets, label="thesis_ddmr_mpc", closed_form=False)
    closed = BaseTuningProblem(str(spec_path), sets, label="thesis_ddmr_mpc", closed_form=True)
    problem = whole if args.whole_runs else closed
    task = task_for(problem)
    steps = task.settings.n_steps
    config = task.spec.controller.config
    gains = gain_changes(config, np.array([81.0, 81.0]), np.array([12.0, 12.0]))
    block = [gain_changes(config, np.array([81.0 + i, 81.0]), np.array([12.0, 12.0 - 0.1 * i])) for i in range(50)]
    reps = 3
    single, cand, sim, cf1, cf50 = [], [], [], [], []
    for _ in range(reps):  # interleaved: the five measured in turn, best of reps (CPU time)
        c0 = time.process_time()
        run_spec(load_spec(spec_path, list(sets)))
        single.append(time.process_time() - c0)
        c0 = time.process_time()
        evaluate_base(whole, [gains])
        cand.append(time.process_time() - c0)
        built = build_base_controller(task)
        c0 = time.process_time()
        simulate_base(task, built.controller)
        sim.append(time.process_time() - c0)
        c0 = time.process_time()
        evaluate_base(closed, [gains])
        cf1.append(time.process_time() - c0)
        c0 = time.process_time()
        evaluate_base(closed, block)
        cf50.append((time.process_time() - c0) / len(block))
    s1, c1, k1, f1, f50 = min(single), min(cand), min(sim), min(cf1), min(cf50)
    print(
        f"base run, {args.base_duration:g} s of thesis_ddmr_mpc ({steps} RK4 steps at 1 ms), best of {reps} (CPU): "
        f"mmpc run {s1:.3f} s, tuner's candidate (a whole run) {c1:.3f} s ({c1 / s1:.2f} x the single run), "
        f"kernel simulation alone {k1:.3f} s ({1e6 * k1 / steps:.2f} us/step)"
    )
    print(
        f"  closed-form candidate alone {1e3 * f1:.2f} ms, in a batch of {len(block)} {1e3 * f50:.2f} ms a candidate "
        f"({1e6 * f50 / steps:.3f} us a robot-step; {k1 / f50:.1f} x cheaper than the kernel's Pinocchio run)"
    )
    bounds = GainBounds(1.0, 100.0, 1.0, 30.0)
    load_before = os.getloadavg()[0]
    t0, ticks0 = time.perf_counter(), cpu_ticks()
    evaluator = BaseEvaluator(problem, args.jobs)
    try:
        t_ready = time.perf_counter()
        res = tune_base(
            problem,
            evaluator,
            bounds,
            ArmConstraints(tau_max=150.0, settling_max=1.0),
            PSOSettings(particles=args.particles, iterations=args.iterations),
            args.seed,
            progress=True,
        )
    finally:
        evaluator.close()
    wall = time.perf_counter() - t0
    ticks1 = cpu_ticks()
    runs = args.particles * args.iterations
    print(
        f"base COPSO {args.particles} x {args.iterations}: {evaluator.runs} of {runs} candidates run (the others "
        "outside the 'effort' law's domain, kd^2 <= 2 kp, and the best's re-run), "
        f"{evaluator.workers} worker(s): {wall:.2f} s wall (pool start {t_ready - t0:.2f} s); "
        f"load average {load_before:.1f} before, {os.getloadavg()[0]:.1f} after"
    )
    per = c1 if args.whole_runs else f50
    full = 5000 * per / max(evaluator.workers, 1)
    print(
        f"  {'whole runs' if args.whole_runs else 'closed form'}: 100 x 50 at the tuner's candidate cost on "
        f"{evaluator.workers} idle core(s): {full:.0f} s (the RK4 floor of whole Pinocchio runs, 4 x (crba + rnea) "
        f"~4.3 us a step: {5000 * steps * 4.3e-6 / 2:.0f} s on 2 cores)"
    )
    if args.particles * args.iterations == 5000:
        verdict = "met" if wall <= 60.0 else "NOT met"
        print(f"target base COPSO 100 x 50 <= 60 s wall on 2 cores: {verdict} ({wall:.1f} s)")
    if ticks0 is not None and ticks1 is not None and ticks1[1] > ticks0[1]:
        steal = (ticks1[0] - ticks0[0]) / (ticks1[1] - ticks0[1])
        print(f"  steal {100 * steal:.0f} % of the vCPUs' time during the swarm (/proc/stat)")
    peak = np.maximum(np.abs(res.metrics.tau_min[0]), np.abs(res.metrics.tau_max[0]))
    print(
        f"  kp {np.round(res.kp, 2).tolist()}, kd {np.round(res.kd, 2).tolist()}, fitness {res.pso.fitness:.6g}, "
        f"feasible {res.pso.feasible}, max|tau| {np.round(peak, 1).tolist()} N m, "
        f"settling {np.round(res.metrics.settling_time[0], 3).tolist()} s"
    )


def mm_copso(args: argparse.Namespace) -> None:
    """The ``--mm`` rows (module docstring)."""
    from mmpc.app.base_tune import gain_changes
    from mmpc.app.experiment import run_spec
    from mmpc.app.mm_tune import MMEvaluator, MMTuningProblem, evaluate_mm, spec_for, tune_mm
    from mmpc.app.spec import load_spec
    from mmpc.tune import GainBounds

    spec_path = ROOT / "controllers" / "thesis_mmr_6dof.toml"
    sets = tuple(args.mm_set)
    problem = MMTuningProblem(str(spec_path), sets, args.part, "thesis_mmr_6dof")
    spec = spec_for(problem)
    config = getattr(spec, problem.section).config
    arm = args.part == "arm"
    n = 6 if arm else 2
    kp, kd = (
        (np.array(TABLE_4_1["kp"], float), np.array(TABLE_4_1["kd"], float))
        if arm
        else (
            np.full(2, 81.0),
            np.full(2, 12.0),
        )
    )
    change = gain_changes(config, kp, kd)
    reps = 2
    single, cand, cand_wall = [], [], []
    for _ in range(reps):  # interleaved, best of reps (CPU time; the candidate's wall time too)
        c0 = time.process_time()
        run_spec(load_spec(spec_path, list(sets)))
        single.append(time.process_time() - c0)
        c0, w0 = time.process_time(), time.perf_counter()
        m = evaluate_mm(problem, [change])
        cand.append(time.process_time() - c0)
        cand_wall.append(time.perf_counter() - w0)
    s1, c1, cw = min(single), min(cand), min(cand_wall)
    duration = float(spec.task.duration)
    steps = round(duration / float(spec.sim.dt))
    print(
        f"mm candidate ({args.part}), {duration:g} s of thesis_mmr_6dof ({steps} RK4 steps), best of {reps}: "
        f"mmpc run {s1:.2f} s CPU, the tuner's candidate {c1:.2f} s CPU ({c1 / s1:.2f} x the single run, "
        f"{1e6 * c1 / steps:.1f} us/step), {cw:.2f} s wall; its fitness {m.fitness[0]:.6g}, "
        f"ee error {m.ee_final_error[0]:.3g} m"
    )
    bounds = GainBounds(10.0, 40.0, 9.0, 14.0) if arm else GainBounds(40.0, 140.0, 5.0, 14.0)
    constraints = ArmConstraints(tau_max=args.mm_tau_max, settling_max=1.7 if arm else 1.0)
    load_before = os.getloadavg()[0]
    t0, ticks0 = time.perf_counter(), cpu_ticks()
    evaluator = MMEvaluator(problem, args.jobs)
    try:
        t_ready = time.perf_counter()
        res = tune_mm(
            problem,
            evaluator,
            bounds,
            constraints,
            PSOSettings(particles=args.particles, iterations=args.iterations),
            args.seed,
            per_output=True,
            progress=True,
        )
    finally:
        evaluator.close()
    wall = time.perf_counter() - t0
    ticks1 = cpu_ticks()
    runs, done = args.particles * args.iterations, max(evaluator.runs, 1)
    print(
        f"mm COPSO ({args.part}, {2 * n} gains) {args.particles} x {args.iterations}: {evaluator.runs} runs (of the "
        f"{runs} candidates those on the cost's domain, and the best's re-run), {evaluator.workers} worker(s): "
        f"{wall:.1f} s wall (pool start {t_ready - t0:.2f} s), {wall / done:.2f} s a run, "
        f"{wall * evaluator.workers / done / cw:.2f} x the serial candidate's wall time per worker; "
        f"load average {load_before:.1f} before, {os.getloadavg()[0]:.1f} after"
    )
    if ticks0 is not None and ticks1 is not None and ticks1[1] > ticks0[1]:
        steal = (ticks1[0] - ticks0[0]) / (ticks1[1] - ticks0[1])
        print(f"  steal {100 * steal:.0f} % of the vCPUs' time during the swarm (/proc/stat)")
    b = res.metrics
    peak = np.maximum(np.abs(b.tau_min[0]), np.abs(b.tau_max[0]))
    print(
        f"  kp {np.round(res.kp, 2).tolist()}, kd {np.round(res.kd, 2).tolist()}, fitness {res.pso.fitness:.6g} "
        f"(start gains {m.fitness[0]:.6g}), feasible {res.pso.feasible}, max|tau| {np.round(peak, 1).tolist()} N m, "
        f"settling {np.round(b.settling_time[0], 3).tolist()} s, ee error {b.ee_final_error[0]:.3g} m, "
        f"switch {b.switch_time[0]:.3f} s"
    )


if __name__ == "__main__":
    main()
