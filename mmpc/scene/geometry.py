"""The robot's collision geometry and the world's obstacles as coal shapes on a Pinocchio ``GeometryModel``.

Robot geometry comes from the URDF's ``<collision>`` tags (meshes resolved like the visuals,
:mod:`mmpc.packages`, and replaced by their convex hulls so that penetrations have a signed depth). A robot
whose URDF has no ``<collision>`` tag (the thesis robots of urdf/) uses its visual geometry instead, and
:attr:`RobotGeometry.note` says so. A composed robot (:mod:`mmpc.compose`) gets its base's and its arm's own
geometry, each by the same rule (the built-in base has visuals only; example-robot-data arms have
``<collision>`` tags).

Obstacles are boxes (``size = [lx, ly, lz]``), cylinders (``[radius, length]``, axis along the obstacle's z) and
spheres (``[radius]``) placed at ``xyz`` with roll-pitch-yaw ``rpy`` in the world frame. The ground is the
half-space z <= 0.
"""

from __future__ import annotations

import contextlib
import io
import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import numpy.typing as npt
import pinocchio as pin

from mmpc.errors import ParameterError, RobotLoadError
from mmpc.packages import resolve_mesh
from mmpc.robot import Robot
from mmpc.urdf_check import with_resolved_meshes
from mmpc.validate import finite_vector

__all__ = [
    "GROUND_NAME",
    "SHAPES",
    "Obstacle",
    "RobotGeometry",
    "as_obstacle",
    "ground_object",
    "has_collision_tags",
    "obstacle_objects",
    "robot_geometry",
]

#: Obstacle shapes and the number of entries of their ``size``.
SHAPES = {"box": 3, "cylinder": 2, "sphere": 1}
#: Name of the ground's geometry object.
GROUND_NAME = "ground"


@dataclass(frozen=True)
class Obstacle:
    """A fixed obstacle: ``shape`` with ``size`` [m] at ``xyz`` [m], turned by ``rpy`` [rad] (world frame)."""

    shape: str
    size: tuple[float, ...]
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str = ""

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ParameterError(f"obstacle shape {self.shape!r} is not one of {', '.join(map(repr, SHAPES))}")
        n = SHAPES[self.shape]
        size = finite_vector("obstacle size", self.size, n)
        if np.any(size <= 0):
            raise ParameterError(f"obstacle size {list(self.size)} must be > 0 [m]")
        finite_vector("obstacle xyz", self.xyz, 3)
        finite_vector("obstacle rpy", self.rpy, 3)

    def placement(self) -> pin.SE3:
        return pin.SE3(pin.rpy.rpyToMatrix(*self.rpy), np.asarray(self.xyz, dtype=float))

    def shape_object(self) -> coal.CollisionGeometry:
        s = self.size
        if self.shape == "box":
            return coal.Box(*s)
        if self.shape == "cylinder":
            return coal.Cylinder(s[0], s[1])
        return coal.Sphere(s[0])

    def footprint_radius(self) -> float:
        """Radius [m] of a vertical cylinder about ``xyz`` that holds the obstacle (a bound, for plots)."""
        s = self.size
        if self.shape == "box":
            return 0.5 * float(np.linalg.norm(s))
        if self.shape == "cylinder":
            return float(np.hypot(s[0], 0.5 * s[1]))
        return float(s[0])

    def as_dict(self) -> dict[str, object]:
        return {"shape": self.shape, "size": list(self.size), "xyz": list(self.xyz), "rpy": list(self.rpy)}


def ground_object() -> pin.GeometryObject:
    """The ground: the half-space z <= 0, fixed to the world."""
    hs = coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0)
    return pin.GeometryObject(GROUND_NAME, 0, 0, pin.SE3.Identity(), hs)


@dataclass(frozen=True)
class RobotGeometry:
    """The robot's collision geometry (objects attached to its joints) and where it came from."""

    model: pin.GeometryModel
    source: str  # "collision" (the URDF's <collision> tags) or "visual" (the fallback)
    note: str | None  # why the fallback was used


def _collision_meshes(urdf: Path, dirs: Sequence[Path]) -> dict[str, Path] | None:
    """The meshes of the ``<collision>`` tags, resolved; None when the URDF has no ``<collision>``."""
    root = ET.fromstring(urdf.read_bytes())
    tags = list(root.iter("collision"))
    if not tags:
        return None
    out: dict[str, Path] = {}
    for tag in tags:
        for mesh in tag.iter("mesh"):
            fn = mesh.get("filename")
            if fn is None:
                raise RobotLoadError(f"{urdf}: a collision <mesh> has no filename attribute")
            out.setdefault(fn, resolve_mesh(fn, urdf, list(dirs)))
    return out


def _package_dirs(robot: Robot) -> list[Path]:
    dirs = [Path(d) for d in robot.source.package_dirs]
    urdf = Path(robot.source.urdf_path)
    if not Path(robot.source.source).suffix and not Path(robot.source.source).exists():
        from mmpc.robot_build import erd_urdf

        with contextlib.suppress(RobotLoadError):
            dirs += erd_urdf(robot.source.source)[1]
    return [*dirs, urdf.parent]


def _convex(obj: pin.GeometryObject) -> None:
    """Replace a mesh by its convex hull (coal gives signed distances between convex shapes only)."""
    geom = obj.geometry
    if isinstance(geom, coal.BVHModelBase):
        geom.buildConvexHull(True, "Qt")
        obj.geometry = geom.convex


def has_collision_tags(robot: Robot) -> bool:
    """Whether the robot's URDF has ``<collision>`` geometry (a composed robot: no, its visuals are used)."""
    urdf = Path(robot.source.urdf_path) if robot.source.urdf_path else None
    if urdf is None or not urdf.is_file() or robot.source.composition is not None:
        return False
    return ET.fromstring(urdf.read_bytes()).find(".//collision") is not None


def _frame_in(model: pin.Model, name: str) -> int | None:
    """The frame ``name`` of a composed model: the arm's renamed one (``arm_`` + name) first, then ``name``."""
    from mmpc.compose import ARM_PREFIX

    for candidate in (ARM_PREFIX + name, name):
        if model.existFrame(candidate):
            return int(model.getFrameId(candidate))
    return None


def _composed_geometry(robot: Robot) -> RobotGeometry:
    """A composed robot's geometry: the base's and the arm's own (each its ``<collision>`` tags, else its
    visuals), moved onto the composed model by frame name: an object on frame f of a part, at placement P
    relative to f's joint, goes on the composed frame f' of the same name at f'.placement · f.placement⁻¹ · P."""
    from mmpc.compose import base_robot
    from mmpc.robot import reload_robot

    c = robot.source.composition
    assert c is not None
    base = base_robot(c.base, dict(c.base_params), load_visuals=True, package_dirs=c.base_package_dirs)
    arm = reload_robot(c.arm, load_visuals=False)
    if not has_collision_tags(arm):
        arm = reload_robot(c.arm, load_visuals=True)
    out = pin.GeometryModel()
    names: set[str] = set()
    sources, notes = [], []
    for part, prefix in ((base, ""), (arm, "arm_")):
        g = robot_geometry(part)
        sources.append(g.source)
        if g.note:
            notes.append(g.note)
        for obj in g.model.geometryObjects:
            f = part.model.frames[obj.parentFrame]
            cf = (
                _frame_in(robot.model, f.name)
                if prefix
                else (robot.model.getFrameId(f.name) if robot.model.existFrame(f.name) else None)
            )
            if cf is None:
                raise RobotLoadError(
                    f"{robot.source.source}: frame '{f.name}' of {part.name} is not in the composed model"
                )
            composed = robot.model.frames[cf]
            name = obj.name
            while name in names:
                name = "arm_" + name
            names.add(name)
            placement = composed.placement * f.placement.inverse() * obj.placement
            out.addGeometryObject(pin.GeometryObject(name, composed.parentJoint, cf, placement, obj.geometry))
    source = (
        "collision"
        if all(s == "collision" for s in sources)
        else "visual"
        if all(s == "visual" for s in sources)
        else "mixed"
    )
    note = "; ".join(notes) if notes else None
    return RobotGeometry(out, source, note)


def robot_geometry(robot: Robot) -> RobotGeometry:
    """The collision geometry of ``robot`` on its model (:mod:`module docstring <mmpc.scene.geometry>`)."""
    if robot.source.composition is not None:
        return _composed_geometry(robot)
    urdf = Path(robot.source.urdf_path) if robot.source.urdf_path else None
    meshes = None
    if urdf is not None and urdf.is_file():
        meshes = _collision_meshes(urdf, _package_dirs(robot))
    if meshes is None:
        if robot.visual_model is None:
            raise RobotLoadError(
                f"{robot.source.source}: no <collision> geometry and no visuals loaded (load the robot with visuals)"
            )
        why = "its URDF has no <collision> tag"
        geom = robot.visual_model.copy()
        for obj in geom.geometryObjects:
            _convex(obj)
        return RobotGeometry(geom, "visual", f"{robot.name}: collision geometry taken from the visuals ({why})")
    assert urdf is not None
    text = with_resolved_meshes(urdf, meshes)
    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr):
            geom = pin.buildGeomFromUrdfString(robot.model, text, pin.GeometryType.COLLISION)
    except (ValueError, RuntimeError) as exc:
        detail = re.sub(r"\s+", " ", stderr.getvalue()).strip()
        raise RobotLoadError(f"{urdf}: Pinocchio cannot build its collision geometry: {exc} {detail}".strip()) from None
    for obj in geom.geometryObjects:
        _convex(obj)
    return RobotGeometry(geom, "collision", None)


def obstacle_objects(obstacles: Sequence[Obstacle]) -> list[pin.GeometryObject]:
    """One world-fixed geometry object per obstacle, named ``obstacle_<i>`` (or the obstacle's name)."""
    out = []
    for i, ob in enumerate(obstacles):
        name = ob.name or f"obstacle_{i}"
        out.append(pin.GeometryObject(name, 0, 0, ob.placement(), ob.shape_object()))
    return out


def as_obstacle(value: dict[str, object] | Obstacle, index: int = 0) -> Obstacle:
    """An :class:`Obstacle` from a table ``{shape, size, xyz, rpy?}``."""
    if isinstance(value, Obstacle):
        return value
    rpy: npt.ArrayLike = value.get("rpy", (0.0, 0.0, 0.0))  # type: ignore[assignment]  # checked by Obstacle
    return Obstacle(
        str(value["shape"]),
        tuple(float(x) for x in value["size"]),  # type: ignore[attr-defined]  # a list, checked by the spec
        tuple(float(x) for x in value["xyz"]),  # type: ignore[arg-type, attr-defined]
        tuple(float(x) for x in np.asarray(rpy, dtype=float)),  # type: ignore[arg-type]
        str(value.get("name", f"obstacle_{index}")),
    )
