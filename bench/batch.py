"""µs per robot-step of the batched closed loop against its floor, measured in the same run.

The floor is the batched Pinocchio calls the loop makes, alone: per step one ``rneaInParallel`` (the
computed torque) and 0, 3 or 4 ``abaInParallel`` (semi-implicit Euler with the exact-identity shortcut, RK4
with it, RK4 without it), on the same (n, B) matrices, in a bare Python loop. The single-trajectory simulator
(:func:`mmpc.sim.simulate`, one robot) is timed for scale. CPU time of this process (``time.process_time``,
insensitive to other load on the machine), best of ``--repeat``.

    .venv/bin/python bench/batch.py [--batch 100] [--duration 1.0] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from mmpc import load_robot
from mmpc.control.computed_torque import ComputedTorque
from mmpc.control.laws import PDLaw
from mmpc.plan import JointSetpoint
from mmpc.sim import ArmPlant, SimSettings, simulate
from mmpc.sim.batch import simulate_batch

ROOT = Path(__file__).resolve().parents[1]
Q0 = np.array([0.0, -np.pi / 3, np.pi / 7, 3 * np.pi / 4, np.pi / 8, np.pi / 5])  # thesis sect. 4.6
QD = np.array([0.5321, 0.0, 1.5669, np.pi, np.pi / 4, np.pi / 6])


def best_cpu(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.process_time()
        fn()
        times.append(time.process_time() - t)
    return min(times)


def floor(robot, batch: int, steps: int, n_aba: int, repeat: int) -> float:
    pool = pin.ModelPool(robot.model, 1)
    q = np.asfortranarray(np.tile(Q0, (batch, 1)).T)
    out = np.zeros_like(q, order="F")

    def calls() -> None:
        for _ in range(steps):
            pin.rneaInParallel(1, pool, q, q, q, out)
            for _ in range(n_aba):
                pin.abaInParallel(1, pool, q, q, q, out)

    return best_cpu(calls, repeat)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=100)
    ap.add_argument("--duration", type=float, default=1.0, help="simulated time per run [s] at dt = 1 ms")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    robot = load_robot(ROOT / "urdf" / "arm_6dof.urdf", load_visuals=False)
    rng = np.random.default_rng(0)
    batch = args.batch
    kp = rng.uniform(10.0, 40.0, (batch, 6))
    kd = 2.0 * rng.uniform(0.8, 1.1, (batch, 6)) * np.sqrt(kp)
    steps = round(args.duration / 1e-3)
    robot_steps = batch * steps
    print(f"6-DOF thesis arm, B = {batch}, {steps} steps of 1 ms, CPU time, best of {args.repeat}")
    print(f"{'loop':<42}{'us/robot-step':>14}{'floor':>9}{'ratio':>8}")
    cases = (
        ("semi-implicit Euler, exact identity", "semi_implicit_euler", True, 0),
        ("semi-implicit Euler, ABA every step", "semi_implicit_euler", False, 1),
        ("RK4, exact identity", "rk4", True, 3),
        ("RK4, ABA every stage", "rk4", False, 4),
    )
    for name, integrator, exact, n_aba in cases:
        settings = SimSettings(dt=1e-3, duration=args.duration, integrator=integrator)
        loop = best_cpu(
            lambda s=settings, x=exact: simulate_batch(robot, kp, kd, Q0, QD, s, exact_identity=x), args.repeat
        )
        base = floor(robot, batch, steps, n_aba, args.repeat)
        us, us_floor = 1e6 * loop / robot_steps, 1e6 * base / robot_steps
        print(f"{name:<42}{us:>14.2f}{us_floor:>9.2f}{loop / base:>8.2f}")
    settings = SimSettings(dt=1e-3, duration=args.duration, integrator="rk4")
    ctrl = ComputedTorque(robot, PDLaw.create(kp[0], kd[0], 6), JointSetpoint(QD))
    one = best_cpu(lambda: simulate(ArmPlant(robot), ctrl, Q0, np.zeros(6), settings), args.repeat)
    batched = best_cpu(lambda: simulate_batch(robot, kp, kd, Q0, QD, settings), args.repeat)
    per_single, per_batch = 1e6 * one / steps, 1e6 * batched / robot_steps
    print(
        f"single-trajectory simulate (RK4): {per_single:.2f} us/robot-step, {per_single / per_batch:.1f}x the batch's"
    )


if __name__ == "__main__":
    main()
