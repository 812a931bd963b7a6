"""The omni base's integration step: the native kernel's ``mmpc_base_step`` against the Python RK4 step.

UR5 on the built-in omni base (nv = 13, eta of size 9, four wheel torques), zero torque, RK4 at dt = 1 ms; the
two contenders run interleaved repetition by repetition in this process and the ratio is printed (CPU time).

    python bench/omni_step.py [--steps 2000] [--reps 5]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from mmpc.base import OmniBase
from mmpc.compose import compose_mobile_manipulator
from mmpc.sim import SimSettings, simulate


class Zero:
    def __init__(self, n: int) -> None:
        self.tau = np.zeros(n)

    def reset(self, t0, q, w):
        pass

    def __call__(self, t, q, w):
        return self.tau


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args()
    robot = compose_mobile_manipulator("ur5", "omni", load_visuals=False)
    native = OmniBase(robot, wheel_radius=0.1)
    python = OmniBase(robot, wheel_radius=0.1)
    python._step = None  # the Python RK4 on the same model (the reduced terms in Python too)
    python._native = None
    if not native.has_native_step:
        raise SystemExit("the native kernel is not available (python -m mmpc.native.build)")
    rng = np.random.default_rng(0)
    q0 = robot.random_configuration(rng)
    eta0 = rng.normal(0.0, 0.3, native.n_eta)
    settings = SimSettings(dt=1e-3, duration=args.steps * 1e-3, integrator="rk4")
    times: dict[str, list[float]] = {"native": [], "python": []}
    recs = {}
    for _ in range(args.reps):
        for name, plant in (("native", native), ("python", python)):
            t0 = time.process_time()
            recs[name] = simulate(plant, Zero(plant.nu), q0, eta0, settings)
            times[name].append((time.process_time() - t0) / args.steps * 1e6)
    nat, py = statistics.median(times["native"]), statistics.median(times["python"])
    diff = float(np.abs(recs["native"].q - recs["python"].q).max())
    print(f"omni base + UR5, RK4 step: native {nat:.1f} µs, Python {py:.1f} µs, ratio {py / nat:.2f}x")
    print(f"max |q_native - q_python| over the run: {diff:.2e}")


if __name__ == "__main__":
    main()
