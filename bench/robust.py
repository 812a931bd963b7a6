"""Cost per control step of issue #18's controllers against the computed-torque step, in one run.

On the thesis's 6-DOF arm and Panda (9 joints): each controller is called on the same 2000 states (a recorded
move, 1 ms apart) and timed round-robin in process CPU time, `--reps` repetitions; µs per call (best, median) and
the ratio to ``ComputedTorque`` (the median over repetitions of the ratio within one repetition).

* computed torque: ``ComputedTorque`` with the predictive law, on a time-varying reference (the general branch);
* fl-dob: ``DisturbanceObserverComputedTorque`` (crba + Coriolis matrix + gravity per call, besides the RNEA);
* fl-mpci: ``IntegralComputedTorque``;
* fl-adaptive: ``AdaptiveComputedTorque`` (three joint-torque regressors + crba + the projection's 4 × 4
  eigen-decomposition per adapted body).

On the thesis's mobile manipulator (controllers/thesis_mmr_6dof.toml, its robust variant thesis_mmr_robust.toml;
arm payload 1 kg, the study's noise and delay): the robust controller (fl-mpci base, fl-dob arm:
``RobustMobileManipulatorController``) against the thesis's (``MobileManipulatorController``), both called in
Python on the same 2000 recorded states (µs per call, the ratio as above), and the whole 5 s run of each spec
(``run_spec``: the thesis's controller runs in the native kernel, the robust one in the general loop, so this
ratio is what a robustness study pays per sample).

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


MM_SETS = ["plant.payload=1.0", "sim.noise_std=1e-3", "sim.delay_steps=1", "sim.noise_seed=3"]


def _mm_controller(name: str, duration: float):
    """The controller the task runner builds for spec ``name`` and its recording of ``duration`` [s]: the runner's
    ``simulate`` is wrapped for the call to keep its controller argument (the runner exposes no other handle)."""
    from mmpc.app.experiment import run_spec
    from mmpc.app.spec import load_spec
    from mmpc.app.tasks import mobile_manipulator as runner

    kept: dict[str, object] = {}
    inner = runner.simulate

    def keep(plant, ctrl, q0, w0, settings, **kw):
        kept["ctrl"] = ctrl
        return inner(plant, ctrl, q0, w0, settings, **kw)

    runner.simulate = keep
    try:
        res = run_spec(load_spec(ROOT / "controllers" / f"{name}.toml", [f"task.duration={duration}", *MM_SETS]))
    finally:
        runner.simulate = inner
    return kept["ctrl"], res.recording


def bench_mm(reps: int) -> dict[str, object]:
    from mmpc.app.experiment import run_spec
    from mmpc.app.spec import load_spec

    robust, rec = _mm_controller("thesis_mmr_robust", N * 1e-3)
    thesis, _ = _mm_controller("thesis_mmr_6dof", N * 1e-3)
    ctrls = {"thesis MM controller": thesis, "robust MM controller (fl-mpci base, fl-dob arm)": robust}
    n = min(N, len(rec.t))
    times: dict[str, list[float]] = {k: [] for k in ctrls}
    runs: dict[str, list[float]] = {k: [] for k in ctrls}
    specs = {
        k: load_spec(ROOT / "controllers" / f"{f}.toml", ["task.duration=5.0", *MM_SETS])
        for k, f in zip(ctrls, ("thesis_mmr_6dof", "thesis_mmr_robust"), strict=True)
    }
    for _ in range(reps):
        for key, c in ctrls.items():
            c.reset(0.0, rec.q[0], rec.w[0])
            t0 = time.process_time()
            for i in range(n):
                c(float(rec.t[i]), rec.q[i], rec.w[i])
            times[key].append((time.process_time() - t0) / n * 1e6)
            t0 = time.process_time()
            run_spec(specs[key])
            runs[key].append((time.process_time() - t0) / 5000 * 1e6)
    base, base_run = times["thesis MM controller"], runs["thesis MM controller"]
    return {
        key: {
            "best_us": min(v),
            "median_us": statistics.median(v),
            "ratio": statistics.median(a / b for a, b in zip(v, base, strict=True)),
            "run_us_per_step": statistics.median(runs[key]),
            "run_ratio": statistics.median(a / b for a, b in zip(runs[key], base_run, strict=True)),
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
    out["mobile manipulator"] = mm = bench_mm(args.reps)
    if args.json:
        print(json.dumps(out))
        return
    print("| robot | controller | µs per call (best / median) | ratio to computed torque |")
    print("|---|---|---|---|")
    for name, rows in out.items():
        if name == "mobile manipulator":
            continue
        for key, r in rows.items():
            print(f"| {name} | {key} | {r['best_us']:.1f} / {r['median_us']:.1f} | {r['ratio']:.2f} |")
    print()
    print(
        "| mobile manipulator | µs per call (best / median) | ratio | 5 s run incl. setup: µs per step (CPU) | ratio |"
    )
    print("|---|---|---|---|---|")
    for key, r in mm.items():
        print(
            f"| {key} | {r['best_us']:.1f} / {r['median_us']:.1f} | {r['ratio']:.2f} | "
            f"{r['run_us_per_step']:.1f} | {r['run_ratio']:.2f} |"
        )


if __name__ == "__main__":
    main()
