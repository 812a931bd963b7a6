"""Validate a URDF file before Pinocchio sees it, so that a bad file gives the real reason.

Pinocchio's own error only says "does not contain a valid URDF model" (the reason goes to stderr), and
yourdfpy silently recovers malformed XML. This module parses strictly, checks the tree and the meshes, then
asks yourdfpy's ``validate()`` for anything left.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from mmpc.errors import RobotLoadError


def resolve_mesh(filename: str, urdf_path: Path, package_dirs: list[Path]) -> Path:
    """Resolve a URDF mesh ``filename`` (``package://``, ``file://`` or relative) to a path on disk.

    Raises:
        RobotLoadError: the mesh does not exist (the message names the URDF and the mesh).
    """
    candidates: list[Path] = []
    if filename.startswith("package://"):
        rel = filename[len("package://") :]
        for d in package_dirs:
            candidates.append(d / rel)
            candidates.append(d / rel.split("/", 1)[-1])
    elif filename.startswith("file://"):
        candidates.append(Path(filename[len("file://") :]))
    else:
        p = Path(filename)
        candidates.append(p if p.is_absolute() else urdf_path.parent / p)
    for c in candidates:
        if c.is_file():
            return c
    raise RobotLoadError(f"{urdf_path}: mesh '{filename}' not found (looked in {', '.join(map(str, candidates))})")


def check_urdf(path: Path, package_dirs: list[Path]) -> None:
    """Raise :class:`RobotLoadError` with the reason if ``path`` is not a loadable URDF.

    Checks, in order: the file exists; it is well-formed XML; its root is ``<robot>``; links and joints have
    names; every joint's parent and child name an existing link; the tree has one root; every mesh file
    exists; yourdfpy's validation passes.
    """
    if not path.is_file():
        raise RobotLoadError(f"{path}: no such file")
    try:
        root = ET.parse(path).getroot()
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
    for joint in root.findall("joint"):
        jname = joint.get("name")
        if jname is None:
            raise RobotLoadError(f"{path}: a <joint> has no name attribute")
        for role in ("parent", "child"):
            el = joint.find(role)
            ref = None if el is None else el.get("link")
            if ref is None:
                raise RobotLoadError(f"{path}: joint '{jname}' has no <{role} link=...>")
            if ref not in link_set:
                raise RobotLoadError(f"{path}: joint '{jname}' names {role} link '{ref}', which does not exist")
            if role == "child":
                children.add(ref)
    roots = link_set - children
    if len(roots) != 1:
        raise RobotLoadError(f"{path}: the links do not form one tree (roots: {sorted(roots)})")
    for mesh in root.iter("mesh"):
        fn = mesh.get("filename")
        if fn is None:
            raise RobotLoadError(f"{path}: a <mesh> has no filename attribute")
        resolve_mesh(fn, path, package_dirs)

    import yourdfpy  # imported here: it pulls trimesh, which is slow to import

    try:
        urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False)
    except Exception as exc:  # yourdfpy raises many kinds; turn them into one typed error
        raise RobotLoadError(f"{path}: yourdfpy cannot read it: {exc}") from None
    if not urdf.validate():
        reasons = "; ".join(str(e) for e in urdf.errors)
        raise RobotLoadError(f"{path}: invalid URDF: {reasons}")
