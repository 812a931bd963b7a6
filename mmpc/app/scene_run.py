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
from mmpc.errors import MmpcError, RobotLoadError, SpecError
from mmpc.robot import Robot, reload_robot
from mmpc.scene import (
    ClearanceReport,
    CollisionScene,
    Obstacle,
    as_obstacle,
    clearance_of,
    has_collision_tags,
    read_srdf,
)

__all__ = [
    "CLEARANCE_KEY",
    "check_srdf",
    "clearance_warning",
    "is_mobile",
    "obstacles_of",
    "scene_of",
    "with_clearance",
]

#: The extras / metadata key of the clearance.
CLEARANCE_KEY = "clearance"
#: The extras key of the reason a run has no clearance.
SKIPPED_KEY = "clearance_skipped"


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


def check_srdf(spec: Spec) -> None:
    """``[scene] srdf`` exists and is XML (a SpecError otherwise), checked before a run; its links are checked
    against the robot when the scene is built."""
    if spec.scene.srdf is not None:
        try:
            read_srdf(spec.resolve(spec.scene.srdf))
        except MmpcError as exc:
            raise SpecError(f"{spec.where('scene')}: {exc}") from None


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


def _without_seconds(x: Any) -> Any:
    """``x`` without its ``seconds`` entries (wall-clock times), at any depth: a run's JSON is the same every time."""
    if isinstance(x, dict):
        return {k: _without_seconds(v) for k, v in x.items() if k != "seconds"}
    if isinstance(x, list):
        return [_without_seconds(v) for v in x]
    return x


def with_clearance(spec: Spec, result: RunResult) -> RunResult:
    """``result`` with its clearance (module docstring); a scene already built by the runner is reused.

    The wall-clock costs (the clearance's, the planners') stay out of the summary, which is the same for the same
    spec every time: ``result.extras["clearance_seconds"]`` and ``result.extras["scene_plan"]`` keep them
    (bench/scene.py prints them). A robot whose collision geometry cannot be loaded (its meshes missing) and a
    spec without a ``[scene]`` section runs without a clearance: ``scene.clearance`` is ``None`` with the reason,
    and a warning line says so; with a ``[scene]`` section it is the loading error."""
    scene = result.extras.get("collision_scene")
    if not isinstance(scene, CollisionScene):
        try:
            scene = scene_of(spec, result.robot)
        except RobotLoadError as exc:
            if spec.section("scene"):
                raise
            reason = f"clearance not computed: its collision geometry did not load ({exc})"
            head = {**result.head, "scene": {"clearance": None, "note": reason}}
            return dataclasses.replace(result, head=head, extras={**result.extras, SKIPPED_KEY: reason})
    rec = result.recording
    start = time.perf_counter()
    report = clearance_of(scene, rec.t, rec.q, spec.scene.rate)
    seconds = time.perf_counter() - start
    meta = dict(rec.metadata)
    meta[CLEARANCE_KEY] = report.as_record()
    view: dict[str, Any] = dict(meta.get("scene") or {})
    view["obstacles"] = [o.as_dict() for o in scene.obstacles]
    view["contacts"] = [c.as_dict() for c in report.contacts]
    meta["scene"] = view
    rec = dataclasses.replace(rec, metadata=meta)
    extras = {**result.extras, CLEARANCE_KEY: report, "collision_scene": scene, "clearance_seconds": seconds}
    extra_metrics = {**result.extra_metrics, **report.metrics()}
    described = {**scene.describe(), "rate": report.rate}
    described["plan"] = _without_seconds(result.extras.get("scene_plan"))
    head = {**result.head, "scene": described}
    return dataclasses.replace(result, recording=rec, extras=extras, extra_metrics=extra_metrics, head=head)


def clearance_warning(result: RunResult) -> str | None:
    """The stderr line of a run that touched the world, or whose clearance could not be computed (None
    otherwise)."""
    skipped = result.extras.get(SKIPPED_KEY)
    if isinstance(skipped, str):
        return skipped
    report = result.extras.get(CLEARANCE_KEY)
    return report.warning() if isinstance(report, ClearanceReport) else None
