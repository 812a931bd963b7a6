"""Pinocchio visual geometry → meshcat scene objects, with every file the scene needs embedded.

Each :class:`pin.GeometryObject` becomes one ``set_object`` command whose object carries an intrinsic matrix
(``meshScale``, and the quarter turn that takes meshcat's y-axis cylinders to URDF/coal z-axis cylinders),
so that the animated node above it only needs a rigid transform: three.js animation tracks have no scale.

Mesh files are read here, not by the browser: STL as binary, OBJ as text, COLLADA as text with its texture
images inlined as ``data:`` URLs, so the exported page loads nothing. A missing file, a missing texture or a
URDF visual that Pinocchio dropped is a :class:`RobotLoadError` naming it.
"""

from __future__ import annotations

import base64
import mimetypes
import re
import urllib.parse
import uuid
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import coal
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import umsgpack

from mmpc.errors import RobotLoadError

#: Intrinsic rotation of a cylinder: three.js builds it along y, coal/URDF along z (column-major below).
_CYLINDER_Y_TO_Z = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
_STL_EXT = 0x12  # msgpack-lite extension code of a Uint8Array, as meshcat's StlMeshGeometry uses
_FLOAT32_EXT = 0x17  # ... and of a Float32Array
_MESH_FORMATS = {".stl": "stl", ".obj": "obj", ".dae": "dae"}


@dataclass(frozen=True)
class SceneGeometry:
    """One visual geometry, ready to send: its node name, parent joint and local placement."""

    name: str
    parent_joint: int
    placement: np.ndarray  # (4, 4) pose of the geometry in its parent joint's frame
    object_data: dict[str, Any]  # the ``object`` field of a meshcat set_object command


class SetObjectData:
    """A ``set_object`` command from already-lowered object data (meshcat's own classes cannot express
    ``_meshfile_object`` with resources, nor a column-major intrinsic matrix)."""

    def __init__(self, object_data: dict[str, Any], path: Any) -> None:
        self.object_data = object_data
        self.path = path

    def lower(self) -> dict[str, Any]:
        return {"type": "set_object", "object": self.object_data, "path": self.path.lower()}


class SetAnimationData:
    """A ``set_animation`` command from lowered clips, looping forever (meshcat's ``Animation`` stores
    one key dict per frame in float64; these clips carry flat Float32Array ``times``/``values``)."""

    def __init__(self, animations: list[dict[str, Any]], *, play: bool = True) -> None:
        self.animations = animations
        self.play = play

    def lower(self) -> dict[str, Any]:
        return {
            "type": "set_animation",
            "animations": self.animations,
            "options": {"play": self.play, "repetitions": float("inf"), "clampWhenFinished": False},
            "path": "",
        }


def float32_array(x: np.ndarray) -> umsgpack.Ext:
    """A flat Float32Array for the viewer (msgpack-lite decodes extension 0x17 to one)."""
    return umsgpack.Ext(_FLOAT32_EXT, np.ascontiguousarray(x, dtype="<f4").tobytes())


def hex_color(rgba: np.ndarray) -> int:
    r, g, b = (round(255 * float(np.clip(c, 0.0, 1.0))) for c in rgba[:3])
    return (r << 16) | (g << 8) | b


def phong_material(rgba: np.ndarray) -> mg.MeshPhongMaterial:
    opacity = float(np.clip(rgba[3], 0.0, 1.0))
    return mg.MeshPhongMaterial(color=hex_color(rgba), opacity=opacity, transparent=opacity < 1.0)


def lowered_object(
    geometry: mg.Geometry, material: mg.Material, matrix: np.ndarray, kind: str = "Mesh"
) -> dict[str, Any]:
    """Object data of a meshcat ``Mesh``/``Line``/... with ``matrix`` (4x4) as its intrinsic transform."""
    cls = {"Mesh": mg.Mesh, "Line": mg.Line, "LineSegments": mg.LineSegments}[kind]
    data = cls(geometry, material).lower()
    data["object"]["matrix"] = column_major(matrix)
    return data


def column_major(matrix: np.ndarray) -> list[float]:
    """three.js ``Matrix4.fromArray`` reads column-major (meshcat's ``Object.lower`` flattens row-major)."""
    return [float(x) for x in np.asarray(matrix, dtype=float).flatten(order="F")]


class _MeshFileGeometry(mg.Geometry):
    """A mesh file parsed by the viewer's own loaders (``_meshfile_geometry``)."""

    def __init__(self, mesh_format: str, contents: Any) -> None:
        super().__init__()
        self.mesh_format = mesh_format
        self.contents = contents

    def lower(self, object_data: Any) -> dict[str, Any]:
        return {"type": "_meshfile_geometry", "uuid": self.uuid, "format": self.mesh_format, "data": self.contents}


def _read_mesh(path: Path, owner: str) -> Any:
    if not path.is_file():
        raise RobotLoadError(f"{owner}: mesh file '{path}' does not exist")
    if path.suffix.lower() == ".stl":
        return umsgpack.Ext(_STL_EXT, path.read_bytes())
    try:
        return path.read_text(encoding="utf-8", errors="strict")
    except UnicodeDecodeError:
        return path.read_text(encoding="latin-1")


_IMAGES_BLOCK = re.compile(r"<library_images\b[^>]*>(.*?)</library_images>", re.S)
_INIT_FROM = re.compile(r"<init_from>\s*(?:<ref>)?\s*([^<]*?)\s*(?:</ref>)?\s*</init_from>", re.S)


def dae_textures(dae_path: Path, text: str) -> dict[str, str]:
    """The texture images a COLLADA file references, as {reference as written: data URL}.

    The viewer's loader asks for each image by the exact string of its ``<init_from>``; the page maps that
    string to the embedded image, so nothing is fetched.

    Raises:
        RobotLoadError: a referenced image does not exist.
    """
    resources: dict[str, str] = {}
    for block in _IMAGES_BLOCK.findall(text):
        for ref in _INIT_FROM.findall(block):
            if not ref or ref in resources:
                continue
            rel = urllib.parse.unquote(ref[len("file://") :] if ref.startswith("file://") else ref)
            img = Path(rel) if Path(rel).is_absolute() else dae_path.parent / rel
            if not img.is_file():
                raise RobotLoadError(f"{dae_path}: texture '{ref}' not found (looked at {img})")
            mime = mimetypes.guess_type(img.name)[0] or "application/octet-stream"
            resources[ref] = f"data:{mime};base64,{base64.b64encode(img.read_bytes()).decode('ascii')}"
    return resources


def _mesh_object(geom: pin.GeometryObject, intrinsic: np.ndarray, owner: str) -> dict[str, Any]:
    path = Path(geom.meshPath)
    fmt = _MESH_FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise RobotLoadError(f"{owner}: visual '{geom.name}': mesh '{path}' is not STL, OBJ nor COLLADA")
    contents = _read_mesh(path, owner)
    if fmt == "dae":
        resources = dae_textures(path, contents)
        if resources or not geom.overrideMaterial:
            # The file's own materials (and textures); the viewer loads them with a URL map.
            return {
                "metadata": {"version": 4.5, "type": "Object"},
                "geometries": [],
                "materials": [],
                "object": {
                    "uuid": str(uuid.uuid4()),
                    "type": "_meshfile_object",
                    "format": "dae",
                    "data": contents,
                    "resources": resources,
                    "matrix": column_major(intrinsic),
                },
            }
    return lowered_object(_MeshFileGeometry(fmt, contents), phong_material(geom.meshColor), intrinsic)


def _primitive(shape: coal.ShapeBase) -> tuple[mg.Geometry, np.ndarray] | None:
    eye = np.eye(4)
    if isinstance(shape, coal.Box):
        return mg.Box([float(x) for x in 2.0 * shape.halfSide]), eye
    if isinstance(shape, coal.Sphere):
        return mg.Sphere(float(shape.radius)), eye
    if isinstance(shape, coal.Cylinder):
        return mg.Cylinder(2.0 * float(shape.halfLength), float(shape.radius)), _CYLINDER_Y_TO_Z
    if isinstance(shape, coal.Cone):
        return mg.Cylinder(2.0 * float(shape.halfLength), radiusTop=0.0, radiusBottom=float(shape.radius)), (
            _CYLINDER_Y_TO_Z
        )
    if isinstance(shape, coal.Ellipsoid):
        return mg.Sphere(1.0), np.diag([*(float(r) for r in shape.radii), 1.0])
    return None


def geometry_object_data(geom: pin.GeometryObject, owner: str) -> dict[str, Any]:
    """The meshcat object of one visual geometry (primitive or mesh file), colour from ``meshColor``.

    Raises:
        RobotLoadError: a mesh or texture file is missing, or the geometry type cannot be drawn.
    """
    scale = np.diag([*(float(s) for s in geom.meshScale), 1.0])
    if geom.meshPath and Path(geom.meshPath).suffix:
        return _mesh_object(geom, scale, owner)
    prim = _primitive(geom.geometry) if isinstance(geom.geometry, coal.ShapeBase) else None
    if prim is None:
        raise RobotLoadError(
            f"{owner}: visual '{geom.name}' has a geometry meshcat cannot draw ({type(geom.geometry).__name__})"
        )
    shape, local = prim
    return lowered_object(shape, phong_material(geom.meshColor), scale @ local)


def urdf_visual_counts(urdf_path: Path) -> dict[str, list[str]]:
    """For each link of the URDF, a description of each of its ``<visual>`` elements."""
    try:
        root = ET.parse(urdf_path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise RobotLoadError(f"{urdf_path}: cannot read the URDF to check its visuals: {exc}") from None
    counts: dict[str, list[str]] = {}
    for link in root.findall("link"):
        descriptions = []
        for visual in link.findall("visual"):
            mesh = visual.find("geometry/mesh")
            descriptions.append(f"mesh '{mesh.get('filename')}'" if mesh is not None else "a primitive")
        counts[link.get("name", "")] = descriptions
    return counts


def check_visuals_complete(model: pin.Model, visual_model: pin.GeometryModel, urdf_path: Path) -> None:
    """Raise if a ``<visual>`` of the URDF has no geometry in ``visual_model`` (Pinocchio may drop one with
    a mere warning when it cannot load it)."""
    loaded: dict[str, int] = {}
    for geom in visual_model.geometryObjects:
        link = model.frames[geom.parentFrame].name if geom.parentFrame < len(model.frames) else ""
        loaded[link] = loaded.get(link, 0) + 1
    for link, visuals in urdf_visual_counts(urdf_path).items():
        if loaded.get(link, 0) < len(visuals):
            raise RobotLoadError(
                f"{urdf_path}: link '{link}' has {len(visuals)} visual(s) ({', '.join(visuals)}) but only "
                f"{loaded.get(link, 0)} reached the visual model (a mesh that could not be loaded was dropped)"
            )


def scene_geometries(
    model: pin.Model, visual_model: pin.GeometryModel | None, urdf_path: str | None
) -> list[SceneGeometry]:
    """Every visual geometry of the robot as meshcat object data, with its parent joint and placement.

    Raises:
        RobotLoadError: no visual model, a dropped visual, a missing mesh/texture, an undrawable geometry.
    """
    owner = urdf_path or model.name
    if visual_model is None:
        raise RobotLoadError(f"{owner}: the robot was loaded without visuals (load_robot(..., load_visuals=True))")
    if urdf_path is not None and Path(urdf_path).is_file():
        check_visuals_complete(model, visual_model, Path(urdf_path))
    out = []
    for geom in visual_model.geometryObjects:
        out.append(
            SceneGeometry(
                name=node_name(geom.name),
                parent_joint=int(geom.parentJoint),
                placement=np.array(geom.placement.homogeneous),
                object_data=geometry_object_data(geom, owner),
            )
        )
    return out


def node_name(name: str) -> str:
    """A meshcat path component (``/`` separates components)."""
    return name.replace("/", "_") or "_"
