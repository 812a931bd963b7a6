"""Run a spec: build the robot, the reference, the controller and the plant; simulate; summarise.

Task kinds register a runner in :data:`RUNNERS` (``joint`` here; ``base`` and ``mobile_manipulator`` in
their own modules). A runner returns a :class:`Result`: the recording and the JSON-ready summary that
``mmpc run --json`` prints.
"""

from __future__ import annotations

import platform
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from mmpc import __version__, metrics
from mmpc.app.build import LawReport, build_law, build_plant_robot, build_robot, build_settings, import_controller
from mmpc.app.spec import Spec, vector
from mmpc.control.computed_torque import ComputedTorque
from mmpc.control.pid import PID
from mmpc.errors import MmpcError, SpecError
from mmpc.plan.trajectory import JointSetpoint, RuckigProfile
from mmpc.robot import Robot
from mmpc.sim import ArmPlant, Recording, simulate


@dataclass(frozen=True)
class Result:
    """A run: its recording, the summary printed by ``--json``, and the robot it ran on."""

    recording: Recording
    summary: dict[str, Any]
    robot: Robot
    extras: dict[str, Any] = field(default_factory=dict)  # plot/render inputs (plans, markers, ...)


Runner = Callable[[Spec, bool], Result]
RUNNERS: dict[str, Runner] = {}


def versions() -> dict[str, str]:
    return {
        "mmpc": __version__,
        "pinocchio": pin.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


def metadata(spec: Spec, robot: Robot) -> dict[str, Any]:
    return {
        "robot": {
            "source": robot.source.source,
            "root_joint": robot.source.root_joint,
            "nq": robot.nq,
            "nv": robot.nv,
            "name": robot.name,
            "ee_frame": robot.source.ee_frame,
        },
        "spec": {"path": str(spec.path), "sections": spec.sections},
        "versions": versions(),
    }


def joint_vector(spec: Spec, key: str, n: int, robot: Robot) -> np.ndarray:
    task = spec.section("task")
    if key not in task:
        raise spec.error("task", key, "missing (a joint task needs q0 and q_goal)")
    v = np.asarray(vector(spec, "task", key, n))
    if key != "v0":
        lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
        bad = np.flatnonzero((v < lo - 1e-12) | (v > hi + 1e-12))
        if bad.size:
            j = int(bad[0])
            raise spec.error(
                "task", key, f"value {v[j]:.6g} of joint {j} is outside its limits [{lo[j]:.6g}, {hi[j]:.6g}]"
            )
    return v


def joint_reference(spec: Spec, q0: np.ndarray, q_goal: np.ndarray):
    task = spec.section("task")
    kind = task.get("reference", "step")
    if kind == "step":
        return JointSetpoint(q_goal)
    if kind == "ruckig":
        n = q0.size
        for key in ("v_max", "a_max", "j_max"):
            if key not in task:
                raise spec.error("task", key, "missing (a ruckig reference needs v_max, a_max, j_max)")
        limits = [vector(spec, "task", key, n) for key in ("v_max", "a_max", "j_max")]
        try:
            return RuckigProfile(q0, q_goal, *limits)
        except MmpcError as exc:
            raise SpecError(f"{spec.where('task')}: {exc}") from None
    raise spec.error("task", "reference", f"'{kind}' is not available for a joint task (use step or ruckig)")


def build_joint_controller(spec: Spec, robot: Robot, reference) -> tuple[Any, LawReport]:
    c = spec.section("controller")
    kind = c["kind"]
    n = robot.nv
    if kind in ("fl-mpc", "fl-lq", "fl-pd"):
        law, report = build_law(spec, "controller", n)
        return ComputedTorque(robot, law, reference), report
    if kind == "pid":
        for key in ("kp", "kd"):
            if key not in c:
                raise spec.error("controller", key, "missing")
        try:
            ctrl = PID(
                vector(spec, "controller", "kp", n),
                vector(spec, "controller", "ki", n, c.get("ki", 0.0)),
                vector(spec, "controller", "kd", n),
                reference,
                n,
            )
        except SpecError:
            raise
        except MmpcError as exc:
            raise SpecError(f"{spec.where('controller')}: {exc}") from None
        return ctrl, LawReport(kind, ctrl.kp.tolist(), ctrl.kd.tolist(), None, None)
    if kind == "fl-cmpc":
        from mmpc.app.cmpc_build import build_constrained

        return build_constrained(spec, robot, reference)
    ctrl = import_controller(spec, "controller", robot=robot, reference=reference)
    return ctrl, LawReport(kind, None, None, None, None)


def run_joint(spec: Spec, progress: bool = False) -> Result:
    robot = build_robot(spec)
    n = robot.nv
    if robot.nq != robot.nv:
        raise spec.error("robot", None, f"a joint task needs nq == nv (this robot has nq={robot.nq}, nv={n})")
    q0 = joint_vector(spec, "q0", n, robot)
    q_goal = joint_vector(spec, "q_goal", n, robot)
    v0 = np.asarray(vector(spec, "task", "v0", n)) if "v0" in spec.section("task") else np.zeros(n)
    reference = joint_reference(spec, q0, q_goal)
    controller, report = build_joint_controller(spec, robot, reference)
    settings = build_settings(spec, n)
    plant_robot = build_plant_robot(spec, robot)
    rec = simulate(
        ArmPlant(plant_robot), controller, q0, v0, settings, metadata=metadata(spec, robot), progress=progress
    )
    m = spec.section("metrics")
    summary_metrics = metrics.step_metrics(
        rec.t,
        rec.q,
        q_goal,
        rec.tau,
        m.get("band", 0.05),
        m.get("band_mode", "relative"),
        y_ref=rec.y_ref if rec.y_ref.shape[1] == n else None,
    )
    summary = {
        "robot": rec.metadata["robot"],
        "controller": report.as_dict(),
        "metrics": summary_metrics,
        "task": {"kind": "joint", "q0": q0.tolist(), "q_goal": q_goal.tolist()},
    }
    return Result(rec, summary, robot, {"q_goal": q_goal})


RUNNERS["joint"] = run_joint


def run_spec(spec: Spec, progress: bool = False) -> Result:
    kind = spec.section("task").get("kind", "joint")
    if kind not in RUNNERS:
        _load_runner(kind)
    return RUNNERS[kind](spec, progress)


def _load_runner(kind: str) -> None:
    """Task kinds whose runners live in their own modules register on import."""
    modules = {"base": "mmpc.app.tasks.base", "mobile_manipulator": "mmpc.app.tasks.mobile_manipulator"}
    import importlib

    importlib.import_module(modules[kind])
