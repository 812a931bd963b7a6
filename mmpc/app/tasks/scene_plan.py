"""``[scene] plan = true`` for a mobile-manipulator task: the two-phase plan made collision-aware.

0. Without ``[task] q0_arm`` the arm starts in a transport posture chosen from the robot
   (:func:`transport_posture`: clear of the ground and itself, the most compact about the base's axis).
1. The start configuration must be collision-free (ground, obstacles, itself): else a one-line error.
2. The standoff point M: the thesis construction (eq. 4.12-4.14) when the robot fits there — the base at M
   facing N with the arm in its start posture clears the obstacles by ``[scene] margin``, and the arm's goal
   there (the IK from that pose) is collision-free —; else the nearest such pose on circles about N's ground
   point (radii R, 0.75 R, 1.25 R, 0.5 R, 1.5 R; every 5 degrees), within the arm's reach (the IK succeeds).
   None: "no collision-free standoff" before simulating.
3. The base path: the thesis's straight line when M is the thesis's and the line clears the obstacles by the margin
   (checked every 5 cm), else a path planned by OMPL (:func:`mmpc.scene.base_path.plan_base_path`; Dubins, turning
   radius ``[scene] turning_radius``, for a base with two drive inputs; plain SE(2) for a holonomic one, whose
   heading reference is then the path's headings: :meth:`~mmpc.scene.base_path.PathReference.heading_reference`;
   the arm in its start posture), which the tracked point C follows with the task's time law (``reference =
   "line"``: constant speed in ``travel_time``; ``"ruckig"``: v/a/j limits). In ``"whole_body"`` mode every pose
   is checked with the arm in its goal posture too (it reaches it early in the drive).
4. The arm (``mode = "two_phase"``), what is checked being what runs: with a PD law on a computed torque
   (``arm_gains``), the set point's predicted swing (:func:`mmpc.scene.arm_swing.pd_step_path`) checked every
   :data:`ARM_RESOLUTION` at the nominal pose — the obstacles and the ground kept at the margin, or at the start's
   and the goal's own clearance when less, itself at 0 —: free, the arm moves to its set point as in the thesis.
   Else the straight joint-space segment, checked the same way, tracked as a retimed trajectory when free; else a
   motion planned by RRT-Connect, shortcut and re-checked (:func:`mmpc.scene.arm_path.plan_arm_path`). A
   trajectory is retimed under 0.9 × the arm's URDF torque limits and the speed limit ``[scene] arm_v_max``
   (each segment from rest to rest by :func:`mmpc.plan.retime_waypoints`, chained) and
   tracked after the switch, its last waypoint the goal
   re-solved from the base's actual pose. In ``"whole_body"`` mode the arm reaches while the base drives: with a
   PD law its predicted swing is checked at the base's reference pose of each time (a PlanningError when it
   collides), else the run's clearance checks it.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any, Literal

import numpy as np
import pinocchio as pin

from mmpc.app.scene_run import scene_of
from mmpc.app.spec import Spec
from mmpc.control.laws import PDGains
from mmpc.errors import PlanningError, SpecError
from mmpc.plan.retime import retime_waypoints
from mmpc.plan.standoff import Standoff
from mmpc.plan.trajectory import JointSetpoint, Reference
from mmpc.plan.two_phase import Phase, Plan
from mmpc.robot import Robot
from mmpc.scene import CollisionScene
from mmpc.scene.arm_path import ChainReference, plan_arm_path
from mmpc.scene.arm_path import segment_is_free as arm_segment_is_free
from mmpc.scene.arm_swing import pd_step_path
from mmpc.scene.base_path import PathReference, plan_base_path, segment_is_free, tracked_point_path

__all__ = [
    "ARM_RESOLUTION",
    "ARM_RETIME_GRIDPOINTS",
    "ARM_TORQUE_MARGIN",
    "PATH_RESOLUTION",
    "TRANSPORT_SAMPLES",
    "plan_in_scene",
    "transport_posture",
]

#: Resolution [m] at which base poses are checked along a path.
PATH_RESOLUTION = 0.05
#: Resolution [rad] (largest joint step) at which the arm's direct motion is checked.
ARM_RESOLUTION = 0.01
_RADII = (1.0, 0.75, 1.25, 0.5, 1.5)


def _pose_q(
    q0: np.ndarray, pose: np.ndarray, arm_q: list[int] | None = None, arm: np.ndarray | None = None
) -> np.ndarray:
    q = q0.copy()
    q[:3] = pose
    if arm_q is not None and arm is not None:
        q[arm_q] = arm
    return q


def plan_in_scene(
    spec: Spec,
    robot: Robot,
    plan: Plan,
    q0: np.ndarray,
    offset: list[float],
    arm_names: list[str],
    n_drive: int = 2,
    arm_gains: PDGains | None = None,
) -> tuple[Plan, CollisionScene, dict[str, Any]]:
    """The collision-aware plan (module docstring), the scene, and what was planned (JSON-ready).

    ``n_drive``: the base's number of drive inputs; 2 (a differential drive) plans in a Dubins space, more (a
    holonomic base) in plain SE(2). ``arm_gains``: the arm law's set-point gains (kp, kd) when it is a PD on a
    computed torque (:meth:`mmpc.control.laws.PDLaw.pd_gains`), which makes its set-point swing predictable
    (:func:`mmpc.scene.arm_swing.pd_step_path`); ``None`` otherwise.
    """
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

    base_margins = {"obstacle": margin}

    def pose_free(x: float, y: float, th: float) -> bool:
        return scene.clears(_pose_q(q0, np.array([x, y, th])), base_margins)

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
    assert goal is not None  # found above, or raised
    # the postures the arm has while the base drives: the transport posture; in whole-body mode also its goal
    # (the arm reaches it early in the drive and keeps it)
    postures = [q0[arm_q]] + ([goal] if spec.task.mode == "whole_body" else [])

    def path_free(x: float, y: float, th: float) -> bool:
        pose = np.array([x, y, th])
        return all(scene.clears(_pose_q(q0, pose, arm_q, p), base_margins) for p in postures)

    if n_drive != 2 and "turning_radius" in spec.sections.get("scene", {}):
        raise spec.error(
            "scene",
            "turning_radius",
            f"applies to a base with two drive inputs (a Dubins path); this base has {n_drive} (holonomic: its path "
            "is planned in SE(2))",
        )
    a = plan.base_start
    theta0 = float(q0[2])
    info: dict[str, Any] = {"margin": margin, "standoff_moved": moved}
    straight = not moved and segment_is_free(path_free, a, nominal[:2], PATH_RESOLUTION)
    base_ref: Reference = plan.phases[0].reference
    th_ref: tuple[np.ndarray, np.ndarray] | None = None  # C's arc length -> the base's heading (a planned path)
    if straight:
        info["base_path"] = {"planner": "straight line (free)", "length": float(np.linalg.norm(nominal[:2] - a))}
    else:
        pts = np.vstack([np.column_stack([a, nominal[:2]]).T, [[c_.xyz[0], c_.xyz[1]] for c_ in scene.obstacles]])
        radius = float(spec.scene.turning_radius)
        space: Literal["dubins", "se2"] = "dubins" if n_drive == 2 else "se2"
        pad = 3.0 + 2.0 * radius
        bounds = (pts[:, 0].min() - pad, pts[:, 0].max() + pad, pts[:, 1].min() - pad, pts[:, 1].max() + pad)
        path = plan_base_path(
            path_free,
            np.array([a[0], a[1], theta0]),
            nominal,
            bounds,
            space=space,
            turning_radius=radius,
            resolution=PATH_RESOLUTION,
            seed=spec.scene.seed,
            time_limit=spec.scene.planning_time,
        )
        c_path = tracked_point_path(path.poses, offset)
        th_ref = (
            np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c_path, axis=0), axis=1))]),
            np.unwrap(path.poses[:, 2]),
        )
        # a holonomic base tracks the path's headings too (PoseTracking): the checked poses are the driven ones
        headings = path.poses[:, 2] if space == "se2" else None
        task = spec.task
        if task.reference == "ruckig":
            base_ref = PathReference(
                c_path,
                limits=(float(task.v_max), float(task.a_max), float(task.j_max)),
                min_duration=task.travel_time,
                headings=headings,
            )
        else:
            if task.travel_time is None:
                raise spec.error("task", "travel_time", "missing (the time to travel the planned base path, s)")
            base_ref = PathReference(c_path, duration=float(task.travel_time), headings=headings)
        info["base_path"] = {
            "planner": f"OMPL RRT-Connect, {'Dubins' if space == 'dubins' else 'SE(2)'}",
            **({"turning_radius": radius} if space == "dubins" else {"heading": "interpolated along the path"}),
            "length": path.length,
            "seconds": path.seconds,
            "poses": len(path.poses),
            "seed": spec.scene.seed,
        }
    # the arm's motion, checked (and planned when the direct one collides) at the nominal pose
    arm_info, arm_phase = _arm_motion(spec, robot, scene, plan, q0, arm_q, nominal, goal, margin, arm_gains)
    if spec.task.mode == "whole_body":
        arm_info = _whole_body_swing(scene, q0, arm_q, nominal, goal, margin, arm_gains, base_ref, th_ref, offset)
    info["arm"] = arm_info
    base = plan.phases[0]
    phases = (dataclasses.replace(base, reference=base_ref), arm_phase, *plan.phases[2:])
    so = Standoff(nominal[:2].copy(), float(nominal[2]), float(np.linalg.norm(nominal[:2] - a)))
    new = dataclasses.replace(plan, phases=phases, standoff=so, nominal_base_pose=nominal.copy(), q_arm_goal=goal)
    info["standoff"] = nominal.tolist()
    info["seconds"] = time.perf_counter() - t_start
    return new, scene, info


#: Fraction of the torque and speed limits a planned arm motion is retimed to.
ARM_TORQUE_MARGIN = 0.9

#: TOPP-RA grid segments per segment of an arm motion. 100 (the retiming this task always had): the ramp to the
#: speed limit spans at least 1 % of a segment, so the arm's torque peaks stay well below the limit (the sphere
#: case of bench/scene.py: 44 N m, 9.17 s); :func:`mmpc.plan.retime_waypoints`' default of 400 gives 9.04 s with
#: peaks at the 90 N m limit, a harder push on the base the decoupled controllers ignore.
ARM_RETIME_GRIDPOINTS = 100


def _retime_segments(
    arm: Robot, waypoints: np.ndarray, tau_max: np.ndarray, v_max: np.ndarray, margin: float
) -> ChainReference:
    """A checked piecewise-linear arm path as a reference: each segment the fastest motion along it from rest to
    rest under ``margin`` × ``tau_max`` [N m] and ``v_max`` [rad/s] (:func:`mmpc.plan.retime_waypoints` on its two
    ends, :data:`ARM_RETIME_GRIDPOINTS`, plant-checked), chained. Rest at every waypoint keeps the reference
    exactly on the segments that were checked for collisions; one retiming of the whole path would follow a
    spline through the waypoints, which leaves them."""
    parts = [
        retime_waypoints(
            arm, waypoints[k : k + 2], tau_max=tau_max, v_max=v_max, margin=margin, gridpoints=ARM_RETIME_GRIDPOINTS
        )
        for k in range(len(waypoints) - 1)
    ]
    return ChainReference(parts)


def _arm_motion(
    spec: Spec,
    robot: Robot,
    scene: CollisionScene,
    plan: Plan,
    q0: np.ndarray,
    arm_q: list[int],
    nominal: np.ndarray,
    goal: np.ndarray,
    margin: float,
    gains: PDGains | None = None,
) -> tuple[dict[str, Any], Phase]:
    """The arm phase (module docstring, 4.): the set point when the closed loop's predicted swing is free, the
    checked straight segment tracked as a trajectory when that is free, else a planned, retimed trajectory."""
    arm = plan.phases[1]
    q_start = q0[arm_q]
    margins = _arm_margins(scene, q0, arm_q, nominal, q_start, goal, margin)

    def free(q_arm: np.ndarray) -> bool:
        return scene.clears(_pose_q(q0, nominal, arm_q, q_arm), margins)

    setpoint = dataclasses.replace(arm, reference=JointSetpoint(goal))
    if spec.task.mode != "two_phase":
        return {}, setpoint  # the whole-body swing is checked by _whole_body_swing
    swing_collides = None
    if gains is not None and spec.task.support_margin is None:  # shaped for support: a trajectory, time-scaled
        swing = pd_step_path(q_start, goal, gains.kp, gains.kd, ARM_RESOLUTION)
        bad = next((k for k, x in enumerate(swing.q) if not free(x)), None)
        if bad is None:
            return {
                "motion": "set point: the closed loop's predicted swing checked (free)",
                "resolution": ARM_RESOLUTION,
                "checked": len(swing.q),
                "swing_time": float(swing.t[-1]),
            }, setpoint
        swing_collides = float(swing.t[bad])
    model = robot.model
    locked = [model.names[j] for j in range(1, model.njoints) if model.idx_qs[j] not in arm_q]
    arm_robot = robot.locked(locked, q0)
    v_idx = [model.idx_vs[model.getJointId(arm_robot.model.names[j])] for j in range(1, arm_robot.model.njoints)]
    tau = model.effortLimit[v_idx]
    vel = np.minimum(model.velocityLimit[v_idx], spec.scene.arm_v_max / ARM_TORQUE_MARGIN)

    def tracked(waypoints: np.ndarray, info: dict[str, Any]) -> tuple[dict[str, Any], Phase]:
        def retimed(last: np.ndarray) -> Reference:
            wp = waypoints.copy()
            wp[-1] = last
            return _retime_segments(arm_robot, wp, tau, vel, ARM_TORQUE_MARGIN)

        ref = retimed(goal)
        info = {
            **info,
            "resolution": ARM_RESOLUTION,
            "waypoints": waypoints.tolist(),
            "duration": ref.duration,
            "torque_margin": ARM_TORQUE_MARGIN,
            **({} if swing_collides is None else {"set_point_swing_collides_at": swing_collides}),
        }
        return info, dataclasses.replace(arm, reference=ref, replan=lambda pose: retimed(plan.arm_goal_at(pose)))

    if arm_segment_is_free(free, q_start, goal, ARM_RESOLUTION):
        # the segment that was checked is the one tracked (a set point's swing is not that segment)
        return tracked(np.array([q_start, goal]), {"motion": "straight segment (free), tracked as a trajectory"})
    lo, hi = model.lowerPositionLimit[arm_q], model.upperPositionLimit[arm_q]
    path = plan_arm_path(
        free,
        q_start,
        goal,
        lo,
        hi,
        resolution=ARM_RESOLUTION,
        seed=spec.scene.seed,
        time_limit=spec.scene.planning_time,
    )
    return tracked(
        path.waypoints, {"motion": "planned (OMPL RRT-Connect, shortcut, re-checked)", "seconds": path.seconds}
    )


def _arm_margins(
    scene: CollisionScene,
    q0: np.ndarray,
    arm_q: list[int],
    nominal: np.ndarray,
    q_start: np.ndarray,
    goal: np.ndarray,
    margin: float,
    start_pose: np.ndarray | None = None,
) -> dict[str, float]:
    """The ground and the obstacles kept at the margin, or at what the start and the goal keep when less; the
    robot itself at 0. The start at ``start_pose`` (default the nominal pose), the goal at the nominal pose."""
    ends = [
        _pose_q(q0, nominal if start_pose is None else start_pose, arm_q, q_start),
        _pose_q(q0, nominal, arm_q, goal),
    ]
    margins = {k: max(0.0, min([margin, *(scene.min_distance(x, (k,)) for x in ends)])) for k in ("obstacle", "ground")}
    margins["self"] = 0.0
    return margins


def _whole_body_swing(
    scene: CollisionScene,
    q0: np.ndarray,
    arm_q: list[int],
    nominal: np.ndarray,
    goal: np.ndarray,
    margin: float,
    gains: PDGains | None,
    base_ref: Reference,
    th_ref: tuple[np.ndarray, np.ndarray] | None,
    offset: list[float],
) -> dict[str, Any]:
    """Whole-body mode: the arm's predicted swing from q0 toward its goal (from t = 0, as the controller starts
    it), each posture at the base's reference pose of that time (C's reference, the heading along the planned
    path or the line's), checked like the arm's motion; a PlanningError when it collides. The times: the swing's
    samples (every ARM_RESOLUTION) and enough more that C moves at most PATH_RESOLUTION between two."""
    if gains is None:
        return {
            "motion": "whole body: the goal posture checked along the base path; the swing (a law that is "
            "not a PD on a computed torque) by the run's clearance only"
        }
    q_start = q0[arm_q]
    margins = _arm_margins(scene, q0, arm_q, nominal, q_start, goal, margin, start_pose=q0[:3])
    swing = pd_step_path(q_start, goal, gains.kp, gains.kd, ARM_RESOLUTION)
    t_end = float(swing.t[-1])
    grid = np.linspace(0.0, t_end, 201)
    v_peak = float(np.max(np.linalg.norm(base_ref.sample_many(grid).vel, axis=1)))
    n_extra = int(np.ceil(v_peak * t_end / PATH_RESOLUTION)) + 1
    ts = np.union1d(swing.t, np.linspace(0.0, t_end, n_extra))
    arm = np.column_stack([np.interp(ts, swing.t, swing.q[:, j]) for j in range(swing.q.shape[1])])
    c = base_ref.sample_many(ts).pos
    along = getattr(base_ref, "arc_length_at", None)
    if th_ref is not None and callable(along):
        s = np.array([along(float(t))[0] for t in ts])
        th = np.interp(s, th_ref[0], th_ref[1])
    else:
        th = np.full(ts.size, float(q0[2]))  # the straight line's heading
    ox, oy = offset
    x = c[:, 0] - np.cos(th) * ox + np.sin(th) * oy
    y = c[:, 1] - np.sin(th) * ox - np.cos(th) * oy
    for k in range(ts.size):
        q = _pose_q(q0, np.array([x[k], y[k], th[k]]), arm_q, arm[k])
        if not scene.clears(q, margins):
            by = scene.closest_by_kind(q)
            worst = min(
                (c_ for kind, c_ in by.items() if kind in margins), key=lambda c_: c_.distance - margins[c_.kind]
            )
            raise PlanningError(
                f"the whole-body arm swing (the closed loop's predicted path from q0_arm to the goal) collides "
                f"{ts[k]:.3g} s into the drive: {worst.links[0]} and {worst.links[1]} ({worst.kind}) at "
                f"{worst.distance:.4g} m, within the margin {margins[worst.kind]:g} m; use mode = 'two_phase' or "
                "another q0_arm"
            )
    return {
        "motion": "whole body: the goal posture checked along the base path, the closed loop's predicted swing "
        "along the base reference",
        "resolution": ARM_RESOLUTION,
        "checked": int(ts.size),
        "swing_time": t_end,
    }


#: Random postures drawn (seeded) when choosing a transport posture, then refined by as many perturbations.
TRANSPORT_SAMPLES = 2000


def transport_posture(spec: Spec, robot: Robot, joints: list[str]) -> np.ndarray:
    """The arm's start (transport) posture when ``[task] q0_arm`` is omitted with ``[scene] plan = true``.

    Among postures of ``joints`` (uniform within the joint limits, ±π where unbounded; seeded by ``[scene]
    seed``) that clear the ground by ``[scene] margin`` and the robot itself (by the margin too, for the pairs
    that are that far apart at the neutral configuration; >= 0 for the others, such as neighbouring wrist
    hulls) and the obstacles by the margin, with the base at its start pose, the one whose arm is the most
    compact: the smallest largest horizontal distance of its joints' origins and the end effector from the
    base's vertical axis (the footprint the base planner must fit), then refined by seeded perturbations. None
    found: a one-line error asking for ``q0_arm``.
    """
    scene = scene_of(spec, robot)
    model, data = robot.model, robot.data
    ids = [model.getJointId(j) for j in joints]
    idx = np.array([model.idx_qs[j] for j in ids])
    lo = np.where(np.isfinite(model.lowerPositionLimit[idx]), model.lowerPositionLimit[idx], -np.pi)
    hi = np.where(np.isfinite(model.upperPositionLimit[idx]), model.upperPositionLimit[idx], np.pi)
    lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    later = [j for j in range(1, model.njoints) if any(model.parents[j] == i or j == i for i in ids)]
    q = robot.neutral()
    a = np.asarray(spec.task.base_start if spec.task.base_start is not None else (0.0, 0.0), dtype=float)
    n = np.asarray(spec.task.target if spec.task.target is not None else (1.0, 0.0, 0.0), dtype=float)
    q[:3] = a[0], a[1], a[2] if a.size == 3 else np.arctan2(n[1] - a[1], n[0] - a[0])  # the start pose
    axis = q[:2].copy()
    margin = float(spec.scene.margin)
    # the ground at the margin; a self pair at the margin when it is that far apart at the neutral configuration
    # (else, a structural pair such as neighbouring wrist hulls, at 0)
    neutral = scene.neutral_distances()
    kinds = np.array(scene.pair_kind, dtype=object)
    margins = np.where((kinds == "ground") | (kinds == "obstacle"), margin, np.nan)
    margins = np.where(kinds == "self", np.where(neutral >= margin, margin, 0.0), margins)
    rng = np.random.default_rng(spec.scene.seed)

    def extent(c: np.ndarray) -> float:
        q[idx] = c
        if not scene.clears_each(q, margins):
            return np.inf
        pin.framesForwardKinematics(model, data, q)
        pts = [data.oMi[j].translation for j in later] + [data.oMf[robot.ee_frame_id].translation]
        return float(max(np.hypot(p[0] - axis[0], p[1] - axis[1]) for p in pts))

    best, score = None, np.inf
    for _ in range(TRANSPORT_SAMPLES):
        c = rng.uniform(lo, hi)
        s = extent(c)
        if s < score:
            best, score = c, s
    if best is None:
        raise spec.error(
            "task", "q0_arm", f"missing, and no posture of {len(joints)} arm joints clears the ground and the robot"
        )
    for k in range(TRANSPORT_SAMPLES):
        c = np.clip(best + rng.normal(0.0, 0.3 * (1.0 - k / TRANSPORT_SAMPLES) + 0.01, best.size), lo, hi)
        s = extent(c)
        if s < score:
            best, score = c, s
    return best
