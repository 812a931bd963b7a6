"""Render a run or a saved recording as one self-contained HTML animation.

The scene overlays (target N, standoff point M, planned base path) travel with the recording in
``metadata["scene"]`` (``markers``: name → xyz, ``paths``: name → list of xyz), so ``mmpc render`` of a file
draws what ``mmpc run --html`` draws. The actual base path is added from the recorded configurations when the
robot has a planar root; the end-effector trail is drawn by :func:`mmpc.viz.html.export_html`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from mmpc.compose import Composition, reload_composition
from mmpc.errors import MmpcError, RecordingError
from mmpc.robot import Robot, load_robot
from mmpc.sim.recording import Recording, load
from mmpc.viz.camera import camera_mode
from mmpc.viz.html import HtmlExport, export_html
from mmpc.viz.protocol import RunResult


def scene_overlays(rec: Recording, robot: Robot) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """(markers, paths) for the animation of ``rec``; each contact of the run (``scene.contacts``) is a marker
    at its deepest point named by its time interval."""
    scene: dict[str, Any] = rec.metadata.get("scene", {})
    markers = {k: np.asarray(v, dtype=float) for k, v in scene.get("markers", {}).items()}
    for c in scene.get("contacts", []):
        name = f"contact {c['pair'][0]}-{c['pair'][1]} t={c['t_start']:g}-{c['t_end']:g} s"
        markers[name] = np.asarray(c["point"], dtype=float)
    paths = {k: np.asarray(v, dtype=float) for k, v in scene.get("paths", {}).items()}
    if robot.source.root_joint == "planar" and len(rec) > 1:
        step = max(1, len(rec) // 2000)
        xy = rec.q[::step, :2]
        paths["actual base path"] = np.column_stack([xy, np.full(len(xy), 0.01)])
    return markers, paths


def robot_of(rec: Recording, where: str) -> Robot:
    """The robot a recording was made with, loaded with its visuals; a mismatch is a RecordingError."""
    meta = rec.metadata.get("robot")
    if not meta or "source" not in meta:
        raise RecordingError(f"{where}: the recording does not say which robot it was made with")
    try:
        if meta.get("composition"):  # a composed mobile manipulator: its recipe (mmpc.compose)
            composition = Composition.from_dict(meta["composition"])
            robot = reload_composition(composition, meta.get("ee_frame") or "", load_visuals=True)
        else:
            robot = load_robot(
                meta["source"], meta.get("root_joint"), meta.get("ee_frame"), package_dirs=meta.get("package_dirs", ())
            )
        for lock in meta.get("locked", ()):  # joints locked for the run ([robot] lock_joints)
            robot = robot.locked(list(lock["joints"]), np.asarray(lock["q"], dtype=float))
    except MmpcError as exc:
        raise RecordingError(f"{where}: cannot load its robot ({exc})") from None
    check_matches(rec, robot, where)
    return robot


def check_matches(rec: Recording, robot: Robot, where: str) -> None:
    """A recording of another robot (other nq or name) is refused before anything is drawn."""
    if rec.q.ndim != 2 or rec.q.shape[1] != robot.nq:
        raise RecordingError(
            f"{where}: recorded configurations have {rec.q.shape[-1]} values, robot {robot.name} has nq = {robot.nq}"
        )
    name = rec.metadata.get("robot", {}).get("name")
    if name is not None and name != robot.name:
        raise RecordingError(f"{where}: recorded with robot '{name}', not '{robot.name}'")


def _export(rec: Recording, robot: Robot, html: Path, fps: float, camera: str) -> HtmlExport:
    """The animation of ``rec`` on ``robot`` with the scene's overlays and obstacles."""
    markers, paths = scene_overlays(rec, robot)
    return export_html(
        robot,
        rec.t,
        rec.q,
        html,
        fps=fps,
        markers=markers,
        paths=paths,
        title=robot.name,
        camera=camera_mode(camera),
        obstacles=rec.metadata.get("scene", {}).get("obstacles", ()),
    )


def render_recording(path: Path, html: Path, fps: float = 30.0, camera: str = "auto") -> HtmlExport:
    """``mmpc render RECORDING.npz --html OUT.html``."""
    rec = load(path)
    robot = robot_of(rec, str(path))
    return _export(rec, robot, html, fps, camera)


def render_result(result: RunResult, html: Path, fps: float = 30.0, camera: str = "auto") -> HtmlExport:
    """``mmpc run SPEC --html OUT.html``: the run's robot reloaded with its visuals."""
    rec = result.recording
    src = result.robot.source
    if src.composition is not None:
        robot = reload_composition(src.composition, src.ee_frame, load_visuals=True)
    else:
        robot = load_robot(src.source, src.root_joint, src.ee_frame, package_dirs=src.package_dirs)
        for kind, *args in src.changes:  # joints locked for the run ([robot] lock_joints)
            if kind == "lock":
                robot = robot.locked(list(args[0]), np.asarray(args[1], dtype=float))
    check_matches(rec, robot, "run")
    return _export(rec, robot, html, fps, camera)
