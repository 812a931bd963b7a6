"""Cost per closed-loop step against the number of joints nv: mmpc's loop and the bare Pinocchio floor.

The task of bench/closed_loop.py (computed torque + predictive law, set point, dt = 1 ms, semi-implicit Euler)
on the thesis arms (2, 3, 6 DOF), UR5, Panda, TIAGo on a planar base (x, y, yaw; its two drive wheels, unbounded
revolute joints with nq = 2, are locked: nv = 13) and Talos (fixed base, nv = 32). mmpc runs its native kernel
(when built; against the C++ floor, ``rnea`` + ``aba`` in one C++ loop) and its Python loop (``MMPC_NATIVE=0``;
against the Python floor, ``rnea`` + ``aba`` + ``integrate`` called from Python), on the states of mmpc's run.

    .venv/bin/python bench/scaling.py [--reps 5] [--duration 2] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys

from _common import CASES, interleaved, machine, paired_ratio, task
from closed_loop import Loop

from mmpc.control.computed_torque import ComputedTorque
from mmpc.plan import JointSetpoint
from mmpc.sim import ArmPlant, SimSettings
from mmpc.sim import loop_kind as sim_loop_kind

ROBOTS = ("planar_2dof", "arm_3dof", "arm_6dof", "ur5", "panda", "tiago_planar", "talos")


def loop_kind(loop: Loop) -> str:
    """Which loop mmpc's simulate takes for this task: native, fused (Python) or general."""
    tk = loop.tk
    ctrl = ComputedTorque(tk.robot, tk.law, JointSetpoint(tk.q_goal))
    return sim_loop_kind(ArmPlant(tk.robot), ctrl, SimSettings(dt=1e-3, duration=1.0))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--duration", type=float, default=2.0, help="simulated time per run [s]")
    ap.add_argument("--clock", default="cpu", choices=["cpu", "wall"])
    ap.add_argument("--robots", nargs="*", default=list(ROBOTS), choices=list(CASES))
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    rows = []
    for name in args.robots:
        loop = Loop(task(name), args.duration)
        runners = {"mmpc": loop.reference, "floor": loop.floor(1)}
        cpp = loop.floor_cpp(1)
        if cpp is not None:
            runners |= {"python": loop.mmpc("semi_implicit_euler", python=True), "cpp": cpp}
        timing = interleaved(runners, args.reps, args.clock)
        us = {k: t.best / loop.steps * 1e6 for k, t in timing.items()}
        r = loop.tk.robot
        floor = "cpp" if cpp is not None else "floor"
        rows.append(
            {
                "robot": name,
                "nq": r.nq,
                "nv": r.nv,
                "loop": loop_kind(loop),
                "mmpc_us": us["mmpc"],
                "floor_us": us[floor],
                "mmpc_us_per_nv": us["mmpc"] / r.nv,
                "floor_us_per_nv": us[floor] / r.nv,
                "x_floor": paired_ratio(timing["mmpc"], timing[floor]),
                "python_us": us.get("python", us["mmpc"]),
                "python_floor_us": us["floor"],
                "python_x_floor": paired_ratio(timing.get("python", timing["mmpc"]), timing["floor"]),
            }
        )
    report = {"duration": args.duration, "reps": args.reps, "clock": args.clock, "rows": rows, "machine": machine()}
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    m = report["machine"]
    print(f"best of {args.reps} ({args.clock} time), {args.duration:g} s at 1 ms; {m['nproc']} cores {m['cpu']}")
    print("(/floor: median over repetitions of the time over the floor's in the same repetition; floor: C++ rnea +")
    print(" aba for the native loop, Python rnea + aba + integrate for the Python loop)")
    head = f"{'robot':14s} {'nq':>3s} {'nv':>3s} {'loop':8s} {'mmpc us':>8s} {'floor us':>8s} {'mmpc/nv':>8s}"
    print(head + f" {'floor/nv':>8s} {'/floor':>7s} {'py us':>8s} {'py floor':>8s} {'/floor':>7s}")
    for row in rows:
        print(
            f"{row['robot']:14s} {row['nq']:3d} {row['nv']:3d} {row['loop']:8s} {row['mmpc_us']:8.2f} "
            f"{row['floor_us']:8.2f} {row['mmpc_us_per_nv']:8.3f} {row['floor_us_per_nv']:8.3f} {row['x_floor']:7.2f}"
            f" {row['python_us']:8.2f} {row['python_floor_us']:8.2f} {row['python_x_floor']:7.2f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
