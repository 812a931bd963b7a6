"""The shipped specs and URDFs, found through :mod:`importlib.resources` (package data of ``mmpc.app``).

In the repository they are the top-level ``controllers/`` and ``urdf/`` folders (``mmpc/app/data/`` holds
links to them); in an installed wheel they are copies inside the package. Either way a spec's relative
``urdf = "../urdf/NAME.urdf"`` resolves, since both folders sit side by side.
"""

from __future__ import annotations

import re
import tomllib
from importlib import resources
from pathlib import Path

from mmpc.errors import SpecError

__all__ = ["find_spec", "shipped_spec", "shipped_specs", "shipped_urdf", "spec_summary", "specs_dir", "urdf_dir"]


#: A full stop that ends a sentence (not the one of "eq.", "sect.", "Fig.", "ref.", "e.g.", "i.e.").
_SENTENCE_END = re.compile(r"(?<!\beq)(?<!\bsect)(?<!\bFig)(?<!\bref)(?<!\be\.g)(?<!\bi\.e)\.\s+(?=[A-Z(])")


def _data(name: str) -> Path:
    root = resources.files("mmpc.app") / "data" / name
    # resolved: in the repository the links lead to controllers/ and urdf/, the paths users know and messages name
    return Path(str(root)).resolve()


def specs_dir() -> Path:
    """The folder of the shipped specs (``controllers/``)."""
    return _data("controllers")


def urdf_dir() -> Path:
    """The folder of the shipped URDFs (``urdf/``)."""
    return _data("urdf")


def shipped_specs() -> list[str]:
    """The names of the shipped specs (file stems), sorted."""
    return sorted(p.stem for p in specs_dir().glob("*.toml"))


def shipped_spec(name: str) -> Path:
    """The path of the shipped spec ``name`` (``thesis_2dof_mpc`` or ``thesis_2dof_mpc.toml``).

    Raises:
        SpecError: no shipped spec has that name (the message lists them).
    """
    stem = name[:-5] if name.endswith(".toml") else name
    path = specs_dir() / f"{stem}.toml"
    if not path.is_file():
        raise SpecError(f"{name}: no such spec file nor shipped spec (shipped: {', '.join(shipped_specs())})")
    return path


def shipped_urdf(name: str) -> Path:
    """The path of the shipped URDF ``name`` (``planar_2dof`` or ``planar_2dof.urdf``)."""
    stem = name[:-5] if name.endswith(".urdf") else name
    return urdf_dir() / f"{stem}.urdf"


def find_spec(name_or_path: str | Path) -> Path:
    """A spec file: the path itself when it exists, else the shipped spec of that name.

    A name with a folder in it (``controllers/x.toml``) that does not exist is looked up by its file name among
    the shipped specs only when it has no folder, so a mistyped path stays an error about that path.
    """
    path = Path(name_or_path)
    if path.is_file():
        return path
    if path.parent == Path(".") and not str(name_or_path).startswith("."):
        stem = path.name[:-5] if path.name.endswith(".toml") else path.name
        candidate = specs_dir() / f"{stem}.toml"
        if candidate.is_file():
            return candidate
    raise SpecError(f"{path}: no such spec file")


def spec_summary(path: Path, width: int = 96) -> str:
    """One line about a spec: the first sentence of its leading comment (cut to ``width``), else its robot,
    task kind and controller kind."""
    text = path.read_text()
    comment: list[str] = []
    for line in text.splitlines():
        stripped = line.strip()
        if not stripped.startswith("#"):
            break
        comment.append(stripped.lstrip("#").strip())
    words = " ".join(comment)
    if words:
        end = _SENTENCE_END.search(words)
        sentence = words if end is None else words[: end.start() + 1]
        return sentence if len(sentence) <= width else sentence[: width - 1].rstrip() + "…"
    data = tomllib.loads(text)
    robot = data.get("robot", {})
    task = data.get("task", {}).get("kind", "joint")
    return f"{robot.get('urdf') or robot.get('name')}: {task} task, {data.get('controller', {}).get('kind')}"
