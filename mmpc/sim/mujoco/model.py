"""The MuJoCo model generated from the Pinocchio model the controller uses (``MjSpec``).

:func:`mujoco_model` turns a :class:`~mmpc.robot.Robot` (a URDF, an example-robot-data robot or a composed mobile
manipulator, with any ``[plant]`` mismatch already applied) into an ``MjSpec``: one MuJoCo body per Pinocchio
joint at the joint's placement, the joint's axis, the body's mass, centre of mass and inertia, a torque motor
(gear 1, no limits) on every actuated joint, a ground plane, and the robot's geometry (the visual shapes: boxes,
cylinders, spheres, capsules and meshes, whose vertices MuJoCo wraps in their convex hull) as collision geometry
against the ground and the scene's obstacles only (no self-collision: Pinocchio's plant has none either). Joint
limits, damping and friction loss are absent, as in the Pinocchio plant; Pinocchio's armature becomes MuJoCo's.

The scene's obstacles (:class:`~mmpc.scene.Obstacle`: a box of full sides ``size``, a cylinder of ``[radius,
length]`` about its z axis, a sphere of ``[radius]``, at ``xyz`` turned by ``rpy``) become static world geoms with
MuJoCo's half-size convention (a box's half sides, a cylinder's radius and half-length), the ground's friction and
contact softness: the robot meets them physically (Pinocchio's plant passes through them; there they are the
controllers' and the clearance's only).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from mmpc.errors import ParameterError, RobotLoadError
from mmpc.robot import Robot
from mmpc.sim.mujoco.contact import ContactSettings, import_mujoco

if TYPE_CHECKING:
    from collections.abc import Sequence

    from mmpc.scene import Obstacle

__all__ = [
    "ROBOT_GROUP",
    "compile_model",
    "mujoco_model",
    "obstacle_geom_name",
    "obstacle_geom_size",
    "quat_wxyz",
    "set_inertia",
]

#: Geometry group of the robot's shapes in the generated model (the ground is group 0).
ROBOT_GROUP = 1


def quat_wxyz(rotation: np.ndarray) -> list[float]:
    """A rotation matrix as MuJoCo's quaternion [w, x, y, z]."""
    q = pin.Quaternion(rotation)
    return [q.w, q.x, q.y, q.z]


_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _joint_kind(model: pin.Model, j: int) -> tuple[str, tuple[float, float, float]]:
    """("hinge" | "slide", axis) of Pinocchio joint ``j``; RobotLoadError for a kind the MuJoCo plant lacks."""
    short = model.joints[j].shortname()
    kind = short.removeprefix("JointModel")
    if kind in ("RX", "RY", "RZ", "RUBX", "RUBY", "RUBZ"):
        return "hinge", _AXES[kind[-1]]
    if kind in ("PX", "PY", "PZ"):
        return "slide", _AXES[kind[-1]]
    if kind in ("RevoluteUnaligned", "RevoluteUnboundedUnaligned", "PrismaticUnaligned"):
        axis = tuple(float(x) for x in model.joints[j].extract().axis)
        return ("slide" if kind.startswith("Prismatic") else "hinge"), axis  # type: ignore[return-value]
    raise RobotLoadError(f"{model.name}: joint '{model.names[j]}' ({short}) is not supported by the MuJoCo plant")


def _local_points(obj: Any) -> np.ndarray:
    """Points spanning a shape in its parent joint's frame: a mesh's vertices, a primitive's bounding-box corners."""
    g = obj.geometry
    name = type(g).__name__
    if name == "Box":
        half = np.asarray(g.halfSide, dtype=float)
    elif name in ("Cylinder", "Capsule"):
        half = np.array([g.radius, g.radius, g.halfLength + (g.radius if name == "Capsule" else 0.0)])
    elif name == "Sphere":
        half = np.full(3, g.radius)
    else:
        points = np.asarray(g.vertices(), dtype=float)
        return points @ obj.placement.rotation.T + obj.placement.translation
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    return corners @ obj.placement.rotation.T + obj.placement.translation


def _wheel_cylinder(
    mj: Any, body: Any, robot: Robot, j: int, axis: tuple[float, ...], radius: float, friction: float
) -> Any:
    """The collision shape of a driving wheel: a cylinder of the rolling radius the controllers use, about the
    joint's axis, as wide as the wheel's shapes along it."""
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    shapes = [
        o for o in (robot.visual_model.geometryObjects if robot.visual_model is not None else []) if o.parentJoint == j
    ]
    along = np.concatenate([_local_points(o) @ a for o in shapes]) if shapes else np.array([-radius / 4, radius / 4])
    lo, hi = float(along.min()), float(along.max())
    rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), a)
    return body.add_geom(
        name=f"{robot.model.names[j]}_rolling",
        type=mj.mjtGeom.mjGEOM_CYLINDER,
        size=[radius, max(0.5 * (hi - lo), 1e-3), 0.0],
        pos=(a * 0.5 * (lo + hi)).tolist(),
        quat=[rotation.w, rotation.x, rotation.y, rotation.z],
        contype=1,
        conaffinity=0,
        group=ROBOT_GROUP,
        friction=[friction, 0.005, 0.0001],
    )


def _add_geoms(mj: Any, spec: Any, body: Any, robot: Robot, j: int, friction: float, collide: bool = True) -> list[Any]:
    """The robot's shapes on Pinocchio joint ``j``, as MuJoCo geoms of ``body`` (colliding with the ground only,
    or, ``collide=False``, with nothing)."""
    out: list[Any] = []
    visual = robot.visual_model
    if visual is None:
        return out
    for obj in visual.geometryObjects:
        if obj.parentJoint != j:
            continue
        g = obj.geometry
        name = type(g).__name__
        kw: dict[str, Any] = {}
        if name == "Box":
            kw = {"type": mj.mjtGeom.mjGEOM_BOX, "size": [float(x) for x in g.halfSide]}
        elif name == "Cylinder":
            kw = {"type": mj.mjtGeom.mjGEOM_CYLINDER, "size": [g.radius, g.halfLength, 0.0]}
        elif name == "Capsule":
            kw = {"type": mj.mjtGeom.mjGEOM_CAPSULE, "size": [g.radius, g.halfLength, 0.0]}
        elif name == "Sphere":
            kw = {"type": mj.mjtGeom.mjGEOM_SPHERE, "size": [g.radius, 0.0, 0.0]}
        elif name.startswith("BVHModel") or name == "Convex":
            vertices = np.asarray(g.vertices(), dtype=float)
            if len(vertices) < 4:
                continue
            mesh = spec.add_mesh(name=f"mesh_{len(spec.meshes)}_{obj.name}")
            mesh.uservert = vertices.ravel().tolist()
            kw = {"type": mj.mjtGeom.mjGEOM_MESH, "meshname": mesh.name}
        else:
            raise RobotLoadError(f"{robot.name}: geometry '{obj.name}' ({name}) is not supported by the MuJoCo plant")
        geom = body.add_geom(
            name=obj.name,
            pos=obj.placement.translation.tolist(),
            quat=quat_wxyz(obj.placement.rotation),
            contype=1 if collide else 0,
            conaffinity=0,
            group=ROBOT_GROUP,
            friction=[friction, 0.005, 0.0001],
            **kw,
        )
        out.append(geom)
    return out


def obstacle_geom_size(obstacle: Obstacle) -> tuple[str, list[float]]:
    """MuJoCo's geom type name and ``size`` of a scene obstacle: the scene gives full sides (box) and the full length
    (cylinder), MuJoCo half sides and the half-length."""
    s = [float(x) for x in obstacle.size]
    if obstacle.shape == "box":
        return "box", [0.5 * s[0], 0.5 * s[1], 0.5 * s[2]]
    if obstacle.shape == "cylinder":
        return "cylinder", [s[0], 0.5 * s[1], 0.0]
    if obstacle.shape == "sphere":
        return "sphere", [s[0], 0.0, 0.0]
    raise ParameterError(f"obstacle shape {obstacle.shape!r} is not supported by the MuJoCo plant")


def obstacle_geom_name(index: int, obstacle: Obstacle) -> str:
    """The geom name of the scene's obstacle ``index``: ``obstacle_<index>``, then ``_<name>`` for a named one."""
    base = f"obstacle_{index}"
    return base if obstacle.name in ("", base) else f"{base}_{obstacle.name}"


def _add_obstacles(mj: Any, spec: Any, obstacles: Sequence[Obstacle], contact: ContactSettings) -> None:
    kinds = {"box": mj.mjtGeom.mjGEOM_BOX, "cylinder": mj.mjtGeom.mjGEOM_CYLINDER, "sphere": mj.mjtGeom.mjGEOM_SPHERE}
    for i, obstacle in enumerate(obstacles):
        kind, size = obstacle_geom_size(obstacle)
        placement = obstacle.placement()
        geom = spec.worldbody.add_geom(
            name=obstacle_geom_name(i, obstacle),
            type=kinds[kind],
            size=size,
            pos=placement.translation.tolist(),
            quat=quat_wxyz(placement.rotation),
            contype=0,
            conaffinity=1,  # the robot's shapes (contype 1) touch it; obstacles and the ground do not touch each other
            group=0,
        )
        geom.friction = [contact.friction, 0.005, 0.0001]
        geom.solref = [contact.timeconst, contact.dampratio]


def mujoco_model(
    robot: Robot,
    contact: ContactSettings,
    *,
    free_planar_root: bool = False,
    ground: bool = True,
    wheels: dict[str, float] | None = None,
    obstacles: Sequence[Obstacle] = (),
) -> Any:
    """The ``MjSpec`` of ``robot`` (see the module docstring), not compiled.

    Args:
        robot: the plant's robot; its inertias must satisfy the triangle inequality (:func:`balance_inertias`).
        contact: the contact model.
        free_planar_root: replace the planar root (root_x, root_y, root_yaw) by a free joint (a base that stands on
            its wheels); otherwise the robot must have a fixed base.
        ground: add the ground plane z = 0 (an arm mounted on a wall, like the thesis's planar arms that swing below
            their base, runs without it).
        wheels: driving-wheel joint names and their rolling radius R [m]: such a wheel touches the ground with a
            cylinder of radius R about its axis (its own shapes are kept for display only), so that MuJoCo's wheel
            rolls on the radius the controllers assume (TIAGo's wheel mesh, a polygon, is 0.2 mm smaller).
        obstacles: the scene's obstacles, added as static world geoms the robot collides with.

    Raises:
        RobotLoadError: a joint or a geometry kind the generator does not handle, or a planar root not at the
            world's origin.
    """
    mj = import_mujoco()
    model = robot.model
    spec = mj.MjSpec()
    spec.modelname = model.name or "robot"
    spec.compiler.inertiafromgeom = mj.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.compiler.balanceinertia = False  # balanced explicitly (balance_inertias), so that the change is reported
    spec.option.gravity = model.gravity.linear.tolist()
    spec.option.cone = mj.mjtCone.mjCONE_ELLIPTIC if contact.cone == "elliptic" else mj.mjtCone.mjCONE_PYRAMIDAL
    spec.option.impratio = contact.impratio
    if ground or free_planar_root:
        plane = spec.worldbody.add_geom(
            name="ground", type=mj.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 1.0], contype=0, conaffinity=1
        )
        plane.friction = [contact.friction, 0.005, 0.0001]
        plane.solref = [contact.timeconst, contact.dampratio]
    spec.default.geom.solref = [contact.timeconst, contact.dampratio]
    _add_obstacles(mj, spec, obstacles, contact)
    bodies: dict[int, Any] = {0: spec.worldbody}
    root = 0
    if free_planar_root:
        names = [model.names[j] for j in range(1, min(4, model.njoints))]
        if names != ["root_x", "root_y", "root_yaw"]:
            raise RobotLoadError(f"{model.name}: a free base needs the planar root (root_x, root_y, root_yaw) first")
        placement = model.jointPlacements[1] * model.jointPlacements[2] * model.jointPlacements[3]
        if not placement.isIdentity(1e-12):
            raise RobotLoadError(f"{model.name}: the planar root is not at the world's origin")
        body = spec.worldbody.add_body(name="base")
        body.add_freejoint(name="base_free")
        inertia = pin.Inertia.Zero()
        for j in (1, 2, 3):
            inertia = inertia + model.inertias[j]  # root_x, root_y massless; root_yaw carries the base link
        set_inertia(body, inertia)
        _add_geoms(mj, spec, body, robot, 3, contact.friction)
        bodies.update({1: spec.worldbody, 2: spec.worldbody, 3: body})
        root = 3
    for j in range(root + 1, model.njoints):
        kind, axis = _joint_kind(model, j)
        placement = model.jointPlacements[j]
        parent = bodies[model.parents[j]]
        body = parent.add_body(
            name=f"body_{model.names[j]}", pos=placement.translation.tolist(), quat=quat_wxyz(placement.rotation)
        )
        jtype = mj.mjtJoint.mjJNT_HINGE if kind == "hinge" else mj.mjtJoint.mjJNT_SLIDE
        armature = float(model.armature[model.idx_vs[j]])
        body.add_joint(name=model.names[j], type=jtype, axis=list(axis), armature=armature)
        set_inertia(body, model.inertias[j])
        wheel = (wheels or {}).get(model.names[j])
        _add_geoms(mj, spec, body, robot, j, contact.friction, collide=wheel is None)
        if wheel is not None:
            _wheel_cylinder(mj, body, robot, j, axis, wheel, contact.friction)
        bodies[j] = body
        spec.add_actuator(
            name=f"motor_{model.names[j]}", target=model.names[j], trntype=mj.mjtTrn.mjTRN_JOINT, gear=[1.0] + [0.0] * 5
        )
    return spec


def set_inertia(body: Any, inertia: pin.Inertia) -> None:
    """A MuJoCo body's explicit inertial: Pinocchio's mass, centre of mass, principal moments and axes."""
    body.explicitinertial = True
    body.mass = float(inertia.mass)
    body.ipos = inertia.lever.tolist()
    moments, axes = np.linalg.eigh(inertia.inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 0] *= -1.0
    body.inertia = np.maximum(moments, 0.0).tolist()
    body.iquat = quat_wxyz(axes)


def compile_model(spec: Any, robot: Robot) -> Any:
    """The compiled ``MjModel`` of ``spec``; RobotLoadError naming ``robot`` when MuJoCo refuses it."""
    try:
        return spec.compile()
    except ValueError as exc:
        raise RobotLoadError(f"{robot.source.source}: MuJoCo cannot compile the generated model: {exc}") from None
