"""The warnings of a run, one line each, for the CLI to print on stderr (``mmpc: warning: ...``).

* the robot's links whose inertia is not a physical rigid body's (:attr:`mmpc.robot.Robot.inertia_warnings`:
  the triangle inequality broken, as the thesis's idealized models do on purpose), in one line;
* a run whose clearance went negative (``metrics.collisions``: the robot touched the ground, an obstacle or
  itself);
* the actuators whose torque exceeded their URDF effort limit (``metrics.exceeds_effort_limits``);
* a constrained MPC's QPs that were not solved (``solver.fallbacks``, the previous stage's plan applied);
* on ``[plant] engine = "mujoco"``, the inertias changed for MuJoCo (``plant.inertia_changes``).
"""

from __future__ import annotations

import sys
from typing import Any, TextIO

from mmpc.app.results import RunResult

__all__ = ["print_warnings", "run_warnings"]


def run_warnings(result: RunResult) -> list[str]:
    """The warning lines of ``result`` (no ``mmpc: warning:`` prefix), at most one per kind."""
    out = []
    robot = result.robot
    if robot.inertia_warnings:
        out.append(
            f"{robot.source.source}: {len(robot.inertia_warnings)} link inertia(s) not of a physical rigid body "
            f"(loaded as given): {'; '.join(w.split(': ', 1)[-1] for w in robot.inertia_warnings)}"
        )
    from mmpc.app.scene_run import clearance_warning

    contact = clearance_warning(result)
    if contact:
        out.append(f"{robot.name}: {contact}")
    excess: Any = result.metrics.as_dict().get("exceeds_effort_limits")
    if excess:
        joints = ", ".join(f"{e['joint']} {e['max_abs_tau']:.4g} > {e['limit']:.4g}" for e in excess)
        out.append(
            f"{robot.name}: torques exceed the URDF effort limits (max |tau| > limit, N m): {joints} "
            "(set [sim] tau_limit = 'urdf' to enforce them)"
        )
    support: Any = result.metrics.as_dict().get("min_support_margin")
    if support is not None and support < 0:
        when = result.metrics.as_dict().get("t_support_margin_negative")
        out.append(
            f"{robot.name}: the motion needs the ground to pull on the base from t = {when:.4g} s (support margin "
            f"{support:.3g} m < 0: the ZMP leaves the wheels' and casters' polygon; a real base would tip, "
            "docs/sim_to_sim.md)"
        )
    solver: Any = result.head.get("solver")
    if solver and solver.get("fallbacks"):
        out.append(
            f"{result.head.get('controller', {}).get('kind', 'the controller')}: {solver['fallbacks']} of "
            f"{solver['steps']} steps' QPs not solved (the previous stage's plan applied, the torque limits held "
            "by the safety clip; summary key 'solver')"
        )
    changes: Any = result.tail.get("plant", {}).get("inertia_changes")
    if changes:

        def moments(x: list[float]) -> str:
            return "(" + ", ".join(f"{v:.4g}" for v in x) + ")"

        text = "; ".join(f"{c['link']} {c['reason']} {moments(c['before'])} -> {moments(c['after'])}" for c in changes)
        out.append(
            f"{robot.source.source}: the MuJoCo plant runs {len(changes)} inertia(s) changed to a rigid body's "
            f"(docs/sim_to_sim.md): {text}"
        )
    return out


def print_warnings(result: RunResult, stream: TextIO | None = None) -> None:
    """Print :func:`run_warnings` on ``stream`` (default stderr), each as ``mmpc: warning: <line>``."""
    stream = sys.stderr if stream is None else stream
    for line in run_warnings(result):
        stream.write(f"mmpc: warning: {line}\n")
