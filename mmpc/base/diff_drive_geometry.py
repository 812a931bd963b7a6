"""Geometry of a differential-drive base read from its model: wheel joints, axle line, wheel radius.

The checks and the constants of :class:`mmpc.base.DiffDriveModel` (thesis sect. 3.2, eq. 3.1-3.5), separated
from its kinematics and dynamics: the planar root, the two wheel joints (found by NAME, never by position),
their axes along the base y axis, their centres on one axle line, and R from the wheels' cylinder visuals when
it is not given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mmpc.errors import ParameterError, RobotLoadError
from mmpc.robot import Robot

__all__ = ["PLANAR_ROOT", "DiffDriveGeometry", "read_diff_drive_geometry"]

#: Joint types of the planar root (``load_robot(..., root_joint="planar")``): x, y, yaw.
PLANAR_ROOT = ("JointModelPX", "JointModelPY", "JointModelRZ")
#: Joint id of the root yaw joint (the base body) in a model with the planar root.
_YAW_ID = 3
#: |cos| of the angle between a wheel axis and the base y axis below which the axis is rejected.
_AXIS_TOL = 1.0e-6
#: The wheel centres must share the same x in the base frame (axle perpendicular to the heading) [m].
_AXLE_TOL = 1.0e-9


@dataclass(frozen=True)
class DiffDriveGeometry:
    """Geometric constants of a differential-drive base, read from the model.

    Attributes:
        wheel_radius: R [m].
        half_track: L [m], half the distance between the wheel centres (eq. 3.5).
        axle_midpoint: (x, y) of A in the base frame [m] (the thesis's origin, so (0, 0) there).
        wheel_signs: (right, left): +1 when a positive wheel angle rolls forward (axis along +y), -1 if
            the URDF axis is along -y.
        wheel_v_index: (right, left) indices of the wheel rates in v.
        other_v_index: indices in v of the other non-root joints, in v order (eta[2:]).
        yaw_q_index: index of theta in q (and in v: 2).
        wheel_y: (right, left) y of the wheel centres in the base frame [m].
    """

    wheel_radius: float
    half_track: float
    axle_midpoint: tuple[float, float]
    wheel_signs: tuple[float, float]
    wheel_v_index: tuple[int, int]
    other_v_index: tuple[int, ...]
    yaw_q_index: int
    wheel_y: tuple[float, float]


def _check(ok: bool, error: type[Exception], message: str) -> None:
    """The one validation helper of this module: raise ``error(message)`` unless ``ok``."""
    if not ok:
        raise error(message)


def _wheel_joint(model: pin.Model, name: str, source: str) -> int:
    _check(model.existJointName(name), RobotLoadError, f"{source}: no wheel joint '{name}'")
    jid = int(model.getJointId(name))
    _check(
        model.joints[jid].nv == 1 and model.parents[jid] == _YAW_ID,
        RobotLoadError,
        f"{source}: wheel joint '{name}' must be a 1-DOF joint of the base body (child of the planar root)",
    )
    return jid


def _visual_wheel_radius(robot: Robot, jid: int, axis_local: np.ndarray) -> float | None:
    """Radius of the cylinder visual of joint ``jid`` whose axis is the wheel axis, if there is exactly one."""
    if robot.visual_model is None:
        return None
    radii = []
    for geom in robot.visual_model.geometryObjects:
        if geom.parentJoint != jid or type(geom.geometry).__name__ != "Cylinder":
            continue
        cyl_axis = geom.placement.rotation[:, 2]  # a cylinder's axis is its local z
        if abs(abs(float(cyl_axis @ axis_local)) - 1.0) < _AXIS_TOL:
            radii.append(float(geom.geometry.radius))
    return radii[0] if len(radii) == 1 else None


def read_diff_drive_geometry(
    robot: Robot, wheel_radius: float | None, right_wheel: str, left_wheel: str
) -> DiffDriveGeometry:
    """The :class:`DiffDriveGeometry` of ``robot`` (arguments as :class:`mmpc.base.DiffDriveModel`'s).

    Raises:
        RobotLoadError: no planar root, a wheel joint is missing or not a 1-DOF joint of the base body, the
            wheel axes are not along the base y axis, or the wheel centres are not on one axle line.
        ParameterError: R is not a positive finite number, or it cannot be read from the visuals.
    """
    model = robot.model
    src = robot.source.source
    _check(
        model.njoints > _YAW_ID and tuple(model.joints[i].shortname() for i in (1, 2, 3)) == PLANAR_ROOT,
        RobotLoadError,
        f"{src}: DiffDriveModel needs the root x, y, yaw of load_robot(..., root_joint='planar')",
    )
    jr = _wheel_joint(model, right_wheel, src)
    jl = _wheel_joint(model, left_wheel, src)

    # Wheel centres and axes in the base frame: world quantities at q = neutral (x = y = theta = 0).
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    centres, signs, axes_local = [], [], []
    for name, jid in ((right_wheel, jr), (left_wheel, jl)):
        col = pin.getJointJacobian(model, data, jid, pin.LOCAL_WORLD_ALIGNED)[:, model.idx_vs[jid]]
        axis = col[3:]
        _check(
            bool(np.linalg.norm(col[:3]) < _AXIS_TOL and abs(abs(axis[1]) - 1.0) < _AXIS_TOL),
            RobotLoadError,
            f"{src}: wheel joint '{name}' is not a revolute joint about the base y axis (axis {axis.round(6)})",
        )
        centres.append(data.oMi[jid].translation.copy())
        signs.append(math.copysign(1.0, axis[1]))
        axes_local.append(data.oMi[jid].rotation.T @ axis)
    (xr, yr, _), (xl, yl, _) = centres
    _check(
        abs(xr - xl) < _AXLE_TOL and yl > yr,
        RobotLoadError,
        f"{src}: wheel centres {centres[0].round(4)} (right), {centres[1].round(4)} (left) are not on one "
        "axle line along the base y axis with the left wheel at larger y",
    )
    radius = wheel_radius
    if radius is None:
        radii = {_visual_wheel_radius(robot, jid, ax) for jid, ax in zip((jr, jl), axes_local, strict=True)}
        found = radii.pop() if len(radii) == 1 else None
        _check(
            found is not None,
            ParameterError,
            f"{src}: wheel radius not found (no single cylinder visual along each wheel axis): pass wheel_radius",
        )
        radius = found
    _check(
        radius is not None and math.isfinite(radius) and radius > 0.0,
        ParameterError,
        f"{src}: wheel_radius = {radius} must be a positive finite length [m]",
    )
    assert radius is not None  # for the type checker: _check raised otherwise
    iv_r, iv_l = int(model.idx_vs[jr]), int(model.idx_vs[jl])
    return DiffDriveGeometry(
        wheel_radius=float(radius),
        half_track=0.5 * float(yl - yr),
        axle_midpoint=(float(xr), 0.5 * float(yl + yr)),
        wheel_signs=(signs[0], signs[1]),
        wheel_v_index=(iv_r, iv_l),
        other_v_index=tuple(i for i in range(3, model.nv) if i not in (iv_r, iv_l)),
        yaw_q_index=int(model.idx_qs[_YAW_ID]),
        wheel_y=(float(yr), float(yl)),
    )
