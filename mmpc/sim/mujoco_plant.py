"""A plant on an independent engine: MuJoCo, generated from the same Pinocchio model the controller uses.

:func:`mujoco_model` turns a :class:`~mmpc.robot.Robot` (a URDF, an example-robot-data robot or a composed mobile
manipulator, with any ``[plant]`` mismatch already applied) into an ``MjModel`` through ``MjSpec``: one MuJoCo body
per Pinocchio joint at the joint's placement, the joint's axis, the body's mass, centre of mass and inertia, a
torque motor (gear 1, no limits) on every actuated joint, a ground plane, and the robot's geometry (the visual
shapes: boxes, cylinders, spheres, capsules and meshes, whose vertices MuJoCo wraps in their convex hull) as
collision geometry against the ground and the scene's obstacles only (no self-collision: Pinocchio's plant has
none either). Joint limits, damping and friction loss are absent, as in the Pinocchio plant; Pinocchio's armature
becomes MuJoCo's.

Inertias whose principal moments break the triangle inequality (the thesis's idealized links: wrists with a
single moment, a column with one) are not a rigid body's, and MuJoCo refuses a moving body with no mass or a zero
moment (the thesis's point masses); :func:`balance_inertias` makes them acceptable with the smallest change it can
(the largest moment kept, the others raised; a floor of 1e-6 of the robot's scale), reports each change
(:class:`InertiaChange`) and gives the Pinocchio robot with the same inertias, so that an engine comparison
compares engines, not models.

:class:`MujocoArmPlant` (a fixed-base robot, w = v) and :class:`MujocoBasePlant` (a differential drive with any arm,
w = eta: the wheel and joint rates) offer the stepping capability :class:`~mmpc.sim.NativeSteppingPlant`:
:func:`~mmpc.sim.simulate` hands them the held torque and MuJoCo integrates one step with the same dt; the
controller reads q and w projected from the MuJoCo state (for the base: x, y and the yaw of the free joint, the
wheel and arm angles and rates). ``rk4`` selects ``mjINT_RK4`` and semi-implicit Euler ``mjINT_EULER`` (MuJoCo's
Euler updates the velocity first, then the position with the new velocity: the same scheme). The base stands on its
wheels and casters: the wheels roll on the ground by friction (``ContactSettings``) and may slip; a caster (a base
geometry touching the ground at the start) is a frictionless support (a swivel caster transmits no tangential
force).

The scene's obstacles (:class:`~mmpc.scene.Obstacle`: a box of full sides ``size``, a cylinder of ``[radius,
length]`` about its z axis, a sphere of ``[radius]``, at ``xyz`` turned by ``rpy``) become static world geoms with
MuJoCo's half-size convention (a box's half sides, a cylinder's radius and half-length), the ground's friction and
contact softness: the robot meets them physically (Pinocchio's plant passes through them; there they are the
controllers' and the clearance's only).

``mujoco`` is an optional dependency (``pip install mmpc[mujoco]``); it is imported when a plant is built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from mmpc.errors import ParameterError, RobotLoadError
from mmpc.robot import Robot

if TYPE_CHECKING:
    from collections.abc import Sequence

    from mmpc.base import DiffDriveModel
    from mmpc.scene import Obstacle

__all__ = [
    "ContactSettings",
    "InertiaChange",
    "MujocoArmPlant",
    "MujocoBasePlant",
    "WheelContactLog",
    "WheelContactMetrics",
    "balance_inertias",
    "import_mujoco",
    "mujoco_model",
    "obstacle_geom_name",
    "obstacle_geom_size",
]

#: Geometry group of the robot's shapes in the generated model (the ground is group 0).
ROBOT_GROUP = 1


def import_mujoco() -> Any:
    """The ``mujoco`` module, or a :class:`~mmpc.errors.ParameterError` saying how to install it."""
    try:
        import mujoco
    except ImportError as exc:
        raise ParameterError(
            f"the MuJoCo plant needs the mujoco package ({exc}): pip install 'mmpc[mujoco]' (or pip install mujoco)"
        ) from None
    return mujoco


@dataclass(frozen=True)
class ContactSettings:
    """The contact model of the generated MuJoCo scene.

    Attributes:
        friction: sliding friction coefficient μ [-] between the wheels (any robot geometry but the casters) and
            the ground; the pair's coefficient is the larger of the two geoms', the ground's is set equal.
        timeconst: contact stiffness as a time constant [s] (MuJoCo ``solref[0]``; MuJoCo's default 0.02); it must
            be at least 2 dt to be resolved (MuJoCo clamps it otherwise).
        dampratio: contact damping ratio [-] (``solref[1]``, default 1: critical).
        cone: friction cone, ``"elliptic"`` (default) or ``"pyramidal"`` (MuJoCo's default).
        impratio: frictional-to-normal constraint impedance ratio [-] (MuJoCo's ``impratio``; > 1 reduces slip of
            the elliptic cone's soft friction, default 1).
    """

    friction: float = 1.0
    timeconst: float = 0.02
    dampratio: float = 1.0
    cone: str = "elliptic"
    impratio: float = 1.0

    def __post_init__(self) -> None:
        for name in ("friction", "timeconst", "dampratio", "impratio"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ParameterError(f"plant.{name} = {value!r} must be a finite number >= 0")
        if self.timeconst <= 0 or self.dampratio <= 0 or self.impratio <= 0:
            raise ParameterError("plant.contact timeconst, dampratio and impratio must be > 0")
        if self.cone not in ("elliptic", "pyramidal"):
            raise ParameterError(f"plant.contact.cone = {self.cone!r} is not 'elliptic' or 'pyramidal'")


@dataclass(frozen=True)
class InertiaChange:
    """One body whose inertia was changed for MuJoCo: mass [kg] and principal moments [kg m²] before and after."""

    joint: str
    link: str
    mass: tuple[float, float]  # before, after
    before: tuple[float, float, float]
    after: tuple[float, float, float]
    reason: str  # "balanced" (triangle inequality) and/or "bounded" (below MuJoCo's minimum)

    def as_dict(self) -> dict[str, Any]:
        return {
            "joint": self.joint,
            "link": self.link,
            "mass": list(self.mass),
            "before": list(self.before),
            "after": list(self.after),
            "reason": self.reason,
        }

    def line(self) -> str:
        b = ", ".join(f"{x:.4g}" for x in self.before)
        a = ", ".join(f"{x:.4g}" for x in self.after)
        mass = "" if self.mass[0] == self.mass[1] else f", mass {self.mass[0]:.4g} -> {self.mass[1]:.4g} kg"
        return f"{self.link} {self.reason}: moments ({b}) -> ({a}) kg m²{mass}"


#: The smallest mass and principal moment a moving body gets, relative to the robot's largest body mass and its
#: largest inertia about a joint (MuJoCo refuses a moving body below its mjMINVAL; the thesis's point masses and
#: massless wrists are): small enough to change accelerations by ~1e-6 relative, large enough for MuJoCo.
INERTIA_FLOOR = 1e-6


def _violates(moments: np.ndarray) -> bool:
    a, b, c = sorted(float(x) for x in moments)
    return a + b < c * (1.0 - 1e-9) - 1e-12


def _balanced(moments: np.ndarray) -> np.ndarray:
    """The two smaller principal moments raised by the same amount until I1 + I2 = I3 (the largest is kept)."""
    order = np.argsort(moments)
    a, b, c = moments[order]
    delta = 0.5 * (c - a - b)
    out = moments.copy()
    out[order[0]], out[order[1]] = a + delta, b + delta
    return out


def balance_inertias(robot: Robot, merged: tuple[int, ...] = ()) -> tuple[Robot, tuple[InertiaChange, ...]]:
    """The robot with inertias MuJoCo accepts, and the changes; the robot itself when none is needed.

    Principal moments I1 <= I2 <= I3 that break the triangle inequality (I1 + I2 < I3) get the two smaller ones
    raised by the same amount until I1 + I2 = I3: the largest moment, about the joint's axis in the thesis's
    idealized links, is kept (MuJoCo's own ``balanceinertia`` replaces all three by their mean, which would cut the
    thesis column's moment about joint 1 from 0.5 to 0.167 kg m²); then a mass or a moment below
    :data:`INERTIA_FLOOR` times the robot's largest body mass, or its largest inertia about a joint axis, is raised
    to it (MuJoCo's ``boundmass`` / ``boundinertia``). The mass and centre of mass are otherwise kept.

    ``merged``: joints whose bodies MuJoCo does not see on their own (the planar root's massless root_x, root_y,
    merged into the free base): left as they are."""
    model = robot.model
    bodies = [j for j in range(1, model.njoints) if j not in merged]
    if not bodies:
        return robot, ()
    max_mass = max(float(model.inertias[j].mass) for j in bodies)
    max_inertia = 0.0
    for j in bodies:
        i = model.inertias[j]
        about_joint = i.inertia + i.mass * (float(i.lever @ i.lever) * np.eye(3) - np.outer(i.lever, i.lever))
        max_inertia = max(max_inertia, float(np.linalg.eigvalsh(about_joint).max()))
    m_floor, i_floor = INERTIA_FLOOR * max_mass, INERTIA_FLOOR * max_inertia
    changes = []
    out = None
    for j in bodies:
        inertia = model.inertias[j]
        moments, axes = np.linalg.eigh(inertia.inertia)
        reasons = []
        new = moments.copy()
        if _violates(moments):
            new = _balanced(moments)
            reasons.append("balanced")
        if new.min() < i_floor:
            new = np.maximum(new, i_floor)
            reasons.append("bounded")
        mass = float(inertia.mass)
        new_mass = max(mass, m_floor)
        if new_mass != mass and "bounded" not in reasons:
            reasons.append("bounded")
        if not reasons:
            continue
        if out is None:
            out = robot.copy()
        out.model.inertias[j] = pin.Inertia(new_mass, inertia.lever.copy(), axes @ np.diag(new) @ axes.T)
        links = [f.name for f in model.frames if f.parentJoint == j and f.type == pin.FrameType.BODY]
        changes.append(
            InertiaChange(
                model.names[j],
                links[0] if links else model.names[j],
                (mass, new_mass),
                tuple(float(x) for x in moments),  # type: ignore[arg-type]
                tuple(float(x) for x in new),  # type: ignore[arg-type]
                " and ".join(reasons),
            )
        )
    if out is None:
        return robot, ()
    out.data = out.model.createData()
    return out, tuple(changes)


def _quat_wxyz(rotation: np.ndarray) -> list[float]:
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
            quat=_quat_wxyz(obj.placement.rotation),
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
            quat=_quat_wxyz(placement.rotation),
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
        _set_inertia(body, inertia)
        _add_geoms(mj, spec, body, robot, 3, contact.friction)
        bodies.update({1: spec.worldbody, 2: spec.worldbody, 3: body})
        root = 3
    for j in range(root + 1, model.njoints):
        kind, axis = _joint_kind(model, j)
        placement = model.jointPlacements[j]
        parent = bodies[model.parents[j]]
        body = parent.add_body(
            name=f"body_{model.names[j]}", pos=placement.translation.tolist(), quat=_quat_wxyz(placement.rotation)
        )
        jtype = mj.mjtJoint.mjJNT_HINGE if kind == "hinge" else mj.mjtJoint.mjJNT_SLIDE
        armature = float(model.armature[model.idx_vs[j]])
        body.add_joint(name=model.names[j], type=jtype, axis=list(axis), armature=armature)
        _set_inertia(body, model.inertias[j])
        wheel = (wheels or {}).get(model.names[j])
        _add_geoms(mj, spec, body, robot, j, contact.friction, collide=wheel is None)
        if wheel is not None:
            _wheel_cylinder(mj, body, robot, j, axis, wheel, contact.friction)
        bodies[j] = body
        spec.add_actuator(
            name=f"motor_{model.names[j]}", target=model.names[j], trntype=mj.mjtTrn.mjTRN_JOINT, gear=[1.0] + [0.0] * 5
        )
    return spec


def _set_inertia(body: Any, inertia: pin.Inertia) -> None:
    body.explicitinertial = True
    body.mass = float(inertia.mass)
    body.ipos = inertia.lever.tolist()
    moments, axes = np.linalg.eigh(inertia.inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 0] *= -1.0
    body.inertia = np.maximum(moments, 0.0).tolist()
    body.iquat = _quat_wxyz(axes)


def _compile(spec: Any, robot: Robot) -> Any:
    try:
        return spec.compile()
    except ValueError as exc:
        raise RobotLoadError(f"{robot.source.source}: MuJoCo cannot compile the generated model: {exc}") from None


class _Stepper:
    """The MuJoCo model and data, the timestep and integrator set from the loop's (dt, rk4)."""

    def __init__(self, robot: Robot, spec: Any) -> None:
        self._mj = import_mujoco()
        self.robot = robot
        self.mj_model = _compile(spec, robot)
        self.mj_data = self._mj.MjData(self.mj_model)
        self._scratch = self._mj.MjData(self.mj_model)
        self._dt = -1.0
        self._rk4: bool | None = None
        self._q_out: np.ndarray | None = None
        self._w_out: np.ndarray | None = None

    @property
    def has_native_step(self) -> bool:
        """True: MuJoCo integrates every step (:class:`~mmpc.sim.NativeSteppingPlant`)."""
        return True

    def _configure(self, dt: float, rk4: bool) -> None:
        if dt != self._dt or rk4 != self._rk4:
            opt = self.mj_model.opt
            opt.timestep = dt
            opt.integrator = self._mj.mjtIntegrator.mjINT_RK4 if rk4 else self._mj.mjtIntegrator.mjINT_EULER
            self._dt, self._rk4 = dt, rk4

    def _is_current(self, q: np.ndarray, w: np.ndarray) -> bool:
        qo, wo = self._q_out, self._w_out
        if qo is None or wo is None:
            return False
        return (q is qo and w is wo) or (np.array_equal(q, qo) and np.array_equal(w, wo))


class MujocoArmPlant(_Stepper):
    """A fixed-base robot on MuJoCo: w = v, tau = the joint torques (v order).

    Args:
        robot: the plant's robot (fixed base); its inertias are made acceptable to MuJoCo by
            :func:`balance_inertias` (``inertia_changes`` lists what changed; ``robot`` is then the changed one).
        contact: the contact model (with the ground, an arm that touches it feels it).
        ground: add the ground plane.
        obstacles: the scene's obstacles (static geoms the arm collides with).

    Raises:
        RobotLoadError: a floating or planar root, an unsupported joint or geometry, or an inertia MuJoCo refuses.

    Examples:
        The same controller on MuJoCo and on Pinocchio (RK4, dt = 1 ms): the same trajectory to round-off.

        >>> import numpy as np
        >>> from mmpc import load_robot
        >>> from mmpc.control import ComputedTorque, PDLaw
        >>> from mmpc.plan import JointSetpoint
        >>> from mmpc.sim import ArmPlant, MujocoArmPlant, SimSettings, simulate
        >>> robot = load_robot("ur5", load_visuals=False)
        >>> runs = []
        >>> for plant in (ArmPlant(robot), MujocoArmPlant(robot)):
        ...     ctrl = ComputedTorque(robot, PDLaw.create(25.0, 10.0, 6), JointSetpoint(np.full(6, 0.5)))
        ...     runs.append(simulate(plant, ctrl, np.zeros(6), np.zeros(6), SimSettings(duration=0.5)).q)
        >>> bool(np.abs(runs[0] - runs[1]).max() < 1e-12)
        True
    """

    def __init__(
        self,
        robot: Robot,
        contact: ContactSettings | None = None,
        ground: bool = True,
        obstacles: Sequence[Obstacle] = (),
    ) -> None:
        robot, self.inertia_changes = balance_inertias(robot)
        if robot.source.root_joint is not None:
            raise RobotLoadError(
                f"{robot.source.source}: the MuJoCo arm plant takes a fixed-base robot, not root_joint = "
                f"'{robot.source.root_joint}'"
            )
        super().__init__(robot, mujoco_model(robot, contact or ContactSettings(), ground=ground, obstacles=obstacles))
        self.nw = robot.nv
        self.nu = robot.nv
        model, m = robot.model, self.mj_model
        scalar_q: list[int] = []
        scalar_pos: list[int] = []
        unb_q: list[int] = []
        unb_pos: list[int] = []
        v_idx: list[int] = []
        dof: list[int] = []
        for j in range(1, model.njoints):
            jm = m.joint(model.names[j])
            v_idx.append(model.idx_vs[j])
            dof.append(int(jm.dofadr[0]))
            if model.nqs[j] == 2:
                unb_q.append(model.idx_qs[j])
                unb_pos.append(int(jm.qposadr[0]))
            else:
                scalar_q.append(model.idx_qs[j])
                scalar_pos.append(int(jm.qposadr[0]))
        self._sq, self._spos = np.array(scalar_q, dtype=np.intp), np.array(scalar_pos, dtype=np.intp)
        self._uq, self._upos = np.array(unb_q, dtype=np.intp), np.array(unb_pos, dtype=np.intp)
        self._v, self._dof = np.array(v_idx, dtype=np.intp), np.array(dof, dtype=np.intp)
        # actuators follow the joints, so ctrl = tau[v of each joint]
        #: Steps that ended with the robot touching the ground (an arm spec meant to move freely should have none).
        self.contact_steps = 0
        #: Steps that ended with the robot touching one of the scene's obstacles.
        self.obstacle_contact_steps = 0
        self._obstacle_geoms = np.array(
            [m.geom(obstacle_geom_name(i, o)).id for i, o in enumerate(obstacles)], dtype=np.intp
        )
        self._identity = (
            not unb_q
            and np.array_equal(self._sq, self._spos)
            and np.array_equal(self._v, self._dof)
            and np.array_equal(self._v, np.arange(robot.nv))
        )

    def _to_mujoco(self, d: Any, q: np.ndarray, w: np.ndarray) -> None:
        if self._identity:
            d.qpos[:] = q
            d.qvel[:] = w
            return
        d.qpos[self._spos] = q[self._sq]
        if self._uq.size:
            d.qpos[self._upos] = np.arctan2(q[self._uq + 1], q[self._uq])
        d.qvel[self._dof] = w[self._v]

    def _from_mujoco(self, d: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._identity:
            return d.qpos.copy(), d.qvel.copy(), d.qacc.copy()
        q = np.empty(self.robot.nq)
        q[self._sq] = d.qpos[self._spos]
        if self._uq.size:
            angle = d.qpos[self._upos]
            q[self._uq], q[self._uq + 1] = np.cos(angle), np.sin(angle)
        w = np.empty(self.nw)
        a = np.empty(self.nw)
        w[self._v] = d.qvel[self._dof]
        a[self._v] = d.qacc[self._dof]
        return q, w, a

    def _ctrl(self, tau: np.ndarray) -> np.ndarray:
        return tau if self._identity else tau[self._v]

    def native_step(
        self, q: np.ndarray, w: np.ndarray, tau: np.ndarray, dt: float, rk4: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q⁺, w⁺, ẇ) after one MuJoCo step of ``dt`` [s] with ``tau`` [N m] held; ẇ is MuJoCo's ``qacc`` after
        the step: Euler, the acceleration at the start; RK4, the stages' weighted mean (w⁺ − w)/dt."""
        self._configure(dt, rk4)
        d = self.mj_data
        if not self._is_current(q, w):
            self._to_mujoco(d, q, w)
        d.ctrl[:] = self._ctrl(tau)
        self._mj.mj_step(self.mj_model, d)
        if d.ncon:
            if self._obstacle_geoms.size:  # the robot touches the ground or an obstacle, nothing else
                hit = np.isin(d.contact.geom[: d.ncon], self._obstacle_geoms).any(axis=1)
                self.obstacle_contact_steps += bool(hit.any())
                self.contact_steps += not bool(hit.all())
            else:
                self.contact_steps += 1
        q_next, w_next, a = self._from_mujoco(d)
        self._q_out, self._w_out = q_next, w_next
        return q_next, w_next, a

    def rates(self, q: np.ndarray, w: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(v, MuJoCo's forward acceleration at (q, v) under ``tau``), on a scratch data (the state is untouched)."""
        s = self._scratch
        self._to_mujoco(s, q, w)
        s.ctrl[:] = self._ctrl(tau)
        self._mj.mj_forward(self.mj_model, s)
        return w, self._from_mujoco(s)[2]

    def tangent(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """w itself."""
        return w

    def joint_velocity(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """w itself."""
        return w


@dataclass(frozen=True)
class WheelContactMetrics:
    """Wheel-ground contact over a run (from the samples of :class:`WheelContactLog`).

    Attributes:
        max_lateral_slip: max |lateral velocity of the axle midpoint A| in the base frame [m/s] (eq. 3.3).
        max_slip_velocity: max |wheel-centre forward speed − R φ̇| over both wheels [m/s] (eq. 3.6).
        max_slip_ratio: max |R φ̇ − v| / max(|R φ̇|, |v|) over both wheels where the larger exceeds 0.01 m/s [-].
        min_normal_force: smallest normal force on a driving wheel [N] (0: a wheel lifted).
        max_normal_force: largest normal force on a driving wheel [N].
        max_tilt: largest angle between the base's z axis and the vertical [rad].
        min_base_height: lowest height of the base frame's origin [m] (below 0: sunk into the soft ground).
    """

    max_lateral_slip: float
    max_slip_velocity: float
    max_slip_ratio: float
    min_normal_force: float
    max_normal_force: float
    max_tilt: float
    min_base_height: float

    def as_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass(frozen=True)
class WheelContactLog:
    """Samples of the base's contact state, one every ``log_every`` steps of :class:`MujocoBasePlant`.

    Arrays: ``t`` (n,) [s]; ``lateral_slip`` (n,) [m/s]; ``slip_velocity`` (n, 2) [m/s], ``slip_ratio`` (n, 2) [-],
    ``normal_force`` (n, 2) [N], right wheel first; ``tilt`` (n,) [rad]; ``height`` (n,) [m].
    """

    t: np.ndarray
    lateral_slip: np.ndarray
    slip_velocity: np.ndarray
    slip_ratio: np.ndarray
    normal_force: np.ndarray
    tilt: np.ndarray
    height: np.ndarray

    def metrics(self) -> WheelContactMetrics:
        def peak(x: np.ndarray) -> float:
            return float(np.abs(x).max()) if x.size else 0.0

        f = self.normal_force
        return WheelContactMetrics(
            max_lateral_slip=peak(self.lateral_slip),
            max_slip_velocity=peak(self.slip_velocity),
            max_slip_ratio=peak(self.slip_ratio),
            min_normal_force=float(f.min()) if f.size else 0.0,
            max_normal_force=float(f.max()) if f.size else 0.0,
            max_tilt=peak(self.tilt),
            min_base_height=float(self.height.min()) if self.height.size else 0.0,
        )


#: Below this speed [m/s] (both the rim's and the centre's) a wheel's slip ratio is 0 (not defined at rest).
SLIP_RATIO_SPEED = 0.01


class MujocoBasePlant(_Stepper):
    """A differential-drive robot (with any arm) on MuJoCo, standing on its wheels: w = eta = [φ̇_R, φ̇_L, joints].

    The planar root becomes a free joint; the controller reads q = [x, y, θ, joints (Pinocchio's layout)] with (x, y)
    the base frame's origin and θ its yaw (unwrapped across ±π), and eta from the wheel and joint rates. The pose
    rows need not satisfy the rolling constraints: the wheels may slip.

    Args:
        base: the plant's differential-drive model (its robot, planar root); the robot's inertias are made
            acceptable to MuJoCo by :func:`balance_inertias` (``inertia_changes``); the base's kinematics (wheel
            radius, eta order) are used as they are.
        contact: the contact model.
        log_every: steps between two samples of :meth:`contact_log` (slip, wheel forces).
        obstacles: the scene's obstacles (static geoms the robot collides with).

    Raises:
        RobotLoadError: see :func:`mujoco_model`, or no geometry on a driving wheel (nothing to roll on).
    """

    def __init__(
        self,
        base: DiffDriveModel,
        contact: ContactSettings | None = None,
        log_every: int = 10,
        obstacles: Sequence[Obstacle] = (),
    ) -> None:
        contact = contact or ContactSettings()
        robot, self.inertia_changes = balance_inertias(base.robot, merged=(1, 2))
        g = base.geometry
        names = base.robot.model.names
        joint_of_v = {base.robot.model.idx_vs[j]: j for j in range(1, base.robot.model.njoints)}
        wheels = {names[joint_of_v[v]]: g.wheel_radius for v in base.drive_v_index}
        spec = mujoco_model(robot, contact, free_planar_root=True, wheels=wheels, obstacles=obstacles)
        super().__init__(robot, spec)
        if not (isinstance(log_every, int) and log_every >= 1):
            raise ParameterError(f"log_every = {log_every!r} must be an integer >= 1")
        self.base = base
        self.contact = contact
        self.nw = base.nw
        self.nu = base.nu
        self.log_every = log_every
        model, m = robot.model, self.mj_model
        eta_v = [*base.drive_v_index, *base.other_v_index]
        v_joint = {model.idx_vs[j]: j for j in range(4, model.njoints)}
        joints = [v_joint[v] for v in eta_v]
        self._dof = np.array([int(m.joint(model.names[j]).dofadr[0]) for j in joints], dtype=np.intp)
        # q: scalar joints copied, unbounded (cos, sin) from the angle
        sq: list[int] = []
        spos: list[int] = []
        uq: list[int] = []
        upos: list[int] = []
        for j in range(4, model.njoints):
            adr = int(m.joint(model.names[j]).qposadr[0])
            (uq if model.nqs[j] == 2 else sq).append(model.idx_qs[j])
            (upos if model.nqs[j] == 2 else spos).append(adr)
        self._sq, self._spos = np.array(sq, dtype=np.intp), np.array(spos, dtype=np.intp)
        self._uq, self._upos = np.array(uq, dtype=np.intp), np.array(upos, dtype=np.intp)
        # actuators were added in Pinocchio joint order: ctrl index of each eta entry
        order = list(range(4, model.njoints))
        self._act = np.array([order.index(j) for j in joints], dtype=np.intp)
        self._ctrl_buf = np.zeros(m.nu)
        g = base.geometry
        self._radius = g.wheel_radius
        self._signs = g.wheel_signs
        self._axle = g.axle_midpoint
        self._wheel_bodies = [int(m.body(f"body_{model.names[v_joint[v]]}").id) for v in base.drive_v_index]
        wheel_geoms = [np.flatnonzero(m.geom_bodyid == b) for b in self._wheel_bodies]
        if any(len(x) == 0 for x in wheel_geoms):
            raise RobotLoadError(f"{robot.source.source}: a driving wheel has no geometry for MuJoCo to roll on")
        self._base_body = int(m.body("base").id)
        self._casters = self._mark_casters()
        self._f6 = np.zeros(6)
        d = self.mj_data
        self._qpos, self._qvel, self._qacc, self._ctrl = d.qpos, d.qvel, d.qacc, d.ctrl
        self._nq = robot.nq
        self._uq1 = self._uq + 1
        self._has_unbounded = bool(self._uq.size)
        self._yaw = 0.0
        self._steps = 0
        self._log: list[tuple[float, ...]] = []

    def _mark_casters(self) -> tuple[str, ...]:
        """Shapes of the base that touch the ground with the base frame on it, level (the default state), are
        casters: frictionless supports (a swivel caster transmits no tangential force)."""
        mj, m = self._mj, self.mj_model
        d = self._mj.MjData(m)
        mj.mj_forward(m, d)  # collision detection at the default state
        ground = int(m.geom("ground").id)
        found = set()
        for i in range(d.ncon):
            g1, g2 = (int(x) for x in d.contact.geom[i])
            other = g2 if g1 == ground else g1 if g2 == ground else -1
            if other >= 0 and m.geom_bodyid[other] == self._base_body:
                found.add(other)
        for g in found:
            m.geom_condim[g] = 1  # frictionless
            m.geom_priority[g] = 1  # its condim wins over the ground's
        return tuple(sorted(m.geom(g).name for g in found))

    @property
    def casters(self) -> tuple[str, ...]:
        """Names of the base geometries treated as frictionless casters."""
        return self._casters

    def set_state(self, q: np.ndarray, w: np.ndarray) -> None:
        """Place the base at (x, y, θ) of ``q`` on the ground, the joints at q, moving with v = S(q) eta."""
        m, d = self.mj_model, self.mj_data
        self._mj.mj_resetData(m, d)
        th = float(q[2])
        d.qpos[:3] = (q[0], q[1], 0.0)
        d.qpos[3:7] = (math.cos(th / 2), 0.0, 0.0, math.sin(th / 2))
        d.qpos[self._spos] = q[self._sq]
        if self._uq.size:
            d.qpos[self._upos] = np.arctan2(q[self._uq + 1], q[self._uq])
        v = self.base.velocity(q, w)
        d.qvel[:6] = (v[0], v[1], 0.0, 0.0, 0.0, v[2])
        d.qvel[self._dof] = w
        self._mj.mj_forward(m, d)  # positions and contacts of the start, for the first log sample
        self._yaw = th
        self._steps = 0
        self._log = []

    def _read(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        qpos = self._qpos  # views of the data's arrays, taken once
        x, y, _, qw, qx, qy, qz = qpos[:7].tolist()
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        self._yaw += math.remainder(yaw - self._yaw, 2.0 * math.pi)
        q = np.empty(self._nq)
        q[0], q[1], q[2] = x, y, self._yaw
        q[self._sq] = qpos[self._spos]
        if self._has_unbounded:
            angle = qpos[self._upos]
            q[self._uq] = np.cos(angle)
            q[self._uq1] = np.sin(angle)
        return q, self._qvel[self._dof], self._qacc[self._dof]

    def native_step(
        self, q: np.ndarray, w: np.ndarray, tau: np.ndarray, dt: float, rk4: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q⁺, eta⁺, etȧ) after one MuJoCo step of ``dt`` [s] with ``tau`` [N m] (eta order) held."""
        self._configure(dt, rk4)
        d = self.mj_data
        if not self._is_current(q, w):
            self.set_state(q, w)
        self._ctrl[self._act] = tau
        self._mj.mj_step(self.mj_model, d)
        self._steps += 1
        if self._steps % self.log_every == 0:
            self._sample()
        q_next, w_next, a = self._read()
        self._q_out, self._w_out = q_next, w_next
        return q_next, w_next, a

    def _sample(self) -> None:
        """One row of the contact log after a step: the velocities at its end, the positions and contact forces
        MuJoCo computed at its start (one step apart); in Python floats, cheaper than numpy on 3-vectors."""
        mj, m, d = self._mj, self.mj_model, self.mj_data
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = d.xmat[self._base_body].tolist()
        vx, vy, vz, ax, ay, az = d.qvel[:6].tolist()  # the free joint: world linear, local angular velocity
        wx, wy, wz = r00 * ax + r01 * ay + r02 * az, r10 * ax + r11 * ay + r12 * az, r20 * ax + r21 * ay + r22 * az
        xa, ya = self._axle
        rx, ry, rz = r00 * xa + r01 * ya, r10 * xa + r11 * ya, r20 * xa + r21 * ya  # A from the base origin
        lateral = (
            r01 * (vx + wy * rz - wz * ry) + r11 * (vy + wz * rx - wx * rz) + r21 * (vz + wx * ry - wy * rx)
        )  # the velocity of A along the base's y axis
        slip_v, ratio, force = [], [], []
        f6 = self._f6
        ncon = d.ncon
        if ncon:  # the bodies touched by each contact, as arrays (no per-contact Python object)
            touched = m.geom_bodyid[d.contact.geom[:ncon]]
        xpos = d.xpos
        ox, oy, oz = xpos[self._base_body].tolist()
        rates = d.qvel[self._dof[:2]].tolist()
        for k, body in enumerate(self._wheel_bodies):
            # wheel-centre forward speed (base x axis) vs the rim speed sign * R * phi_dot; the centre is fixed on
            # the base: v = v_O + omega x r
            px, py, pz = xpos[body].tolist()
            px, py, pz = px - ox, py - oy, pz - oz
            forward = r00 * (vx + wy * pz - wz * py) + r10 * (vy + wz * px - wx * pz) + r20 * (vz + wx * py - wy * px)
            rim = self._signs[k] * self._radius * rates[k]
            slip_v.append(forward - rim)
            scale = max(abs(rim), abs(forward))
            ratio.append((rim - forward) / scale if scale > SLIP_RATIO_SPEED else 0.0)
            total = 0.0
            if ncon:
                for i in np.flatnonzero((touched == body).any(axis=1)).tolist():
                    mj.mj_contactForce(m, d, i, f6)
                    total += f6[0]
            force.append(total)
        tilt = math.acos(max(-1.0, min(1.0, r22)))
        self._log.append((self._steps * self._dt, lateral, *slip_v, *ratio, *force, tilt, float(d.qpos[2])))

    def contact_log(self) -> WheelContactLog:
        """The samples so far (:class:`WheelContactLog`)."""
        a = np.array(self._log, dtype=float).reshape(-1, 10)
        return WheelContactLog(a[:, 0], a[:, 1], a[:, 2:4], a[:, 4:6], a[:, 6:8], a[:, 8], a[:, 9])

    def rates(self, q: np.ndarray, w: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(v, etȧ) at the plant's current state under ``tau`` (MuJoCo's forward dynamics on a copy of the data).

        Raises:
            ParameterError: (q, w) is not the plant's current state (the free base's height, tilt and slip are not
                in q and w: the state cannot be rebuilt from them).
        """
        if not self._is_current(q, w):
            raise ParameterError("the MuJoCo base plant evaluates its rates at its own current state only")
        mj, m, s = self._mj, self.mj_model, self._scratch
        mj.mj_copyData(s, m, self.mj_data)
        ctrl = self._ctrl_buf.copy()
        ctrl[self._act] = tau
        s.ctrl[:] = ctrl
        mj.mj_forward(m, s)
        return self.joint_velocity(q, w), s.qacc[self._dof].copy()

    def tangent(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """S(q) w (the rolling kinematics; MuJoCo's base may slip, see :meth:`joint_velocity`)."""
        return self.base.velocity(q, w)

    def joint_velocity(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Pinocchio's v at the plant's state: the base's real planar velocity (slip included) and the joint rates;
        S(q) w at any other (q, w)."""
        v = self.base.velocity(q, w)
        if self._is_current(q, w):
            d = self.mj_data
            R = np.asarray(d.xmat[self._base_body]).reshape(3, 3)
            v[0], v[1], v[2] = d.qvel[0], d.qvel[1], float(R[2] @ d.qvel[3:6])
        return v
