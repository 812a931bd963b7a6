"""The support (tip-over) margin of a mobile-manipulator run (:mod:`mmpc.support`), in its metrics."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pinocchio as pin

from mmpc.app.spec import Spec
from mmpc.base import DiffDriveModel
from mmpc.errors import ParameterError, RobotLoadError
from mmpc.plan import Plan, Reference, StraightLine, TimeScaled
from mmpc.sim import Recording
from mmpc.support import (
    SupportPolygon,
    acceleration_friction_needed,
    support_acceleration_limit,
    support_polygon,
    support_time_scale,
    support_trace,
)

__all__ = [
    "ARM_UNIT_DURATION",
    "SUPPORT_EVERY",
    "polygon_of",
    "support_arm_phase",
    "support_base_limit",
    "with_support_margin",
]

#: The support margin of a run is evaluated every this many samples (and at the last one): 5 ms at dt = 1 ms.
SUPPORT_EVERY = 5


def polygon_of(plant: Any) -> SupportPolygon | None:
    """The support polygon of a differential drive with shapes; None for another base, or one whose shapes span
    no polygon (no caster: nothing to tip over, or nothing to measure)."""
    if not isinstance(plant, DiffDriveModel) or plant.robot.visual_model is None:
        return None
    try:
        return support_polygon(plant)
    except RobotLoadError:
        return None


def with_support_margin(m: Any, plant: Any, rec: Recording) -> Any:
    """``m`` (mobile-manipulator metrics) with the support margin of the recorded motion on ``plant``'s model
    (the robot the plant simulates: its masses, the recording's q, w and a)."""
    polygon = polygon_of(plant)
    if polygon is None or not len(rec):
        return m
    trace = support_trace(plant, rec.t, rec.q, rec.w, rec.a, polygon, every=SUPPORT_EVERY)
    return dataclasses.replace(m, **trace.as_dict())


#: The unscaled arm motion of a set-point arm phase shaped for support: the straight joint segment with a quintic
#: time law in this time [s]; :func:`support_arm_phase` slows it (k >= 1) until its ZMP keeps the margin.
ARM_UNIT_DURATION = 1.0


def _polygon_or_error(spec: Spec, plant: Any) -> SupportPolygon:
    polygon = polygon_of(plant)
    if polygon is None:
        raise spec.error(
            "task",
            "support_margin",
            "needs a differential drive whose shapes give a support polygon (its wheels and a caster touching the "
            "ground)",
        )
    return polygon


def _arm_q(plant: Any, arm_names: list[str]) -> np.ndarray:
    model = plant.robot.model
    return np.array([model.idx_qs[model.getJointId(j)] for j in arm_names], dtype=int)


def support_base_limit(spec: Spec, plant: Any, arm_names: list[str]) -> tuple[Spec, dict[str, Any]]:
    """``[task] support_margin``, the base: the spec with ``a_max`` the tip-over limit of the robot at rest in its
    start posture (:func:`mmpc.support.support_acceleration_limit`) when absent; a SpecError when the given one
    exceeds it or the reference is not ruckig. Returns the spec and the support's report."""
    task = spec.task
    margin = float(task.support_margin)
    polygon = _polygon_or_error(spec, plant)
    if task.mode != "two_phase":
        raise spec.error(
            "task", "mode", f"'{task.mode}' with support_margin: only the two-phase task's references are shaped"
        )
    if task.reference != "ruckig":
        raise spec.error(
            "task",
            "reference",
            f"'{task.reference}' with support_margin: the line starts at speed from rest (an unbounded acceleration "
            "tips the base); use reference = 'ruckig' (v_max, j_max; a_max is derived from the support)",
        )
    if task.q0_arm is None:
        raise spec.error("task", "q0_arm", "missing (the support limit is the start posture's)")
    q = pin.neutral(plant.robot.model)
    q[_arm_q(plant, arm_names)] = np.asarray(task.q0_arm, dtype=float)
    try:
        limit = support_acceleration_limit(plant, q, margin, polygon)
    except ParameterError as exc:
        raise spec.error("task", "support_margin", f"{margin:g} m: {exc}") from None
    given = task.a_max
    if given is not None and float(given) > limit:
        raise spec.error(
            "task",
            "a_max",
            f"{float(given):g} m/s² tips the base: the start posture keeps support_margin = {margin:g} m up to "
            f"{limit:.4g} m/s² (omit a_max to use it)",
        )
    a_max = limit if given is None else float(given)
    info = {
        "margin": margin,
        "base_a_limit": limit,
        "base_a_max": a_max,
        "base_friction_needed": acceleration_friction_needed(plant, q, a_max),
        "polygon": polygon.points.tolist(),
    }
    return dataclasses.replace(spec, task=dataclasses.replace(task, a_max=a_max)), info


def support_arm_phase(
    spec: Spec, plant: Any, plan: Plan, q0: np.ndarray, arm_names: list[str], info: dict[str, Any]
) -> Plan:
    """``[task] support_margin``, the arm: the arm phase as a trajectory (a set point becomes the straight joint
    segment with a quintic law in :data:`ARM_UNIT_DURATION`; a planned trajectory is kept), slowed by the least
    k >= 1 whose predicted ZMP (the base at rest at the nominal pose) keeps the margin
    (:func:`mmpc.support.support_time_scale`), re-planned from the actual pose at the switch with the same k.
    ``info`` gets the time scale, the arm phase's duration and the predicted margin."""
    margin = float(spec.task.support_margin)
    polygon = _polygon_or_error(spec, plant)
    joints_q = _arm_q(plant, arm_names)
    q_start = q0[joints_q]
    arm = plan.phases[1]
    ref = arm.reference
    replan = arm.replan
    constant = getattr(ref, "constant_goal", None)  # the references' capability (mmpc.plan.trajectory)
    if constant is not None and constant() is not None:

        def segment(goal: np.ndarray) -> Reference:
            return StraightLine(q_start, goal, ARM_UNIT_DURATION, "quintic")

        ref = segment(np.asarray(plan.q_arm_goal, dtype=float))
        replan = None if arm.replan is None else (lambda pose: segment(np.asarray(plan.arm_goal_at(pose))))
        motion = "the straight joint segment, quintic"
    else:
        motion = "the planned arm trajectory"
    q = np.array(q0, dtype=float)
    try:
        k, predicted = support_time_scale(plant, q, joints_q, ref, margin, polygon)
    except ParameterError as exc:
        raise spec.error(
            "task",
            "support_margin",
            f"{margin:g} m, the arm phase ({motion}): {exc}; the path itself tips the base, not its speed "
            "(a smaller support_margin, another q0_arm or a scene the arm can pass otherwise)",
        ) from None
    scaled = None if replan is None else (lambda pose: TimeScaled(replan(pose), k))
    new_arm = dataclasses.replace(arm, reference=TimeScaled(ref, k), replan=scaled)
    info.update(
        arm_motion=f"{motion}, time-scaled",
        arm_time_scale=k,
        arm_duration=k * ref.duration,
        predicted_arm_margin=predicted,
    )
    return dataclasses.replace(plan, phases=(plan.phases[0], new_arm, *plan.phases[2:]))
