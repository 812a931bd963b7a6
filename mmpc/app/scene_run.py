"""The scene of a spec (``[scene]``) and the clearance every run reports.

:func:`scene_of` builds the :class:`~mmpc.scene.CollisionScene` of ``[scene]`` for a robot; :func:`with_clearance`
adds a run's clearance to its result: ``metrics.min_clearance`` [m] with ``metrics.min_clearance_at`` (when,
which pair, which kind, where), ``metrics.collisions`` (number of contact intervals) and
``metrics.collision_intervals``; the time series goes into the recording's ``metadata["clearance"]`` and the
obstacles into ``metadata["scene"]["obstacles"]`` (the HTML draws them and marks the contacts).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

from mmpc.app.results import RunResult
from mmpc.app.spec import Spec
from mmpc.errors import MmpcError, SpecError
from mmpc.robot import Robot, reload_robot
from mmpc.scene import ClearanceReport, CollisionScene, Obstacle, as_obstacle, clearance_of, has_collision_tags

__all__ = ["CLEARANCE_KEY", "clearance_warning", "is_mobile", "obstacles_of", "scene_of", "with_clearance"]

#: The extras / metadata key of the clearance.
CLEARANCE_KEY = "clearance"


def is_mobile(spec: Spec, robot: Robot) -> bool:
    """A mobile robot: a planar root (x, y, yaw) or a composed mobile manipulator."""
    return robot.source.root_joint in ("planar", "planar_se2") or spec.robot.arm is not None


def obstacles_of(spec: Spec) -> list[Obstacle]:
    """The obstacles of ``[scene]`` (validated by the schema)."""
    out = []
    for i, table in enumerate(spec.scene.obstacles or ()):
        try:
            out.append(as_obstacle(dict(table), i))
        except MmpcError as exc:
            raise spec.error("scene", "obstacles", f"obstacle {i}: {exc}") from None
    return out


def scene_of(spec: Spec, robot: Robot) -> CollisionScene:
    """The collision scene of ``[scene]`` for ``robot`` (ground by default for a mobile robot)."""
    s = spec.scene
    ground = is_mobile(spec, robot) if s.ground is None else bool(s.ground)
    if robot.visual_model is None and not has_collision_tags(robot):
        robot = _with_visuals(robot)  # the fallback geometry
    srdf = None if s.srdf is None else spec.resolve(s.srdf)
    try:
        return CollisionScene(robot, obstacles_of(spec), ground=ground, srdf=srdf, self_collision=s.self_collision)
    except MmpcError as exc:
        raise SpecError(f"{spec.where('scene')}: {exc}") from None


def _with_visuals(robot: Robot) -> Robot:
    """``robot`` reloaded with its visual geometry (the fallback collision geometry), its changes replayed."""
    return reload_robot(robot.source, load_visuals=True)


def with_clearance(spec: Spec, result: RunResult) -> RunResult:
    """``result`` with its clearance (module docstring); a scene already built by the runner is reused."""
    scene = result.extras.get("collision_scene")
    if not isinstance(scene, CollisionScene):
        scene = scene_of(spec, result.robot)
    rec = result.recording
    start = time.perf_counter()
    report = clearance_of(scene, rec.t, rec.q, spec.scene.rate)
    seconds = time.perf_counter() - start
    meta = dict(rec.metadata)
    record = report.as_record()
    record["seconds"] = seconds
    meta[CLEARANCE_KEY] = record
    view: dict[str, Any] = dict(meta.get("scene") or {})
    view["obstacles"] = [o.as_dict() for o in scene.obstacles]
    view["contacts"] = [c.as_dict() for c in report.contacts]
    meta["scene"] = view
    rec = dataclasses.replace(rec, metadata=meta)
    extras = {**result.extras, CLEARANCE_KEY: report, "collision_scene": scene}
    extra_metrics = {**result.extra_metrics, **report.metrics()}
    described = {**scene.describe(), "rate": report.rate, "clearance_seconds": seconds}
    described["plan"] = result.extras.get("scene_plan")
    head = {**result.head, "scene": described}
    return dataclasses.replace(result, recording=rec, extras=extras, extra_metrics=extra_metrics, head=head)


def clearance_warning(result: RunResult) -> str | None:
    """The stderr line of a run that touched the world (None otherwise)."""
    report = result.extras.get(CLEARANCE_KEY)
    return report.warning() if isinstance(report, ClearanceReport) else None
