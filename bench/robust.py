"""Cost per control step of issue #18's controllers against the computed-torque step, in one run.

On the thesis's 6-DOF arm and Panda (9 joints): each controller is called on the same 2000 states (a recorded
move, 1 ms apart) and timed round-robin in process CPU time, `--reps` repetitions; µs per call (best, median) and
the ratio to ``ComputedTorque`` (the median over repetitions of the ratio within one repetition).

* computed torque: ``ComputedTorque`` with the predictive law, on a time-varying reference (the general branch);
* fl-dob: ``DisturbanceObserverComputedTorque`` (crba + Coriolis matrix + gravity per call, besides the RNEA);
* fl-mpci: ``IntegralComputedTorque``;
* fl-adaptive: ``AdaptiveComputedTorque`` (three joint-torque regressors + crba + the projection's 4 × 4
  eigen-decomposition per adapted body).

    .venv/bin/python bench/robust.py [--reps 5] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np

from mmpc import load_robot
from mmpc.control import (
    AdaptiveComputedTorque,
    ComputedTorque,
    DisturbanceObserverComputedTorque,
    IntegralComputedTorque,
    integral_predictive_law,
    predictive_law,
)
from mmpc.plan import FourierExcitation

ROOT = Path(__file__).resolve().parents[1]
N = 2000


def controllers(robot, ref):
    n = robot.nv
    law = predictive_law(np.full(n, 0.1961), np.full(n, 0.0312), "velocity", n)
    return {
        "computed torque": ComputedTorque(robot, law, ref),
        "fl-dob": DisturbanceObserverComputedTorque(robot, law, ref, 10.0),
        "fl-mpci": IntegralComputedTorque(robot, integral_predictive_law(0.1961, 0.0312, 3.0, n), ref, None, 0.6),
        "fl-adaptive": AdaptiveComputedTorque(robot, ref, 3.5, 3.5, 10.0),
    }


def bench(name: str, robot, reps: int) -> dict[str, object]:
    q0 = robot.neutral() if name == "arm_6dof" else np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.02, 0.02])
    ref = FourierExcitation(q0, q0 + 0.2, N * 1e-3, 0.3, 1.0)
    states = ref.sample_many(np.arange(N) * 1e-3)
    ctrls = controllers(robot, ref)
    times: dict[str, list[float]] = {k: [] for k in ctrls}
    for _ in range(reps):
        for key, c in ctrls.items():
            c.reset(0.0, states.pos[0], states.vel[0])
            t0 = time.process_time()
            for i in range(N):
                c(i * 1e-3, states.pos[i], states.vel[i])
            times[key].append((time.process_time() - t0) / N * 1e6)
    base = times["computed torque"]
    return {
        key: {
            "best_us": min(v),
            "median_us": statistics.median(v),
            "ratio": statistics.median(a / b for a, b in zip(v, base, strict=True)),
        }
        for key, v in times.items()
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    out = {}
    for name, src in (("arm_6dof", ROOT / "urdf" / "arm_6dof.urdf"), ("panda", "panda")):
        out[name] = bench(name, load_robot(src, load_visuals=False), args.reps)
    if args.json:
        print(json.dumps(out))
        return
    print("| robot | controller | µs per call (best / median) | ratio to computed torque |")
    print("|---|---|---|---|")
    for name, rows in out.items():
        for key, r in rows.items():
            print(f"| {name} | {key} | {r['best_us']:.1f} / {r['median_us']:.1f} | {r['ratio']:.2f} |")


if __name__ == "__main__":
    main()
