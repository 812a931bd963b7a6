"""Validate a URDF file before Pinocchio sees it, so that a bad file gives the real reason.

Pinocchio's own error only says "does not contain a valid URDF model" (the reason goes to stderr), and
yourdfpy silently recovers malformed XML. This module parses strictly, checks the tree, the physics (masses,
inertias, origins, axes, limits) and, when visuals are loaded, the meshes, then asks yourdfpy's
``validate()`` for anything left.

Extension tags Pinocchio ignores are accepted: ``<gazebo>``, ``<sensor>``, ``<transmission>`` and tags with a
namespace prefix the file never declares (``<sensor:camera>`` of ROS 1 descriptions such as Fetch's), whose
prefixes are declared before the strict parse.
"""

from __future__ import annotations

import io
import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mmpc.errors import RobotLoadError
from mmpc.packages import resolve_mesh

__all__ = ["UrdfReport", "check_urdf", "with_resolved_meshes"]

#: Joint types whose ``<axis>`` matters.
_AXIS_JOINTS = ("revolute", "continuous", "prismatic")
_PREFIX_USE = re.compile(rb"</?([A-Za-z_][\w.-]*):[A-Za-z_]|\s([A-Za-z_][\w.-]*):[A-Za-z_][\w.-]*\s*=")
_DECLARED = re.compile(rb"xmlns:([A-Za-z_][\w.-]*)\s*=")
_MESH_FILENAME = re.compile(r"""(<mesh\b[^>]*?\bfilename\s*=\s*)(["'])(.*?)\2""", re.S)


@dataclass(frozen=True)
class UrdfReport:
    """What :func:`check_urdf` learnt about a valid URDF."""

    root_link: str
    joint_types: dict[str, str]  # joint name → URDF type
    #: One line per link whose principal moments break the triangle inequality (I1 + I2 >= I3): loadable (the
    #: thesis's idealized point masses and rods), but not a physical rigid body; or whose inertia is not
    #: positive semi-definite (loadable when the body it is fixed to is).
    inertia_warnings: tuple[str, ...] = ()
    #: The visual meshes as written in the URDF → the file each resolved to (when meshes were checked).
    meshes: dict[str, Path] = field(default_factory=dict)


def _declare_prefixes(data: bytes) -> bytes:
    """``data`` with every namespace prefix it uses but never declares declared on ``<robot>``."""
    used = {a or b for a, b in _PREFIX_USE.findall(data)} - {b"xml", b"xmlns"} - set(_DECLARED.findall(data))
    start = re.search(rb"<robot\b", data)
    if not used or start is None:
        return data
    decl = b"".join(b' xmlns:%s="urn:mmpc:undeclared:%s"' % (p, p) for p in sorted(used))
    return data[: start.end()] + decl + data[start.end() :]


def _numbers(path: Path, owner: str, el: ET.Element, attr: str, n: int, default: str | None = None) -> list[float]:
    text = el.get(attr, default)
    if text is None:
        raise RobotLoadError(f"{path}: {owner}: <{el.tag}> has no {attr} attribute")
    try:
        values = [float(x) for x in text.split()]
    except ValueError:
        values = []
    if len(values) != n:
        raise RobotLoadError(f'{path}: {owner}: <{el.tag} {attr}="{text}"> is not {n} number(s)')
    return values


def _finite(path: Path, owner: str, el: ET.Element, attr: str, n: int, default: str | None = None) -> list[float]:
    values = _numbers(path, owner, el, attr, n, default)
    if not all(math.isfinite(v) for v in values):
        raise RobotLoadError(f'{path}: {owner}: <{el.tag} {attr}="{el.get(attr)}"> is not finite')
    return values


def _check_origins(path: Path, owner: str, el: ET.Element) -> None:
    for origin in el.iter("origin"):
        _finite(path, owner, origin, "xyz", 3, "0 0 0")
        _finite(path, owner, origin, "rpy", 3, "0 0 0")


def _check_inertial(path: Path, name: str, link: ET.Element) -> str | None:
    """Raise on a non-physical mass or inertia of link ``name``; the warning about its inertia, if any."""
    inertial = link.find("inertial")
    if inertial is None:
        return None
    owner = f"link '{name}'"
    mass_el = inertial.find("mass")
    if mass_el is not None:
        (mass,) = _finite(path, owner, mass_el, "value", 1)
        if mass < 0:
            raise RobotLoadError(f"{path}: {owner}: mass {mass:g} is negative")
    inertia_el = inertial.find("inertia")
    if inertia_el is None:
        return None
    terms = {a: _finite(path, owner, inertia_el, a, 1, "0")[0] for a in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    inertia = np.array(
        [
            [terms["ixx"], terms["ixy"], terms["ixz"]],
            [terms["ixy"], terms["iyy"], terms["iyz"]],
            [terms["ixz"], terms["iyz"], terms["izz"]],
        ]
    )
    moments = np.linalg.eigvalsh(inertia)  # ascending
    scale = float(np.abs(moments).max())
    m = ", ".join(f"{v:.6g}" for v in moments)
    if moments[0] < -(1e-9 * scale + 1e-12):
        # an error only if the rigid body it belongs to is indefinite too (robot_build.check_bodies): real
        # descriptions have such links fixed to a heavier one (TIAGo's antennas)
        return f"{path.name}: link '{name}': inertia is not positive semi-definite (principal moments {m})"
    if moments[0] + moments[1] < moments[2] * (1.0 - 1e-9):
        return f"{path.name}: link '{name}': principal moments ({m}) break the triangle inequality I1 + I2 >= I3"
    return None


def _check_joint(path: Path, name: str, joint: ET.Element) -> None:
    owner = f"joint '{name}'"
    _check_origins(path, owner, joint)
    axis = joint.find("axis")
    if joint.get("type") in _AXIS_JOINTS and axis is not None:
        xyz = _finite(path, owner, axis, "xyz", 3, "1 0 0")
        if not any(xyz):
            raise RobotLoadError(f"{path}: {owner}: axis [{axis.get('xyz')}] is zero")
    limit = joint.find("limit")
    if limit is None:
        return
    for attr in ("lower", "upper", "effort", "velocity"):
        if limit.get(attr) is None:
            continue
        (value,) = _numbers(path, owner, limit, attr, 1)
        if math.isnan(value):
            raise RobotLoadError(f"{path}: {owner}: limit {attr} is NaN")
        if attr in ("effort", "velocity") and value < 0:
            raise RobotLoadError(f"{path}: {owner}: limit {attr} = {value:g} is negative")


def check_urdf(path: Path, package_dirs: Sequence[Path] = (), *, meshes: bool = True) -> UrdfReport:
    """Raise :class:`RobotLoadError` with the reason if ``path`` is not a loadable URDF; else what was learnt.

    Checks, in order: the file exists; it is well-formed XML; its root is ``<robot>``; links and joints have
    names; every joint's parent and child name an existing link; the tree has one root; masses are finite and
    >= 0, inertias finite (semi-definiteness is checked on the bodies: robot_build.check_bodies); origins,
    axes and limits finite (a zero axis, a NaN limit are errors); with ``meshes``, every visual mesh exists
    (:mod:`mmpc.packages`); yourdfpy's validation passes.
    """
    if not path.is_file():
        raise RobotLoadError(f"{path}: no such file")
    data = _declare_prefixes(path.read_bytes())
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise RobotLoadError(f"{path}: malformed XML: {exc}") from None
    if root.tag != "robot":
        raise RobotLoadError(f"{path}: not a URDF file (root element is <{root.tag}>, expected <robot>)")
    links = [link.get("name") for link in root.findall("link")]
    if not links:
        raise RobotLoadError(f"{path}: URDF has no <link>")
    if None in links:
        raise RobotLoadError(f"{path}: a <link> has no name attribute")
    link_set = {name for name in links if name is not None}
    children: set[str] = set()
    joint_types: dict[str, str] = {}
    for joint in root.findall("joint"):
        jname = joint.get("name")
        if jname is None:
            raise RobotLoadError(f"{path}: a <joint> has no name attribute")
        joint_types[jname] = joint.get("type", "")
        for role in ("parent", "child"):
            el = joint.find(role)
            ref = None if el is None else el.get("link")
            if ref is None:
                raise RobotLoadError(f"{path}: joint '{jname}' has no <{role} link=...>")
            if ref not in link_set:
                raise RobotLoadError(f"{path}: joint '{jname}' names {role} link '{ref}', which does not exist")
            if role == "child":
                children.add(ref)
        _check_joint(path, jname, joint)
    roots = link_set - children
    if len(roots) != 1:
        raise RobotLoadError(f"{path}: the links do not form one tree (roots: {sorted(roots)})")
    warnings = []
    for link in root.findall("link"):
        name = str(link.get("name"))
        _check_origins(path, f"link '{name}'", link)
        warning = _check_inertial(path, name, link)
        if warning is not None:
            warnings.append(warning)
    resolved: dict[str, Path] = {}
    if meshes:
        dirs = [Path(d) for d in package_dirs]
        for visual in root.iter("visual"):
            for mesh in visual.iter("mesh"):
                fn = mesh.get("filename")
                if fn is None:
                    raise RobotLoadError(f"{path}: a <mesh> has no filename attribute")
                if fn not in resolved:
                    resolved[fn] = resolve_mesh(fn, path, dirs)

    import yourdfpy  # imported here: it pulls trimesh, which is slow to import

    try:
        urdf = yourdfpy.URDF.load(io.BytesIO(data), build_scene_graph=False, load_meshes=False)
    except Exception as exc:  # yourdfpy raises many kinds; turn them into one typed error
        raise RobotLoadError(f"{path}: yourdfpy cannot read it: {exc}") from None
    if not urdf.validate():
        reasons = "; ".join(str(e) for e in urdf.errors)
        raise RobotLoadError(f"{path}: invalid URDF: {reasons}")
    return UrdfReport(roots.pop(), joint_types, tuple(warnings), resolved)


def with_resolved_meshes(path: Path, meshes: dict[str, Path]) -> str:
    """The URDF text of ``path`` with each mesh filename in ``meshes`` replaced by the file it resolved to
    (so that Pinocchio's geometry loader needs no package search of its own)."""
    text = path.read_bytes().decode("utf-8", errors="replace")

    def swap(m: re.Match[str]) -> str:
        found = meshes.get(m.group(3))
        if found is None:
            return m.group(0)
        quoted = str(found).replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;")
        return f'{m.group(1)}"{quoted}"'

    return _MESH_FILENAME.sub(swap, text)
