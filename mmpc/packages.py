"""Where ``package://`` URIs point: the package search of Pinocchio and ROS.

A URDF names its meshes ``package://<pkg>/<path>``, ``file://<path>`` or by a path relative to the URDF.
``package://<pkg>`` is looked for, in order, in

1. the ``package_dirs`` given to :func:`mmpc.robot.load_robot` (or ``[robot] package_dirs`` of a spec): each
   folder is either a parent of packages (``<dir>/<pkg>``) or the package itself (named ``<pkg>`` or holding a
   ``package.xml`` whose ``<name>`` is ``<pkg>``);
2. ``ROS_PACKAGE_PATH`` (ROS 1): its folders, searched like rospack does (down to :data:`CRAWL_DEPTH` levels,
   not below a package) for a folder named ``<pkg>`` or a ``package.xml`` naming it;
3. ``AMENT_PREFIX_PATH`` (ROS 2): ``<prefix>/share/<pkg>``;
4. the URDF's ancestor folders: an ancestor named ``<pkg>`` or holding a ``package.xml`` naming it.

The first candidate where the file exists wins; when none has it, the error names every place searched.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator, Sequence
from pathlib import Path

from mmpc.errors import RobotLoadError

__all__ = ["CRAWL_DEPTH", "find_mesh", "package_roots", "resolve_mesh"]

#: How deep a ``ROS_PACKAGE_PATH`` folder is searched for packages.
CRAWL_DEPTH = 4

_NAME = re.compile(rb"<name>\s*([^<\s]+)\s*</name>")


def _manifest_name(folder: Path) -> str | None:
    """The ``<name>`` of ``folder/package.xml``, or None (no manifest, or unreadable)."""
    try:
        match = _NAME.search((folder / "package.xml").read_bytes())
    except OSError:
        return None
    return match.group(1).decode(errors="replace") if match else None


def _is_package(folder: Path, pkg: str) -> bool:
    return folder.is_dir() and (folder.name == pkg or _manifest_name(folder) == pkg)


def _crawl(top: Path, pkg: str, depth: int) -> Iterator[Path]:
    """Packages named ``pkg`` under ``top`` (rospack's crawl: a package's insides are not searched)."""
    if _is_package(top, pkg):
        yield top
        return
    if depth == 0 or (top / "package.xml").is_file() or not top.is_dir():
        return
    try:
        children = sorted(p for p in top.iterdir() if p.is_dir() and not p.name.startswith("."))
    except OSError:
        return
    for child in children:
        yield from _crawl(child, pkg, depth - 1)


def _env_dirs(name: str) -> list[Path]:
    return [Path(p) for p in os.environ.get(name, "").split(os.pathsep) if p]


def package_roots(pkg: str, urdf_path: Path, package_dirs: Sequence[Path] = ()) -> list[Path]:
    """The candidate folders of package ``pkg``, in search order (module docstring); may not exist."""
    roots: list[Path] = []
    for d in package_dirs:
        roots.append(d / pkg)
        if _is_package(d, pkg):
            roots.append(d)
    for d in _env_dirs("ROS_PACKAGE_PATH"):
        found = list(_crawl(d, pkg, CRAWL_DEPTH))
        roots.extend(found if found else [d / pkg])
    for prefix in _env_dirs("AMENT_PREFIX_PATH"):
        roots.append(prefix / "share" / pkg)
    roots.extend(a for a in Path(urdf_path).resolve().parents if _is_package(a, pkg))
    unique: list[Path] = []
    for r in roots:
        if r not in unique:
            unique.append(r)
    return unique


def find_mesh(filename: str, urdf_path: Path, package_dirs: Sequence[Path] = ()) -> tuple[Path | None, list[Path]]:
    """The file a URDF mesh ``filename`` names, or None, and the candidate paths looked at, in order."""
    candidates: list[Path] = []
    if filename.startswith("package://"):
        pkg, _, rel = filename[len("package://") :].partition("/")
        candidates = [root / rel for root in package_roots(pkg, urdf_path, package_dirs)]
    elif filename.startswith("file://"):
        candidates = [Path(filename[len("file://") :])]
    else:
        p = Path(filename)
        candidates = [p if p.is_absolute() else Path(urdf_path).parent / p]
    for c in candidates:
        if c.is_file():
            return c.resolve(), candidates
    return None, candidates


def resolve_mesh(filename: str, urdf_path: Path, package_dirs: Sequence[Path] = ()) -> Path:
    """The file a URDF mesh ``filename`` names (``package://``, ``file://`` or relative to the URDF).

    Raises:
        RobotLoadError: no candidate exists (the message names the URDF, the mesh and the places searched).
    """
    found, candidates = find_mesh(filename, urdf_path, package_dirs)
    if found is not None:
        return found
    looked = ", ".join(map(str, candidates)) or "no candidate"
    if filename.startswith("package://"):
        pkg = filename[len("package://") :].split("/", 1)[0]
        dirs = ", ".join(map(str, package_dirs)) or "none given"
        env = "; ".join(f"{n} = {os.environ.get(n) or '(unset)'}" for n in ("ROS_PACKAGE_PATH", "AMENT_PREFIX_PATH"))
        looked += (
            f"; package '{pkg}' searched in package_dirs ({dirs}); {env}; the ancestors of {Path(urdf_path).parent}"
            " (add the folder holding it to package_dirs)"
        )
    raise RobotLoadError(f"{urdf_path}: mesh '{filename}' not found (looked in {looked})")
