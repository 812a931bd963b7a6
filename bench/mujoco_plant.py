"""The MuJoCo plant's cost per step against a bare ``mj_step`` loop on the same model (issue #21: <= 1.5 x).

For each robot, the closed loop runs once on the MuJoCo plant to record its torques; then, interleaved in one
process, the same torques are replayed (a) through ``MujocoArmPlant.native_step`` / ``MujocoBasePlant.native_step``
(the state projected to Pinocchio's q and w every step, as ``simulate`` asks; the base also logs its contact every
10 steps), and (b) by the bare loop ``d.ctrl[:] = tau; mj_step(m, d)`` on the plant's own ``MjModel``. The ratio is
the median over repetitions of (a) / (b) within one repetition. RK4, dt = 1 ms.

    .venv/bin/python bench/mujoco_plant.py [--reps 7] [--steps 5000] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics

import numpy as np
from _common import ROOT, interleaved, machine, paired_ratio

from mmpc import load_robot
from mmpc.base import DiffDriveModel
from mmpc.control import ComputedTorque, PDLaw
from mmpc.plan import JointSetpoint
from mmpc.sim import MujocoArmPlant, MujocoBasePlant, SimSettings, simulate

DT = 1e-3


def _ur5(steps: int) -> tuple[object, np.ndarray, np.ndarray, np.ndarray]:
    robot = load_robot("ur5", load_visuals=True)
    q0 = np.array([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
    goal = np.array([1.0, -1.0, 1.2, -1.8, -1.2, 0.5])
    plant = MujocoArmPlant(robot)
    ctrl = ComputedTorque(robot, PDLaw.create(25.0, 8.0, 6), JointSetpoint(goal))
    rec = simulate(plant, ctrl, q0, np.zeros(6), SimSettings(duration=steps * DT))
    return plant, rec.tau[:steps].copy(), q0, np.zeros(6)


def _ddmr(steps: int, log_every: int = 10) -> tuple[object, np.ndarray, np.ndarray, np.ndarray]:
    robot = load_robot(str(ROOT / "urdf" / "mmr_6dof.urdf"), "planar", load_visuals=True)
    plant = MujocoBasePlant(DiffDriveModel(robot), log_every=log_every)
    q0 = robot.neutral()
    q0[3:9] = [0.0, 1.0471975511965976, -0.4487989505128276, 0.0, 0.0, 0.0]
    # a slow forward drive, the arm falling under gravity (it touches nothing but the ground)
    tau = np.zeros((steps, plant.nu))
    tau[:, :2] = 0.3
    return plant, tau, q0, np.zeros(plant.nw)


def bench(name: str, case: tuple[object, np.ndarray, np.ndarray, np.ndarray], reps: int) -> dict[str, object]:
    import mujoco

    plant, taus, q0, w0 = case
    m = plant.mj_model  # type: ignore[attr-defined]
    step = mujoco.mj_step
    order = getattr(plant, "_act", None)

    def through_plant() -> None:
        q, w = q0, w0
        native_step = plant.native_step  # type: ignore[attr-defined]
        for tau in taus:
            q, w, _ = native_step(q, w, tau, DT, True)

    def bare() -> None:
        d = mujoco.MjData(m)
        if hasattr(plant, "set_state"):  # the base: the plant places it on the ground
            plant.set_state(q0, w0)
            d.qpos[:], d.qvel[:] = plant.mj_data.qpos, plant.mj_data.qvel  # type: ignore[attr-defined]
        else:  # the arm: the identity map
            d.qpos[:], d.qvel[:] = q0, w0
        ctrl = d.ctrl
        rows = taus if order is None else taus[:, np.argsort(order)]
        for tau in rows:
            ctrl[:] = tau
            step(m, d)

    plant.native_step(q0, w0, taus[0], DT, True)  # type: ignore[attr-defined]  # dt, RK4 set on the model
    t = interleaved({"plant": through_plant, "bare": bare}, reps)
    n = len(taus)
    return {
        "robot": name,
        "steps": n,
        "plant_us": 1e6 * statistics.median(t["plant"].runs) / n,
        "bare_mj_step_us": 1e6 * statistics.median(t["bare"].runs) / n,
        "ratio": paired_ratio(t["plant"], t["bare"]),
        "target": 1.5,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = [
        bench("ur5", _ur5(args.steps), args.reps),
        bench("mmr_6dof", _ddmr(args.steps), args.reps),
        bench("mmr_6dof, contact log every 100 steps", _ddmr(args.steps, 100), args.reps),
    ]
    if args.json:
        print(json.dumps({"machine": machine(), "rows": rows}, indent=2))
        return
    print(f"{'robot':<38} {'plant us/step':>14} {'bare mj_step':>13} {'ratio':>6} {'met (<= 1.5)':>13}")
    for r in rows:
        met = "yes" if r["ratio"] <= r["target"] else "no"  # type: ignore[operator]
        print(f"{r['robot']:<38} {r['plant_us']:>14.2f} {r['bare_mj_step_us']:>13.2f} {r['ratio']:>6.2f} {met:>13}")


if __name__ == "__main__":
    main()
