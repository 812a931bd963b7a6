"""Compose a mobile manipulator from an arm and a base, without writing a URDF.

:func:`compose_mobile_manipulator` puts a fixed-base arm (a :class:`~mmpc.robot.Robot`, an example-robot-data
name or a URDF path) on a base (a built-in base kind of :mod:`mmpc.compose.base_urdf`, a base URDF path, or a base
:class:`Robot` loaded with ``root_joint="planar"``) at a mount placement, with Pinocchio's ``appendModel``
(kinematics, inertias, frames and visual geometry). The result has the planar root (x, y, yaw: ``root_x``,
``root_y``, ``root_yaw``), the base's joints (its wheels), then the arm's joints under their own names, and the
arm's end-effector frame. A name of the arm that the base already uses (a frame, a joint or a visual) is prefixed
with :data:`ARM_PREFIX`.

The composed robot's :class:`~mmpc.robot.RobotSource` carries the recipe (:class:`Composition`), so
:func:`~mmpc.robot.reload_robot`, recordings and the HTML renderer rebuild it.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
import pinocchio as pin

from mmpc.compose.base_urdf import BASE_URDF_KINDS, base_robot
from mmpc.errors import RobotLoadError
from mmpc.robot import Robot, RobotSource, load_robot
from mmpc.validate import require

__all__ = [
    "ARM_PREFIX",
    "DEFAULT_MOUNT_XYZ",
    "Composition",
    "arm_reach",
    "compose_mobile_manipulator",
    "reload_composition",
]

#: Arm names the base already uses get this prefix.
ARM_PREFIX = "arm_"

#: Default arm mount in the base frame [m]: on top of the default chassis.
DEFAULT_MOUNT_XYZ = (0.0, 0.0, 0.35)


@dataclass(frozen=True)
class Composition:
    """The recipe of a composed mobile manipulator (part of its :class:`~mmpc.robot.RobotSource`).

    ``arm`` is the arm's own source; ``base`` a built-in base kind or a base URDF path, with ``base_params``
    (the kind's parameters, as (name, value) pairs); the mount is the arm's root in the base frame. What the
    composition made: ``arm_joints`` (the arm's joint names in the composed model).
    """

    arm: RobotSource
    base: str
    mount_xyz: tuple[float, float, float]  # [m]
    mount_rpy: tuple[float, float, float]  # [rad]
    base_params: tuple[tuple[str, Any], ...] = ()
    base_package_dirs: tuple[str, ...] = ()
    arm_joints: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (recordings' metadata)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Composition:
        arm = dict(d["arm"])
        arm["package_dirs"] = tuple(arm.get("package_dirs", ()))
        arm["changes"] = tuple(tuple(_tuples(c)) for c in arm.get("changes", ()))
        return cls(
            RobotSource(**arm),
            str(d["base"]),
            tuple(float(x) for x in d["mount_xyz"]),  # type: ignore[arg-type]
            tuple(float(x) for x in d["mount_rpy"]),  # type: ignore[arg-type]
            tuple((str(k), _tuples(v)) for k, v in d.get("base_params", ())),
            tuple(d.get("base_package_dirs", ())),
            tuple(d.get("arm_joints", ())),
        )


def _tuples(v: Any) -> Any:
    return tuple(_tuples(x) for x in v) if isinstance(v, list | tuple) else v


def _unique(name: str, taken: set[str]) -> str:
    out = name
    while out in taken:
        out = ARM_PREFIX + out
    return out


def _rename_arm(arm: pin.Model, visual: pin.GeometryModel | None, base: Robot) -> dict[str, str]:
    """Prefix the arm's frame, joint and visual names the base uses (in place); the frame renames."""
    frames = {f.name for f in base.model.frames}
    joints = set(base.model.names)
    for j in range(1, arm.njoints):
        arm.names[j] = _unique(arm.names[j], joints)
    renamed = {}
    for i in range(1, len(arm.frames)):  # 0: the arm's universe, dropped by appendModel
        f = arm.frames[i]
        new = _unique(f.name, frames)
        if new != f.name:
            renamed[f.name] = new
            f.name = new
            arm.frames[i] = f
    if visual is not None and base.visual_model is not None:
        taken = {g.name for g in base.visual_model.geometryObjects}
        for g in visual.geometryObjects:
            g.name = _unique(g.name, taken)
    return renamed


def _base_root_frame(base: Robot) -> int:
    """The frame of the base's root link: the body hung from the planar root's ``root_link`` frame."""
    model = base.model
    root = model.getFrameId("root_link")
    for i, f in enumerate(model.frames):
        if f.parentFrame == root and i != root and f.type == pin.FrameType.BODY:
            return i
    return root


def compose_mobile_manipulator(
    arm: str | os.PathLike[str] | Robot,
    base: str | os.PathLike[str] | Robot = "diff_drive",
    mount_xyz: Sequence[float] | None = None,
    mount_rpy: Sequence[float] = (0.0, 0.0, 0.0),
    *,
    base_params: Mapping[str, Any] | None = None,
    ee_frame: str | None = None,
    load_visuals: bool = True,
    gravity: float | None = None,
    package_dirs: Sequence[str | os.PathLike[str]] = (),
) -> Robot:
    """The arm on the base at the mount: one robot with the planar root (module docstring).

    Args:
        arm: a fixed-base :class:`Robot`, or an example-robot-data name or URDF path (loaded here).
        base: a built-in base kind (``"diff_drive"``, ``"omni"``), a base URDF path, or a base :class:`Robot`
            loaded with ``root_joint="planar"``.
        mount_xyz: the arm's root in the base frame [m] (default: a built-in kind's chassis top, from its
            ``base_params``; :data:`DEFAULT_MOUNT_XYZ` on a base URDF or a loaded base).
        mount_rpy: its roll, pitch, yaw [rad].
        base_params: parameters of a built-in base kind (:class:`DiffDriveBaseParams` for ``"diff_drive"``,
            :class:`OmniBaseParams` for ``"omni"``).
        ee_frame: the arm's end-effector frame (default: the arm's, as :func:`~mmpc.robot.load_robot` finds it).
        load_visuals: build the visual geometry (rendering, the wheel radius from the wheels' cylinders).
        gravity: gravity magnitude [m/s²] along −z (default 9.81).
        package_dirs: folders searched first for the arm's (and a base URDF's) ``package://`` meshes.

    Raises:
        RobotLoadError: the arm has a root joint, the base is no kind nor URDF, a parameter or the mount is bad.

    Examples:
        >>> from mmpc.compose import compose_mobile_manipulator
        >>> robot = compose_mobile_manipulator("ur5", "diff_drive", [0.0, 0.0, 0.35], load_visuals=False)
        >>> robot.name, robot.nq, robot.nv, robot.source.ee_frame
        ('ur5_on_diff_drive', 13, 11, 'tool0')
        >>> robot.joint_names[:5]
        ['root_x', 'root_y', 'root_yaw', 'wheel_left_joint', 'wheel_right_joint']
    """
    if mount_xyz is None:  # on the chassis as built, not at the default chassis's height
        kind = base if isinstance(base, str) and base in BASE_URDF_KINDS else None
        mount_xyz = (
            DEFAULT_MOUNT_XYZ if kind is None else BASE_URDF_KINDS[kind][0].from_mapping(base_params or {}).chassis_top
        )
    xyz = np.asarray(mount_xyz, dtype=float)
    rpy = np.asarray(mount_rpy, dtype=float)
    ok = xyz.shape == (3,) and rpy.shape == (3,) and bool(np.all(np.isfinite(xyz)) and np.all(np.isfinite(rpy)))
    require(ok, RobotLoadError, f"mount_xyz {list(mount_xyz)} and mount_rpy {list(mount_rpy)} must be 3 finite numbers")
    if isinstance(arm, Robot):
        arm_robot = arm if load_visuals or arm.visual_model is None else arm.copy()
    else:
        arm_robot = load_robot(arm, None, ee_frame, load_visuals=load_visuals, package_dirs=package_dirs)
    require(
        arm_robot.source.root_joint is None,
        RobotLoadError,
        f"arm '{arm_robot.source.source}': load it with a fixed base (root_joint None), not "
        f"'{arm_robot.source.root_joint}'",
    )
    require(
        not load_visuals or arm_robot.visual_model is not None,
        RobotLoadError,
        f"arm '{arm_robot.source.source}': loaded without visuals (load_visuals=False here, or load it with them)",
    )
    base_r = base_robot(base, base_params, load_visuals=load_visuals, package_dirs=package_dirs)
    arm_model = arm_robot.model.copy()
    arm_visual = arm_robot.visual_model.copy() if load_visuals and arm_robot.visual_model is not None else None
    renamed = _rename_arm(arm_model, arm_visual, base_r)
    arm_joints = tuple(arm_model.names[j] for j in range(1, arm_model.njoints) if arm_model.nvs[j] > 0)
    frame = _base_root_frame(base_r)
    mount = pin.SE3(pin.rpy.rpyToMatrix(rpy), xyz)
    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr):
            if arm_visual is None:
                model, visual = pin.appendModel(base_r.model, arm_model, frame, mount), None
            else:
                model, visual = pin.appendModel(base_r.model, arm_model, base_r.visual_model, arm_visual, frame, mount)
    except (ValueError, RuntimeError) as exc:
        detail = stderr.getvalue().strip().replace("\n", " ")
        raise RobotLoadError(f"cannot put '{arm_robot.name}' on '{base_r.name}': {exc} {detail}".strip()) from None
    # appendModel moves the arm's world-fixed links (its inertias[0]) onto the base body: nothing to add
    model.name = f"{arm_robot.name}_on_{base_r.name}"
    if gravity is not None:
        ok = bool(np.isfinite(gravity) and gravity >= 0)
        require(ok, RobotLoadError, f"gravity = {gravity!r} must be a finite number >= 0 [m/s²]")
        model.gravity = pin.Motion(np.array([0.0, 0.0, -float(gravity), 0.0, 0.0, 0.0]))
    base_text = base_r.source.source
    composition = Composition(
        arm=arm_robot.source,
        base=base_text,
        mount_xyz=(float(xyz[0]), float(xyz[1]), float(xyz[2])),
        mount_rpy=(float(rpy[0]), float(rpy[1]), float(rpy[2])),
        base_params=tuple(sorted((k, _tuples(v)) for k, v in (base_params or {}).items())),
        base_package_dirs=base_r.source.package_dirs,
        arm_joints=arm_joints,
    )
    ee = renamed.get(arm_robot.source.ee_frame, arm_robot.source.ee_frame)
    src = RobotSource(
        source=f"{arm_robot.source.source} on {base_text}",
        root_joint="planar",
        urdf_path="",  # no one URDF: the renderer checks the visuals against none
        package_dirs=arm_robot.source.package_dirs,
        ee_frame=ee,
        gravity=None if gravity is None else float(gravity),
        composition=composition,
    )
    warnings = (*base_r.inertia_warnings, *arm_robot.inertia_warnings)
    return Robot(model, visual, src, warnings)


def reload_composition(
    c: Composition, ee_frame: str, *, load_visuals: bool = False, gravity: float | None = None
) -> Robot:
    """The robot of a :class:`Composition` (:func:`mmpc.robot.reload_robot` calls it)."""
    from mmpc.robot import reload_robot

    arm = reload_robot(c.arm, load_visuals=load_visuals)
    robot = compose_mobile_manipulator(
        arm,
        c.base,
        c.mount_xyz,
        c.mount_rpy,
        base_params=dict(c.base_params),
        load_visuals=load_visuals,
        gravity=gravity,
        package_dirs=c.base_package_dirs,
    )
    require(
        robot.source.ee_frame == ee_frame or robot.model.existFrame(ee_frame),
        RobotLoadError,
        f"{robot.source.source}: end-effector frame '{ee_frame}' does not exist",
    )
    return robot if robot.source.ee_frame == ee_frame else _with_ee(robot, ee_frame)


def _with_ee(robot: Robot, ee_frame: str) -> Robot:
    return Robot(robot.model, robot.visual_model, replace(robot.source, ee_frame=ee_frame), robot.inertia_warnings)


def arm_reach(robot: Robot, first_joint: str, frame: str | None = None) -> float:
    """The length [m] of the chain from ``first_joint``'s origin to ``frame`` (default: the end effector): the
    sum of the distances between consecutive joint origins along it, the reach at full stretch."""
    model = robot.model
    require(model.existJointName(first_joint), RobotLoadError, f"{robot.name}: joint '{first_joint}' does not exist")
    first = model.getJointId(first_joint)
    fid = robot.frame_id(frame)
    chain = []
    j = model.frames[fid].parentJoint
    while j > 0 and j != first:
        chain.append(j)
        j = model.parents[j]
    require(j == first, RobotLoadError, f"{robot.name}: the end effector does not hang from '{first_joint}'")
    chain.append(first)
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    points = [data.oMi[i].translation for i in reversed(chain)] + [data.oMf[fid].translation]
    return float(sum(np.linalg.norm(b - a) for a, b in itertools.pairwise(points)))
