"""Compose a mobile manipulator from an arm and a base, without writing a URDF.

:func:`compose_mobile_manipulator` puts a fixed-base arm (a :class:`~mmpc.robot.Robot`, an example-robot-data
name or a URDF path) on a base (a built-in base kind, a base URDF path, or a base :class:`Robot` loaded with
``root_joint="planar"``) at a mount placement, with Pinocchio's ``appendModel`` (kinematics, inertias, frames and
visual geometry). The result has the planar root (x, y, yaw: ``root_x``, ``root_y``, ``root_yaw``), the base's
joints (its wheels), then the arm's joints under their own names, and the arm's end-effector frame. A name of
the arm that the base already uses (a frame, a joint or a visual) is prefixed with ``arm_``.

The composed robot's :class:`~mmpc.robot.RobotSource` carries the recipe (:class:`Composition`), so
:func:`~mmpc.robot.reload_robot`, recordings and the HTML renderer rebuild it.

Built-in base kinds (:data:`BASE_URDF_KINDS`): ``"diff_drive"``, a differential-drive base generated from
:class:`DiffDriveBaseParams` (a chassis box on two driving wheels with cylinder visuals, joints
``wheel_right_joint`` / ``wheel_left_joint``, two massless casters drawn), in the convention of
``urdf/ddmr.urdf``: the base frame ``base_link`` at the axle midpoint A on the ground, x forward, the right wheel
at y = −half_track, both wheels turning about +y; ``"omni"``, a four-wheel mecanum base from
:class:`OmniBaseParams` (joints ``wheel_front_left_joint``, ``wheel_front_right_joint``, ``wheel_rear_left_joint``,
``wheel_rear_right_joint``, all about +y, 45° rollers: :class:`mmpc.base.OmniBase`), its base frame at the chassis
centre on the ground.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np
import pinocchio as pin

from mmpc.errors import RobotLoadError
from mmpc.robot import Robot, RobotSource, load_robot
from mmpc.robot_build import planar_root
from mmpc.validate import require

__all__ = [
    "BASE_URDF_KINDS",
    "DEFAULT_MOUNT_XYZ",
    "Composition",
    "DiffDriveBaseParams",
    "OmniBaseParams",
    "arm_reach",
    "base_robot",
    "compose_mobile_manipulator",
    "diff_drive_base_urdf",
    "omni_base_urdf",
    "reload_composition",
]

#: Arm names the base already uses get this prefix.
ARM_PREFIX = "arm_"


@dataclass(frozen=True)
class DiffDriveBaseParams:
    """Dimensions [m] and masses [kg] of the built-in ``"diff_drive"`` base (``[robot.base_params]``).

    The defaults are a small indoor base able to carry a 20 kg arm: wheels of R = 0.15 m at L = 0.3 m from
    the axle midpoint (the thesis base's, ``urdf/ddmr.urdf``), a 0.6 x 0.45 x 0.2 m chassis of 20 kg centred on
    the axle, its top at ``chassis_height + chassis_size[2] / 2`` = 0.35 m (the default mount height).
    """

    wheel_radius: float = 0.15  # R [m]
    half_track: float = 0.3  # L [m], axle midpoint to each wheel centre
    wheel_width: float = 0.05  # [m]
    wheel_mass: float = 1.0  # [kg], each (a solid disc about its axle)
    chassis_size: tuple[float, float, float] = (0.6, 0.45, 0.2)  # [m] x, y, z of the box
    chassis_height: float = 0.25  # [m] height of the chassis centre above the ground
    chassis_mass: float = 20.0  # [kg] (a solid box)
    wheel_effort: float = 150.0  # [N m] wheel torque limit (the thesis's, eq. 3.47)
    wheel_velocity: float = 50.0  # [rad/s] wheel speed limit

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            values = value if isinstance(value, tuple) else (value,)
            ok = len(values) == (3 if f.name == "chassis_size" else 1) and all(
                isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) and x > 0 for x in values
            )
            require(ok, RobotLoadError, f"diff_drive base: {f.name} = {value!r} must be positive finite number(s)")

    @classmethod
    def from_mapping(cls, params: Mapping[str, Any]) -> DiffDriveBaseParams:
        """The parameters of ``params`` (unknown names are an error listing the known ones)."""
        known = [f.name for f in fields(cls)]
        unknown = sorted(set(params) - set(known))
        require(
            not unknown, RobotLoadError, f"diff_drive base: unknown parameter(s) {unknown} (known: {', '.join(known)})"
        )
        given: dict[str, Any] = {
            k: tuple(float(x) for x in v) if isinstance(v, list | tuple) else v for k, v in params.items()
        }
        return cls(**given)


def _check_params(kind: str, p: Any, triples: tuple[str, ...]) -> None:
    for f in fields(p):
        value = getattr(p, f.name)
        values = value if isinstance(value, tuple) else (value,)
        ok = len(values) == (3 if f.name in triples else 1) and all(
            isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) and x > 0 for x in values
        )
        require(ok, RobotLoadError, f"{kind} base: {f.name} = {value!r} must be positive finite number(s)")


@dataclass(frozen=True)
class OmniBaseParams:
    """Dimensions [m] and masses [kg] of the built-in ``"omni"`` base (``[robot.base_params]``).

    The defaults are a mecanum platform able to carry a 20 kg arm: four wheels of R = 0.1 m with 45° rollers at
    (±half_wheelbase, ±half_track) = (±0.25, ±0.25) m from the base frame origin (the chassis centre, on the
    ground), a 0.7 x 0.5 x 0.2 m chassis of 30 kg, its top at ``chassis_height + chassis_size[2] / 2`` = 0.35 m
    (the default mount height). The rollers are massless (their spin is free and not modelled).
    """

    wheel_radius: float = 0.1  # R [m]
    half_wheelbase: float = 0.25  # l_x [m], base origin to the front (and rear) axle
    half_track: float = 0.25  # l_y [m], base origin to each wheel's mid-plane
    wheel_width: float = 0.06  # [m]
    wheel_mass: float = 1.5  # [kg], each (a solid disc about its axle)
    chassis_size: tuple[float, float, float] = (0.7, 0.5, 0.2)  # [m] x, y, z of the box
    chassis_height: float = 0.25  # [m] height of the chassis centre above the ground
    chassis_mass: float = 30.0  # [kg] (a solid box)
    wheel_effort: float = 100.0  # [N m] wheel torque limit
    wheel_velocity: float = 50.0  # [rad/s] wheel speed limit

    def __post_init__(self) -> None:
        _check_params("omni", self, ("chassis_size",))

    @classmethod
    def from_mapping(cls, params: Mapping[str, Any]) -> OmniBaseParams:
        """The parameters of ``params`` (unknown names are an error listing the known ones)."""
        known = [f.name for f in fields(cls)]
        unknown = sorted(set(params) - set(known))
        require(not unknown, RobotLoadError, f"omni base: unknown parameter(s) {unknown} (known: {', '.join(known)})")
        given: dict[str, Any] = {
            k: tuple(float(x) for x in v) if isinstance(v, list | tuple) else v for k, v in params.items()
        }
        return cls(**given)


def omni_base_urdf(p: OmniBaseParams | None = None) -> str:
    """The URDF text of the built-in ``"omni"`` base (module docstring)."""
    p = OmniBaseParams() if p is None else p
    R, lx, ly, w, mw = p.wheel_radius, p.half_wheelbase, p.half_track, p.wheel_width, p.wheel_mass
    sx, sy, sz = p.chassis_size
    i_axle, i_diam = mw * R * R / 2, mw * (3 * R * R + w * w) / 12
    wheel_inertia = f'<inertia ixx="{i_diam:.12g}" iyy="{i_axle:.12g}" izz="{i_diam:.12g}" ixy="0" ixz="0" iyz="0"/>'

    def wheel(name: str, x: float, y: float) -> str:
        return (
            f'<joint name="wheel_{name}_joint" type="continuous"><parent link="chassis"/>'
            f'<child link="wheel_{name}"/><origin xyz="{x:.12g} {y:.12g} {R:.12g}"/><axis xyz="0 1 0"/>'
            f'<limit effort="{p.wheel_effort:.12g}" velocity="{p.wheel_velocity:.12g}"/></joint>'
            f'<link name="wheel_{name}"><inertial><origin xyz="0 0 0"/><mass value="{mw:.12g}"/>{wheel_inertia}'
            f'</inertial><visual><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry>'
            f'<cylinder radius="{R:.12g}" length="{w:.12g}"/></geometry><material name="black"/></visual></link>'
        )

    wheels = (("front_left", lx, ly), ("front_right", lx, -ly), ("rear_left", -lx, ly), ("rear_right", -lx, -ly))
    return (
        '<?xml version="1.0"?>\n<robot name="omni">'
        '<material name="body"><color rgba="0.8 0.85 0.9 1"/></material>'
        '<material name="black"><color rgba="0.1 0.1 0.1 1"/></material>'
        '<link name="base_link"/>'
        '<joint name="chassis_joint" type="fixed"><parent link="base_link"/><child link="chassis"/>'
        '<origin xyz="0 0 0"/></joint>'
        f'<link name="chassis"><inertial><origin xyz="0 0 {p.chassis_height:.12g}"/>'
        f'<mass value="{p.chassis_mass:.12g}"/>{_box_inertia(p.chassis_mass, sx, sy, sz)}</inertial>'
        f'<visual><origin xyz="0 0 {p.chassis_height:.12g}"/><geometry><box size="{sx:.12g} {sy:.12g} {sz:.12g}"/>'
        '</geometry><material name="body"/></visual></link>' + "".join(wheel(*w_) for w_ in wheels) + "</robot>\n"
    )


#: Default arm mount in the base frame [m]: on top of the default chassis.
DEFAULT_MOUNT_XYZ = (0.0, 0.0, 0.35)


def _box_inertia(m: float, x: float, y: float, z: float) -> str:
    ixx, iyy, izz = m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12
    return f'<inertia ixx="{ixx:.12g}" iyy="{iyy:.12g}" izz="{izz:.12g}" ixy="0" ixz="0" iyz="0"/>'


def diff_drive_base_urdf(p: DiffDriveBaseParams | None = None) -> str:
    """The URDF text of the built-in ``"diff_drive"`` base (module docstring)."""
    p = DiffDriveBaseParams() if p is None else p
    R, L, w, mw = p.wheel_radius, p.half_track, p.wheel_width, p.wheel_mass
    sx, sy, sz = p.chassis_size
    i_axle, i_diam = mw * R * R / 2, mw * (3 * R * R + w * w) / 12
    wheel_inertia = f'<inertia ixx="{i_diam:.12g}" iyy="{i_axle:.12g}" izz="{i_diam:.12g}" ixy="0" ixz="0" iyz="0"/>'
    caster = min(0.05, R / 2)

    def wheel(side: str, y: float) -> str:
        return (
            f'<joint name="wheel_{side}_joint" type="continuous"><parent link="chassis"/>'
            f'<child link="wheel_{side}"/><origin xyz="0 {y:.12g} {R:.12g}"/><axis xyz="0 1 0"/>'
            f'<limit effort="{p.wheel_effort:.12g}" velocity="{p.wheel_velocity:.12g}"/></joint>'
            f'<link name="wheel_{side}"><inertial><origin xyz="0 0 0"/><mass value="{mw:.12g}"/>{wheel_inertia}'
            f'</inertial><visual><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry>'
            f'<cylinder radius="{R:.12g}" length="{w:.12g}"/></geometry><material name="black"/></visual></link>'
        )

    return (
        '<?xml version="1.0"?>\n<robot name="diff_drive">'
        '<material name="body"><color rgba="0.85 0.85 0.8 1"/></material>'
        '<material name="black"><color rgba="0.1 0.1 0.1 1"/></material>'
        '<link name="base_link"/>'
        '<joint name="chassis_joint" type="fixed"><parent link="base_link"/><child link="chassis"/>'
        '<origin xyz="0 0 0"/></joint>'
        f'<link name="chassis"><inertial><origin xyz="0 0 {p.chassis_height:.12g}"/>'
        f'<mass value="{p.chassis_mass:.12g}"/>{_box_inertia(p.chassis_mass, sx, sy, sz)}</inertial>'
        f'<visual><origin xyz="0 0 {p.chassis_height:.12g}"/><geometry><box size="{sx:.12g} {sy:.12g} {sz:.12g}"/>'
        '</geometry><material name="body"/></visual>'
        f'<visual><origin xyz="{0.4 * sx:.12g} 0 {caster:.12g}"/><geometry><sphere radius="{caster:.12g}"/>'
        '</geometry><material name="black"/></visual>'
        f'<visual><origin xyz="{-0.4 * sx:.12g} 0 {caster:.12g}"/><geometry><sphere radius="{caster:.12g}"/>'
        '</geometry><material name="black"/></visual>'
        "</link>" + wheel("right", -L) + wheel("left", L) + "</robot>\n"
    )


#: Built-in base kinds: name -> (parameters class, URDF generator).
BASE_URDF_KINDS: dict[str, tuple[Any, Any]] = {
    "diff_drive": (DiffDriveBaseParams, diff_drive_base_urdf),
    "omni": (OmniBaseParams, omni_base_urdf),
}


def _with_planar_root(model: pin.Model, visual: pin.GeometryModel | None) -> tuple[pin.Model, pin.GeometryModel | None]:
    root, frame = planar_root()
    if visual is None:
        return pin.appendModel(root, model, frame, pin.SE3.Identity()), None
    return pin.appendModel(root, model, pin.GeometryModel(), visual, frame, pin.SE3.Identity())


def base_robot(
    base: str | os.PathLike[str] | Robot,
    params: Mapping[str, Any] | None = None,
    *,
    load_visuals: bool = True,
    package_dirs: Sequence[str | os.PathLike[str]] = (),
) -> Robot:
    """The base of a composition with its planar root: a built-in kind (``params``: its parameters), a base URDF
    path (loaded with ``root_joint="planar"``), or a base :class:`Robot` already loaded with it."""
    if isinstance(base, Robot):
        require(base.source.root_joint == "planar", RobotLoadError, "base: load it with root_joint='planar'")
        require(not params, RobotLoadError, "base: params apply to a built-in base kind, not to a loaded base")
        return base
    text = os.fspath(base)
    if text in BASE_URDF_KINDS:
        cls, generate = BASE_URDF_KINDS[text]
        urdf = generate(cls.from_mapping(params or {}))
        stderr = io.StringIO()
        with contextlib.redirect_stderr(stderr):
            model = pin.buildModelFromXML(urdf)
            visual = pin.buildGeomFromUrdfString(model, urdf, pin.GeometryType.VISUAL) if load_visuals else None
        model, visual = _with_planar_root(model, visual)
        model.name = text
        src = RobotSource(text, "planar", "", (), "base_link")
        return Robot(model, visual, src)
    require(
        not params,
        RobotLoadError,
        f"base '{text}': params apply to a built-in base kind ({', '.join(BASE_URDF_KINDS)})",
    )
    if not text.lower().endswith((".urdf", ".xml")) and not os.path.exists(text):
        raise RobotLoadError(f"base '{text}': not a base kind ({', '.join(BASE_URDF_KINDS)}) nor a URDF path")
    return load_robot(text, "planar", load_visuals=load_visuals, package_dirs=package_dirs)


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
    mount_xyz: Sequence[float] = DEFAULT_MOUNT_XYZ,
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
        mount_xyz: the arm's root in the base frame [m] (default on top of the default chassis).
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
