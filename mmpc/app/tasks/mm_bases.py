"""The base kinds of the mobile-manipulator task: which :class:`~mmpc.base.MobileBase` a spec's robot has, and the
base tracker that kind takes.

* ``"diff_drive"`` (the thesis): :class:`~mmpc.base.DiffDriveModel`, tracked by
  :class:`~mmpc.control.base_tracking.IOTracking` on a point C off the wheel axis (default offset 0.3 m ahead);
* ``"omni"``: :class:`~mmpc.base.OmniBase` (four mecanum wheels), tracked by
  :class:`~mmpc.control.pose_tracking.PoseTracking`: C at the base origin (offset 0) and the heading held at the
  plan's standoff heading alpha (the pose the arm's goal was solved for), so the base translates to M; along a
  path planned in SE(2) (``[scene] plan = true``, :mod:`mmpc.app.tasks.scene_plan`) the heading follows the
  path's headings instead (:meth:`mmpc.scene.base_path.PathReference.heading_reference`), ending at alpha.

The kind is ``"omni"`` when ``[robot] base = "omni"`` or ``[robot] wheel_joints`` has four names, else
``"diff_drive"``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mmpc.app.spec import Spec
from mmpc.base import DiffDriveModel, MobileBase, OmniBase
from mmpc.control.base_tracking import IOTracking
from mmpc.control.io_linearization import IOLinearization
from mmpc.control.laws import PDLaw
from mmpc.control.pose_tracking import PoseTracking
from mmpc.plan.trajectory import Reference
from mmpc.robot import Robot, load_robot

__all__ = ["DEFAULT_OFFSETS", "base_kind", "controller_base_model", "make_tracker", "mobile_base"]

#: Default offset of the tracked point C from the base's reference point, per kind [m] (base frame).
DEFAULT_OFFSETS = {"diff_drive": (0.3, 0.0), "omni": (0.0, 0.0)}


def base_kind(spec: Spec) -> str:
    """``"omni"`` or ``"diff_drive"`` (module docstring)."""
    names = spec.robot.wheel_joints
    if spec.robot.base == "omni" or (names is not None and len(names) == 4):
        return "omni"
    return "diff_drive"


def _params(spec: Spec, kind: str, wheel_radius: float | None) -> dict[str, Any]:
    names = spec.robot.wheel_joints
    if kind == "omni":
        return {"wheel_radius": wheel_radius, **({"wheel_joints": tuple(names)} if names else {})}
    wheels = {} if not names else {"right_wheel": str(names[0]), "left_wheel": str(names[1])}
    return {"wheel_radius": wheel_radius, **wheels}


def mobile_base(spec: Spec, robot: Robot, wheel_radius: float | None = None) -> MobileBase:
    """The base model of ``robot`` of the spec's kind (``wheel_radius`` [m]: given, else read from the visuals)."""
    kind = base_kind(spec)
    params = _params(spec, kind, wheel_radius if wheel_radius is not None else spec.robot.wheel_radius)
    return OmniBase(robot, **params) if kind == "omni" else DiffDriveModel(robot, **params)


def controller_base_model(spec: Spec, robot: Robot, q0: np.ndarray, arm_names: list[str], coupled: bool) -> MobileBase:
    """The base controller's model: the whole robot (coupled), else a bare base URDF or the robot with its arm
    locked at q0 (decoupled; the wheel radius then read from the whole robot's visuals)."""
    if coupled:
        return mobile_base(spec, robot.copy())
    urdf = spec.base_controller.model_urdf if spec.base_controller else None
    if urdf is not None:
        return mobile_base(spec, load_robot(spec.resolve(urdf), "planar"))
    radius = spec.robot.wheel_radius
    if radius is None:
        radius = mobile_base(spec, robot).geometry.wheel_radius  # type: ignore[attr-defined]
    return mobile_base(spec, robot.locked(arm_names, q0), radius)


def make_tracker(spec: Spec, io: IOLinearization, law: PDLaw, reference: Reference, heading: float) -> IOTracking:
    """IOTracking on C (a differential drive), or PoseTracking of C and the heading (omni): the reference's own
    heading along its path when it has one (a planned SE(2) path), else ``heading`` [rad] held."""
    if base_kind(spec) == "omni":
        along = getattr(reference, "heading_reference", None)  # the capability of a planned path (PathReference)
        path_heading = along() if callable(along) else None
        return PoseTracking(io, law, reference, heading if path_heading is None else path_heading)
    return IOTracking(io, law, reference)
