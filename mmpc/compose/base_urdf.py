"""The built-in bases of a composition: their parameters, their URDF, and a base as a robot with the planar root.

Built-in base kinds (:data:`BASE_URDF_KINDS`): ``"diff_drive"``, a differential-drive base generated from
:class:`DiffDriveBaseParams` (a chassis box on two driving wheels with cylinder visuals, joints
``wheel_right_joint`` / ``wheel_left_joint``, two massless casters drawn), in the convention of
``urdf/ddmr.urdf``: the base frame ``base_link`` at the axle midpoint A on the ground, x forward, the right wheel
at y = −half_track, both wheels turning about +y; ``"omni"``, a four-wheel mecanum base from
:class:`OmniBaseParams` (joints ``wheel_front_left_joint``, ``wheel_front_right_joint``, ``wheel_rear_left_joint``,
``wheel_rear_right_joint``, all about +y, 45° rollers: :class:`mmpc.base.OmniBase`), its base frame at the chassis
centre on the ground. :func:`base_robot` loads any base (a kind, a base URDF, or a loaded base) with the planar
root (x, y, yaw) that :func:`mmpc.compose.compose_mobile_manipulator` puts the arm on.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any, ClassVar, Self

import pinocchio as pin

from mmpc.errors import RobotLoadError
from mmpc.robot import Robot, RobotSource, load_robot
from mmpc.robot_build import planar_root
from mmpc.validate import require

__all__ = [
    "BASE_URDF_KINDS",
    "DiffDriveBaseParams",
    "OmniBaseParams",
    "base_robot",
    "diff_drive_base_urdf",
    "omni_base_urdf",
]


@dataclass(frozen=True)
class _KindParams:
    """What the built-in kinds' parameters share: every field a positive finite number (``chassis_size`` three),
    and reading them from a spec's mapping."""

    kind: ClassVar[str] = ""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            values = value if isinstance(value, tuple) else (value,)
            ok = len(values) == (3 if f.name == "chassis_size" else 1) and all(
                isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) and x > 0 for x in values
            )
            require(ok, RobotLoadError, f"{self.kind} base: {f.name} = {value!r} must be positive finite number(s)")

    @property
    def chassis_top(self) -> tuple[float, float, float]:
        """The centre of the chassis's top face in the base frame [m]: the default arm mount."""
        size: tuple[float, float, float] = getattr(self, "chassis_size")  # noqa: B009 (every kind has one)
        height: float = getattr(self, "chassis_height")  # noqa: B009
        return (0.0, 0.0, float(height) + 0.5 * float(size[2]))

    @classmethod
    def from_mapping(cls, params: Mapping[str, Any]) -> Self:
        """The parameters of ``params`` (unknown names are an error listing the known ones)."""
        known = [f.name for f in fields(cls)]
        unknown = sorted(set(params) - set(known))
        require(
            not unknown, RobotLoadError, f"{cls.kind} base: unknown parameter(s) {unknown} (known: {', '.join(known)})"
        )
        given: dict[str, Any] = {
            k: tuple(float(x) for x in v) if isinstance(v, list | tuple) else v for k, v in params.items()
        }
        return cls(**given)


@dataclass(frozen=True)
class DiffDriveBaseParams(_KindParams):
    """Dimensions [m] and masses [kg] of the built-in ``"diff_drive"`` base (``[robot.base_params]``).

    The defaults are a small indoor base able to carry a 20 kg arm: wheels of R = 0.15 m at L = 0.3 m from
    the axle midpoint (the thesis base's, ``urdf/ddmr.urdf``), a 0.6 x 0.45 x 0.2 m chassis of 20 kg centred on
    the axle, its top at ``chassis_height + chassis_size[2] / 2`` = 0.35 m (the default mount height).
    """

    kind: ClassVar[str] = "diff_drive"

    wheel_radius: float = 0.15  # R [m]
    half_track: float = 0.3  # L [m], axle midpoint to each wheel centre
    wheel_width: float = 0.05  # [m]
    wheel_mass: float = 1.0  # [kg], each (a solid disc about its axle)
    chassis_size: tuple[float, float, float] = (0.6, 0.45, 0.2)  # [m] x, y, z of the box
    chassis_height: float = 0.25  # [m] height of the chassis centre above the ground
    chassis_mass: float = 20.0  # [kg] (a solid box)
    wheel_effort: float = 150.0  # [N m] wheel torque limit (the thesis's, eq. 3.47)
    wheel_velocity: float = 50.0  # [rad/s] wheel speed limit


@dataclass(frozen=True)
class OmniBaseParams(_KindParams):
    """Dimensions [m] and masses [kg] of the built-in ``"omni"`` base (``[robot.base_params]``).

    The defaults are a mecanum platform able to carry a 20 kg arm: four wheels of R = 0.1 m with 45° rollers at
    (±half_wheelbase, ±half_track) = (±0.25, ±0.25) m from the base frame origin (the chassis centre, on the
    ground), a 0.7 x 0.5 x 0.2 m chassis of 30 kg, its top at ``chassis_height + chassis_size[2] / 2`` = 0.35 m
    (the default mount height). The rollers are massless (their spin is free and not modelled).
    """

    kind: ClassVar[str] = "omni"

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


def _box_inertia(m: float, x: float, y: float, z: float) -> str:
    ixx, iyy, izz = m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12
    return f'<inertia ixx="{ixx:.12g}" iyy="{iyy:.12g}" izz="{izz:.12g}" ixy="0" ixz="0" iyz="0"/>'


def _chassis(p: DiffDriveBaseParams | OmniBaseParams, name: str, color: str, extra_visuals: str = "") -> str:
    """The URDF's head up to the chassis link (a box on ``base_link``), its visuals then ``extra_visuals``."""
    sx, sy, sz = p.chassis_size
    return (
        f'<?xml version="1.0"?>\n<robot name="{name}">'
        f'<material name="body"><color rgba="{color}"/></material>'
        '<material name="black"><color rgba="0.1 0.1 0.1 1"/></material>'
        '<link name="base_link"/>'
        '<joint name="chassis_joint" type="fixed"><parent link="base_link"/><child link="chassis"/>'
        '<origin xyz="0 0 0"/></joint>'
        f'<link name="chassis"><inertial><origin xyz="0 0 {p.chassis_height:.12g}"/>'
        f'<mass value="{p.chassis_mass:.12g}"/>{_box_inertia(p.chassis_mass, sx, sy, sz)}</inertial>'
        f'<visual><origin xyz="0 0 {p.chassis_height:.12g}"/><geometry><box size="{sx:.12g} {sy:.12g} {sz:.12g}"/>'
        f'</geometry><material name="body"/></visual>{extra_visuals}</link>'
    )


def _wheel(p: DiffDriveBaseParams | OmniBaseParams, name: str, x: float, y: float) -> str:
    """A wheel (a solid disc turning about +y, a cylinder drawn) on the chassis, its centre at (x, y, R)."""
    R, w, mw = p.wheel_radius, p.wheel_width, p.wheel_mass
    i_axle, i_diam = mw * R * R / 2, mw * (3 * R * R + w * w) / 12
    inertia = f'<inertia ixx="{i_diam:.12g}" iyy="{i_axle:.12g}" izz="{i_diam:.12g}" ixy="0" ixz="0" iyz="0"/>'
    return (
        f'<joint name="wheel_{name}_joint" type="continuous"><parent link="chassis"/>'
        f'<child link="wheel_{name}"/><origin xyz="{x:.12g} {y:.12g} {R:.12g}"/><axis xyz="0 1 0"/>'
        f'<limit effort="{p.wheel_effort:.12g}" velocity="{p.wheel_velocity:.12g}"/></joint>'
        f'<link name="wheel_{name}"><inertial><origin xyz="0 0 0"/><mass value="{mw:.12g}"/>{inertia}'
        f'</inertial><visual><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry>'
        f'<cylinder radius="{R:.12g}" length="{w:.12g}"/></geometry><material name="black"/></visual></link>'
    )


def omni_base_urdf(p: OmniBaseParams | None = None) -> str:
    """The URDF text of the built-in ``"omni"`` base (module docstring)."""
    p = OmniBaseParams() if p is None else p
    lx, ly = p.half_wheelbase, p.half_track
    wheels = (("front_left", lx, ly), ("front_right", lx, -ly), ("rear_left", -lx, ly), ("rear_right", -lx, -ly))
    return _chassis(p, "omni", "0.8 0.85 0.9 1") + "".join(_wheel(p, *w) for w in wheels) + "</robot>\n"


def diff_drive_base_urdf(p: DiffDriveBaseParams | None = None) -> str:
    """The URDF text of the built-in ``"diff_drive"`` base (module docstring)."""
    p = DiffDriveBaseParams() if p is None else p
    sx, caster = p.chassis_size[0], min(0.05, p.wheel_radius / 2)
    casters = "".join(
        f'<visual><origin xyz="{x:.12g} 0 {caster:.12g}"/><geometry><sphere radius="{caster:.12g}"/>'
        '</geometry><material name="black"/></visual>'
        for x in (0.4 * sx, -0.4 * sx)
    )
    L = p.half_track
    return (
        _chassis(p, "diff_drive", "0.85 0.85 0.8 1", casters)
        + _wheel(p, "right", 0.0, -L)
        + _wheel(p, "left", 0.0, L)
        + "</robot>\n"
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
