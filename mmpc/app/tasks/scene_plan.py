"""``[scene] plan = true`` for a mobile-manipulator task: the two-phase plan made collision-aware.

1. The start configuration must be collision-free (ground, obstacles, itself): else a one-line error.
2. The standoff point M: the thesis construction (eq. 4.12-4.14) when the robot fits there — the base at M
   facing N with the arm in its start posture clears the obstacles by ``[scene] margin``, and the arm's goal
   there (the IK from that pose) is collision-free —; else the nearest such pose on circles about N's ground
   point (radii R, 0.75 R, 1.25 R, 0.5 R, 1.5 R; every 5 degrees), within the arm's reach (the IK succeeds).
   None: "no collision-free standoff" before simulating.
3. The base path: the thesis's straight line when M is the thesis's and the line clears the obstacles by the
   margin (checked every 5 cm), else a path planned by OMPL (:func:`mmpc.scene.base_path.plan_base_path`,
   Dubins, turning radius 1 m, the arm in its start posture), which the tracked point C follows with the
   task's time law (``reference = "line"``: constant speed in ``travel_time``; ``"ruckig"``: v/a/j limits).
4. The arm: its direct motion to the goal (the joint-space segment, every 0.01 rad) is checked at the nominal
   pose, and its smallest clearance reported (``scene.arm_direct_min_clearance``); the executed motion is the
   controller's response, measured by the run's clearance.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from mmpc.app.scene_run import scene_of
from mmpc.app.spec import Spec
from mmpc.errors import PlanningError, SpecError
from mmpc.plan.standoff import Standoff
from mmpc.plan.trajectory import Reference
from mmpc.plan.two_phase import Phase, Plan
from mmpc.robot import Robot
from mmpc.scene import CollisionScene
from mmpc.scene.base_path import PathReference, plan_base_path, segment_is_free, tracked_point_path

__all__ = ["ARM_RESOLUTION", "PATH_RESOLUTION", "TURNING_RADIUS", "plan_in_scene"]

#: Resolution [m] at which base poses are checked along a path.
PATH_RESOLUTION = 0.05
#: Resolution [rad] (largest joint step) at which the arm's direct motion is checked.
ARM_RESOLUTION = 0.01
#: Turning radius [m] of the Dubins paths of a differential drive.
TURNING_RADIUS = 1.0
_RADII = (1.0, 0.75, 1.25, 0.5, 1.5)


def _pose_q(q0: np.ndarray, pose: np.ndarray, arm_q: list[int] | None = None, arm: np.ndarray | None = None) -> np.ndarray:
    q = q0.copy()
    q[:3] = pose
    if arm_q is not None and arm is not None:
        q[arm_q] = arm
    return q


def plan_in_scene(
    spec: Spec, robot: Robot, plan: Plan, q0: np.ndarray, offset: list[float], arm_names: list[str]
) -> tuple[Plan, CollisionScene, dict[str, Any]]:
    """The collision-aware plan (module docstring), the scene, and what was planned (JSON-ready)."""
    t_start = time.perf_counter()
    scene = scene_of(spec, robot)
    margin = float(spec.scene.margin)
    where = spec.where("scene")
    c = scene.closest(q0)
    if c is not None and c.distance < 0.0:
        raise SpecError(
            f"{where}: the start configuration is in collision: {c.links[0]} and {c.links[1]} ({c.kind}) "
            f"penetrate by {-c.distance:.4g} m (give a collision-free [task] q0_arm / base_start)"
        )
    arm_q = [robot.model.idx_qs[robot.model.getJointId(j)] for j in arm_names]
    n = plan.target

    def pose_free(x: float, y: float, th: float) -> bool:
        return scene.min_distance(_pose_q(q0, np.array([x, y, th])), ("obstacle",)) >= margin

    def fits(pose: np.ndarray) -> np.ndarray | None:
        """The arm goal at ``pose`` when the robot fits there (module docstring), else None."""
        if not pose_free(*pose):
            return None
        try:
            goal = plan.arm_goal_at(pose)
        except PlanningError:
            return None
        return goal if scene.min_distance(_pose_q(q0, pose, arm_q, goal)) >= 0.0 else None

    nominal = plan.nominal_base_pose
    goal = fits(nominal)
    moved = goal is None
    if moved:
        r0 = float(np.hypot(*(n[:2] - nominal[:2])))
        cands = []
        for k in _RADII:
            for phi in np.deg2rad(np.arange(0.0, 360.0, 5.0)):
                m = n[:2] - k * r0 * np.array([np.cos(phi), np.sin(phi)])
                cands.append((float(np.linalg.norm(m - nominal[:2])), m, float(phi)))
        cands.sort(key=lambda x: x[0])
        for _, m, phi in cands:
            pose = np.array([m[0], m[1], phi])
            goal = fits(pose)
            if goal is not None:
                nominal = pose
                break
        if goal is None:
            raise PlanningError(
                f"no collision-free standoff within reach of the target N = {n.tolist()}: the robot does not fit "
                f"(obstacles within [scene] margin = {margin:g} m) or the arm's goal collides at every candidate "
                "(the target is enclosed)"
            )
    a = plan.base_start
    theta0 = float(q0[2])
    info: dict[str, Any] = {"margin": margin, "standoff_moved": moved}
    straight = not moved and segment_is_free(pose_free, a, nominal[:2], PATH_RESOLUTION)
    base_ref: Reference = plan.phases[0].reference
    if straight:
        info["base_path"] = {"planner": "straight line (free)", "length": float(np.linalg.norm(nominal[:2] - a))}
    else:
        pts = np.vstack([np.column_stack([a, nominal[:2]]).T, [[c_.xyz[0], c_.xyz[1]] for c_ in scene.obstacles]])
        pad = 3.0 + 2.0 * TURNING_RADIUS
        bounds = (pts[:, 0].min() - pad, pts[:, 0].max() + pad, pts[:, 1].min() - pad, pts[:, 1].max() + pad)
        path = plan_base_path(
            pose_free,
            np.array([a[0], a[1], theta0]),
            nominal,
            bounds,
            space="dubins",
            turning_radius=TURNING_RADIUS,
            resolution=PATH_RESOLUTION,
            seed=spec.scene.seed,
            time_limit=spec.scene.planning_time,
        )
        c_path = tracked_point_path(path.poses, offset)
        task = spec.task
        if task.reference == "ruckig":
            base_ref = PathReference(
                c_path, limits=(float(task.v_max), float(task.a_max), float(task.j_max)), min_duration=task.travel_time
            )
        else:
            if task.travel_time is None:
                raise spec.error("task", "travel_time", "missing (the time to travel the planned base path, s)")
            base_ref = PathReference(c_path, duration=float(task.travel_time))
        info["base_path"] = {
            "planner": "OMPL RRT-Connect, Dubins",
            "turning_radius": TURNING_RADIUS,
            "length": path.length,
            "seconds": path.seconds,
            "poses": len(path.poses),
            "seed": spec.scene.seed,
        }
    # the arm's direct motion, checked at the nominal pose
    q_start = q0[arm_q]
    steps = max(2, int(np.ceil(np.abs(goal - q_start).max() / ARM_RESOLUTION)) + 1)
    arm_min = min(
        scene.min_distance(_pose_q(q0, nominal, arm_q, q_start + s * (goal - q_start))) for s in np.linspace(0, 1, steps)
    )
    info["arm_direct_min_clearance"] = float(arm_min)
    base = plan.phases[0]
    phases = (dataclasses.replace(base, reference=base_ref), *plan.phases[1:])
    if moved:
        from mmpc.plan.trajectory import JointSetpoint

        arm = plan.phases[1]
        phases = (phases[0], dataclasses.replace(arm, reference=JointSetpoint(goal)), *plan.phases[2:])
    so = Standoff(nominal[:2].copy(), float(nominal[2]), float(np.linalg.norm(nominal[:2] - a)))
    new = dataclasses.replace(plan, phases=phases, standoff=so, nominal_base_pose=nominal.copy(), q_arm_goal=goal)
    info["standoff"] = nominal.tolist()
    info["seconds"] = time.perf_counter() - t_start
    return new, scene, info
