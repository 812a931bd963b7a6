"""The parts of :func:`mmpc.robot.load_robot` below the ``Robot``: example-robot-data files, the planar root,
the visual geometry with resolved meshes, and the end-effector frame (no silent fallback).

End-effector frame, when ``ee_frame`` is not given (in this order, each documented, none a guess):

1. the tool frame of the example-robot-data models in :data:`DEFAULT_EE_FRAMES` (by name);
2. a frame with a conventional end-effector name, :data:`EE_FRAME_NAMES` (``ee`` of the thesis's URDFs,
   ``tool0`` of ROS-Industrial arms, ...);
3. a serial robot's tip: the one leaf frame at the end of its longest chain;
4. a wheeled base without an arm (every URDF joint fixed or continuous): its root link.

Otherwise :class:`~mmpc.errors.RobotLoadError` asks for ``ee_frame`` and lists the likely candidates, the leaf
frames of the longest chain.
"""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import numpy as np
import pinocchio as pin

from mmpc.errors import RobotLoadError
from mmpc.urdf_check import UrdfReport, with_resolved_meshes

__all__ = [
    "DEFAULT_EE_FRAMES",
    "EE_FRAME_NAMES",
    "PLANAR_BOUND",
    "bound_planar_root",
    "check_bodies",
    "default_ee_frame",
    "ee_candidates",
    "erd_urdf",
    "planar_root",
    "visual_geometry",
]

#: End-effector frames of the example-robot-data models mmpc knows.
DEFAULT_EE_FRAMES = {
    "ur5": "tool0",
    "ur10": "tool0",
    "ur3": "tool0",
    "panda": "panda_hand_tcp",
    "tiago": "arm_tool_link",
    "tiago_no_hand": "arm_tool_link",
    "tiago_dual": "arm_left_tool_link",
}

#: Conventional end-effector frame names, looked for in this order.
EE_FRAME_NAMES = ("ee", "end_effector", "tool0", "ee_link")

#: Bound on the planar root's x, y [m] (Pinocchio needs finite limits for random configurations).
PLANAR_BOUND = 1.0e3


def planar_root() -> tuple[pin.Model, int]:
    """x, y, yaw as three scalar joints on massless bodies, and the frame to attach the robot to.

    Three separate joints rather than one ``JointModelComposite``: Pinocchio 4.1's
    ``computeCoriolisMatrix`` is wrong for composite joints (C v differs from RNEA's; see docs/design.md).
    """
    root = pin.Model()
    eye = pin.SE3.Identity()
    effort = velocity = np.array([1.0e3])
    parent = 0
    bounds = {"root_x": PLANAR_BOUND, "root_y": PLANAR_BOUND, "root_yaw": np.pi}
    for name, joint in (
        ("root_x", pin.JointModelPX()),
        ("root_y", pin.JointModelPY()),
        ("root_yaw", pin.JointModelRZ()),
    ):
        b = np.array([bounds[name]])
        parent = root.addJoint(parent, joint, eye, name, effort, velocity, -b, b)
        root.addJointFrame(parent)
    frame = root.addFrame(pin.Frame("root_link", parent, eye, pin.FrameType.OP_FRAME))
    return root, frame


def bound_planar_root(model: pin.Model) -> None:
    """Give the planar root finite position limits so that sampling and checks stay finite."""
    lo = model.lowerPositionLimit.copy()
    hi = model.upperPositionLimit.copy()
    lo[:2], hi[:2] = -PLANAR_BOUND, PLANAR_BOUND
    model.lowerPositionLimit = lo
    model.upperPositionLimit = hi


def erd_urdf(name: str) -> tuple[Path, list[Path]]:
    """The URDF of example-robot-data's model ``name`` and the folders its packages live in."""
    from example_robot_data import robots_loader

    loader = robots_loader.ROBOTS.get(name)
    if loader is None:
        known = ", ".join(sorted(robots_loader.ROBOTS))
        raise RobotLoadError(f"unknown robot '{name}': not a URDF path nor an example-robot-data name ({known})")
    model_path = Path(robots_loader.getModelPath(loader.path))
    urdf = model_path / loader.path / loader.urdf_subpath / loader.urdf_filename
    return urdf, [model_path, model_path.parent, model_path.parent.parent]


def visual_geometry(model: pin.Model, urdf: Path, report: UrdfReport) -> pin.GeometryModel:
    """The visual geometry of ``urdf`` on ``model``, its meshes at the files ``report`` resolved them to."""
    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr):
            text = with_resolved_meshes(urdf, report.meshes)
            return pin.buildGeomFromUrdfString(model, text, pin.GeometryType.VISUAL)
    except (ValueError, RuntimeError) as exc:
        detail = stderr.getvalue().strip().replace("\n", " ")
        raise RobotLoadError(f"{urdf}: Pinocchio cannot build its visuals: {exc} {detail}".strip()) from None


def check_bodies(model: pin.Model, source: str) -> None:
    """Raise if a rigid body of ``model`` (a link and the links fixed to it) has an indefinite inertia."""
    for j in range(1, model.njoints):
        moments = np.linalg.eigvalsh(model.inertias[j].inertia)
        if moments[0] < -(1e-9 * float(np.abs(moments).max()) + 1e-12):
            links = [f.name for f in model.frames if f.parentJoint == j and f.type == pin.FrameType.BODY]
            link = links[0] if links else model.names[j]
            shown = ", ".join(f"{v:.6g}" for v in moments)
            raise RobotLoadError(
                f"{source}: link '{link}' (the body of joint '{model.names[j]}'): inertia is not positive "
                f"semi-definite (principal moments {shown})"
            )


def _depth(model: pin.Model, joint: int) -> int:
    n = 0
    while joint > 0:
        n += 1
        joint = model.parents[joint]
    return n


def ee_candidates(model: pin.Model, limit: int = 8) -> list[str]:
    """The leaf frames (no frame hangs from them) of the longest chain(s) of joints, at most ``limit``."""
    parents = {model.frames[i].parentFrame for i in range(len(model.frames))}
    leaves = [i for i in range(1, len(model.frames)) if i not in parents]
    if not leaves:
        return []
    depth = {i: _depth(model, model.frames[i].parentJoint) for i in leaves}
    deepest = max(depth.values())
    return [model.frames[i].name for i in leaves if depth[i] == deepest][:limit]


def default_ee_frame(model: pin.Model, name: str, source: str, report: UrdfReport) -> str:
    """The end-effector frame of a robot loaded without ``ee_frame`` (module docstring), or an error."""
    if name in DEFAULT_EE_FRAMES:
        return DEFAULT_EE_FRAMES[name]
    for candidate in EE_FRAME_NAMES:
        if model.existFrame(candidate):
            return candidate
    candidates = ee_candidates(model)
    if len(candidates) == 1:
        return candidates[0]
    if all(kind in ("fixed", "continuous") for kind in report.joint_types.values()) and model.existFrame(
        report.root_link
    ):
        return report.root_link
    raise RobotLoadError(
        f"{source}: no known end-effector frame: give ee_frame (load_robot(..., ee_frame=...) or [robot] ee_frame); "
        f"likely: {', '.join(candidates) or 'none'}"
    )
