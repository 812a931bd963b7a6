"""The mobile manipulator's and the base's step against their floors and MuJoCo, in one run; a Monte-Carlo study.

    .venv/bin/python bench/mobile.py [--duration 10] [--reps 5] [--json] [--study N]

Tasks: the thesis mobile manipulator (controllers/thesis_mmr_6dof.toml: the coupled 11-velocity plant, RK4 at 1 ms,
the decoupled base and arm controllers, recording every step) and the thesis base (controllers/thesis_ddmr_mpc.toml),
each cut to ``--duration`` seconds (the first seconds of the base phase). Contenders, timed round-robin in process
CPU time, µs per step, ratios paired by repetition:

* mmpc: ``simulate`` with the task's own controllers (the controllers and the plant in the kernel,
  mmpc.sim.native_base); the same with only the plant's step in the kernel (mmpc.sim.native_general, the
  controllers in Python); the Python general loop (both refused: the previous commit's loop); the plant alone under
  a zero torque.
* floor C++: exactly the Pinocchio calls of a step, 4 × (crba + rnea) on the coupled model (RK4: the reduced
  dynamics M̄ = SᵀMS, V̄ = Sᵀ RNEA at each stage), on the run's states, in one C++ loop (``mmpc_floor_crba_rnea``);
  floor Python: the same 8 calls from Python (``pin.crba``, ``pin.rnea``). Beside it, the same work as the step
  does it (mmpc/native/shared_pass.hpp ``crba_rnea``: one forward sweep for each crba + rnea, the same bits).
* MuJoCo (optional): a model of the same robot from the same URDF (physically valid inertias; a planar root of two
  slide joints and a hinge) stepping freely under zero torque with its RK4 (no contacts, hence no rolling
  constraint: 11 free velocities instead of 8): what a general engine's step of this robot costs.

``--study N``: the cost of a Monte-Carlo study of the thesis mobile-manipulator task: N whole runs of the 70 s task
on one core, and the estimate for a study of 50 samples on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from _common import ROOT, interleaved, machine, paired_ratio, physically_valid

from mmpc import native
from mmpc.app.spec import load_spec
from mmpc.sim import simulate
from mmpc.sim.native_base import NativeBaseTracking
from mmpc.sim.native_general import NativePlantStep

Runner = Callable[[], object]
SPECS = {"mobile manipulator": "controllers/thesis_mmr_6dof.toml", "base": "controllers/thesis_ddmr_mpc.toml"}


class Captured(Exception):
    """Raised by the patched ``simulate`` once it has the task's plant, controller, state and settings."""


def task_parts(spec_path: str, duration: float) -> dict[str, Any]:
    """The plant, controller, initial state and settings the task runner builds (captured at its ``simulate``)."""
    import mmpc.app.tasks.base as base_task
    import mmpc.app.tasks.mobile_manipulator as mm_task
    from mmpc.app.experiment import run_spec

    parts: dict[str, Any] = {}

    def grab(plant: Any, ctrl: Any, q0: Any, w0: Any, settings: Any, **_: Any) -> Any:
        parts.update(plant=plant, ctrl=ctrl, q0=q0, w0=w0, settings=settings)
        raise Captured

    modules = [m for m in (base_task, mm_task) if hasattr(m, "simulate")]
    saved = [m.simulate for m in modules]  # type: ignore[attr-defined]
    for m in modules:
        m.simulate = grab  # type: ignore[attr-defined]
    try:
        run_spec(load_spec(ROOT / spec_path, [f"task.duration = {duration}"]))
    except Captured:
        pass
    finally:
        for m, s in zip(modules, saved, strict=True):
            m.simulate = s  # type: ignore[attr-defined]
    if not parts:
        raise RuntimeError(f"{spec_path}: the task runner did not call simulate")
    return parts


class Zero:
    """Zero torque: the plant alone."""

    def __init__(self, nu: int) -> None:
        self.tau = np.zeros(nu)

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        pass

    def __call__(self, t: float, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        return self.tau


def runners(parts: dict[str, Any]) -> tuple[dict[str, Runner], int]:
    plant, ctrl, q0, w0, st = parts["plant"], parts["ctrl"], parts["q0"], parts["w0"], parts["settings"]
    rec = simulate(plant, ctrl, q0, w0, st)
    steps = st.n_steps

    def mmpc() -> object:
        return simulate(plant, ctrl, q0, w0, st).q[-1]

    def refusing(*kinds: Any) -> Callable[[], object]:
        def run() -> object:
            saved = [k.create for k in kinds]
            for k in kinds:
                k.create = classmethod(lambda cls, *a: None)
            try:
                return mmpc()
            finally:
                for k, c in zip(kinds, saved, strict=True):
                    k.create = c

        return run

    def plant_alone() -> object:
        return simulate(plant, Zero(plant.nu), q0, w0, st).q[-1]

    model = plant.model
    qs = np.ascontiguousarray(rec.q[:-1])
    vs = np.ascontiguousarray(np.array([plant.velocity(q, w) for q, w in zip(rec.q[:-1], rec.w[:-1], strict=True)]))
    acc = np.ascontiguousarray(np.zeros_like(vs))
    out = np.empty(steps + model.nv)
    data = model.createData()
    rows = list(zip(list(qs), list(vs), list(acc), strict=True))

    def floor_python() -> object:
        crba, rnea = pin.crba, pin.rnea
        for q, v, a in rows:
            for _ in range(4):
                crba(model, data, q)
                rnea(model, data, q, v, a)
        return None

    out_runners: dict[str, Runner] = {
        "mmpc simulate (the task's controllers)": mmpc,
        "general loop, plant step in the kernel": refusing(NativeBaseTracking),
        "Python general loop (the previous commit's)": refusing(NativeBaseTracking, NativePlantStep),
        "plant alone (zero torque), simulate": plant_alone,
        "floor Python: 4 x (crba + rnea)": floor_python,
    }
    robot = native.NativeRobot.create(model)
    if robot is not None:

        def floor_cpp() -> object:  # holds robot and the arrays
            ptrs = [native.ptr(x) for x in (qs, vs, acc, out)]
            robot.lib.mmpc_floor_crba_rnea(robot.handle, steps, 4, *ptrs)
            return None

        out_runners["floor C++: 4 x (crba + rnea)"] = floor_cpp

        def floor_shared() -> object:  # the same 8 calls as the step runs them: one sweep per crba + rnea
            ptrs = [native.ptr(x) for x in (qs, vs, acc, out)]
            robot.lib.mmpc_floor_crba_rnea_shared(robot.handle, steps, 4, *ptrs)
            return None

        out_runners["C++ crba + rnea sharing one sweep (x 4)"] = floor_shared
    return out_runners, steps


def mujoco_free(urdf: Path, steps: int, dt: float) -> Runner:
    """MuJoCo stepping the same robot freely (zero torque, RK4, no contacts): a planar root added to its base."""
    import mujoco

    tmp = Path(tempfile.mkdtemp(prefix="mmpc-bench-"))
    tree = ET.parse(urdf)
    root = tree.getroot()
    for parent in list(root.iter()):
        for child in list(parent):
            if child.tag in ("visual", "collision", "transmission", "gazebo"):
                parent.remove(child)
    for inertial in root.iter("inertial"):
        physically_valid(inertial)
    ext = ET.SubElement(root, "mujoco")
    ET.SubElement(ext, "compiler", {"discardvisual": "true", "fusestatic": "false", "balanceinertia": "false"})
    path = tmp / "robot.urdf"
    tree.write(path)
    spec = mujoco.MjSpec.from_file(str(path))
    base = spec.worldbody.first_body()
    for name, kind, axis in (
        ("root_x", mujoco.mjtJoint.mjJNT_SLIDE, [1, 0, 0]),
        ("root_y", mujoco.mjtJoint.mjJNT_SLIDE, [0, 1, 0]),
        ("root_yaw", mujoco.mjtJoint.mjJNT_HINGE, [0, 0, 1]),
    ):
        base.add_joint(name=name, type=kind, axis=axis)
    m = spec.compile()
    m.opt.timestep = dt
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    for flag in ("CONTACT", "CONSTRAINT", "PASSIVE", "SPRING", "DAMPER", "ACTUATION", "SENSOR"):
        m.opt.disableflags |= int(getattr(mujoco.mjtDisableBit, f"mjDSBL_{flag}", 0))

    def run() -> object:
        d = mujoco.MjData(m)
        step = mujoco.mj_step
        for _ in range(steps):
            step(m, d)
        return d.qpos.copy()

    run.nv = m.nv  # type: ignore[attr-defined]
    return run


def study_cost(samples: int) -> dict[str, float]:
    """CPU time of ``samples`` whole runs of the thesis mobile-manipulator task (``mmpc run``'s work: set-up, the
    70 s simulation, the metrics): what each sample of a Monte-Carlo study costs (``mmpc robustness`` takes arm
    tasks only so far; a perturbed run costs what a nominal one does)."""
    from mmpc.app.experiment import run_spec

    spec = load_spec(ROOT / SPECS["mobile manipulator"])
    t0 = time.process_time()
    for _ in range(samples):
        run_spec(spec)
    cpu = time.process_time() - t0
    return {
        "samples": samples,
        "cpu_s": cpu,
        "per_sample_s": cpu / samples,
        "estimate_50_on_2_cores_s": 25 * cpu / samples,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated time of each task [s]")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--study", type=int, default=0, help="samples of the Monte-Carlo study to time (0: none)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    warnings.filterwarnings("ignore")
    os.environ.setdefault("MMPC_NATIVE", "1")
    report: dict[str, Any] = {"native": native.status(), "machine": machine(), "tasks": {}}
    for label, spec_path in SPECS.items():
        parts = task_parts(spec_path, args.duration)
        rs, steps = runners(parts)
        try:
            rs["MuJoCo mj_step (RK4), free, same robot"] = mujoco_free(
                Path(parts["plant"].robot.source.urdf_path), steps, parts["settings"].dt
            )
        except Exception as exc:  # optional contender
            report.setdefault("notes", []).append(f"MuJoCo not run for the {label}: {type(exc).__name__}: {exc}")
        timing = interleaved(rs, args.reps)
        floor = "floor C++: 4 x (crba + rnea)" if "floor C++: 4 x (crba + rnea)" in timing else None
        rows = {}
        for name, t in timing.items():
            rows[name] = {
                "us": t.best / steps * 1e6,
                "median_us": t.median / steps * 1e6,
                "x_floor_cpp": None if floor is None else paired_ratio(t, timing[floor]),
                "x_floor_python": paired_ratio(t, timing["floor Python: 4 x (crba + rnea)"]),
                "x_mmpc": paired_ratio(t, timing["mmpc simulate (the task's controllers)"]),
            }
        report["tasks"][label] = {"spec": spec_path, "steps": steps, "nv": parts["plant"].model.nv, "rows": rows}
    if args.study:
        report["study"] = study_cost(args.study)
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    m = report["machine"]
    print(f"{m['nproc']} cores {m['cpu']}, load {m['loadavg']}; native kernel: {report['native']}")
    for label, t in report["tasks"].items():
        print(f"\n{label} ({t['spec']}, nv = {t['nv']}), {t['steps']} steps, best of {args.reps} (cpu time)")
        print(f"{'contender':44s} {'us/step':>8s} {'median':>8s} {'/C++ fl':>8s} {'/Py fl':>7s} {'/mmpc':>6s}")
        for name, r in t["rows"].items():
            xc = "-" if r["x_floor_cpp"] is None else f"{r['x_floor_cpp']:.2f}"
            times = f"{r['us']:8.2f} {r['median_us']:8.2f}"
            print(f"{name:44s} {times} {xc:>8s} {r['x_floor_python']:7.2f} {r['x_mmpc']:6.2f}")
    mm = report["tasks"]["mobile manipulator"]["rows"]["mmpc simulate (the task's controllers)"]
    if mm["x_floor_cpp"] is not None:
        verdict = "met" if mm["x_floor_cpp"] <= 1.5 else "NOT met"
        print(f"\ntarget mobile manipulator step <= 1.5 x its C++ floor: {verdict} (ratio {mm['x_floor_cpp']:.2f})")
        print(f"the 70 s task's simulation at this step: {mm['median_us'] * 70000 / 1e6:.2f} s")
    for note in report.get("notes", []):
        print("note:", note)
    if "study" in report:
        s = report["study"]
        print(
            f"\nMonte-Carlo study of {SPECS['mobile manipulator']}: {s['samples']} whole runs in {s['cpu_s']:.1f} s of "
            f"CPU ({s['per_sample_s']:.1f} s per sample); 50 samples on 2 cores: "
            f"~{s['estimate_50_on_2_cores_s']:.0f} s"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
