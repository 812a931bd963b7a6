"""The public API's rules (docs/design.md, /DESIGN.md "Code"), checked statically over mmpc/:

(a) every package has an explicit ``__all__`` whose names resolve; (b) nothing outside ``mmpc/app/`` imports
the application (not even inside a function or an ``if TYPE_CHECKING:`` block); (c) no private name, nor a
private module, is imported from another module; (d) the top-level API.
"""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

import mmpc

PKG = Path(mmpc.__file__).resolve().parent
MODULES = sorted(PKG.rglob("*.py"))
PACKAGES = sorted(p.parent for p in PKG.rglob("__init__.py"))

#: (a) Packages that have no ``__all__`` yet, owned by other work in progress: their owners add one. A package
#: listed here that has an ``__all__`` fails the test, so the list only shrinks.
NO_ALL_YET: set[str] = set()

#: (c) Modules that still import a private name from another module (see the test's message for what each
#: imports), owned by other work in progress; emptied once that work is merged. A module listed here that no
#: longer offends fails the test, so the list only shrinks.
PRIVATE_IMPORTS_YET: set[str] = {}


def module_name(path: Path) -> str:
    parts = path.relative_to(PKG.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def absolute(path: Path, node: ast.ImportFrom) -> str:
    """The module an ``from ... import`` names, with relative imports resolved."""
    if not node.level:
        return node.module or ""
    package = module_name(path).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    base = package[: len(package) - node.level + 1]
    return ".".join([*base, *([node.module] if node.module else [])])


def imports(path: Path, source: str | None = None) -> list[tuple[int, str, list[str]]]:
    """Every import of a module (``source``: its text, else read), anywhere in it: (line, module, names)."""
    out: list[tuple[int, str, list[str]]] = []
    for node in ast.walk(ast.parse(path.read_text() if source is None else source, str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name, []) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            out.append((node.lineno, absolute(path, node), [alias.name for alias in node.names]))
    return out


def private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def declared_all(init: Path) -> list[str] | None:
    """The literal ``__all__`` of a package's ``__init__.py`` (None: there is none)."""
    for node in ast.parse(init.read_text()).body:
        targets = [node.target] if isinstance(node, ast.AnnAssign) else getattr(node, "targets", [])
        if any(isinstance(t, ast.Name) and t.id == "__all__" for t in targets) and node.value is not None:
            value = ast.literal_eval(node.value)
            assert isinstance(value, list | tuple), f"{init}: __all__ is not a list"
            return list(value)
    return None


def test_the_scan_sees_every_module() -> None:
    names = {module_name(p) for p in MODULES}
    assert {"mmpc", "mmpc.app.cli", "mmpc.viz.figures", "mmpc.validate", "mmpc.sim.closed_loop"} <= names
    assert absolute(PKG / "plan" / "ik.py", ast.parse("from .trajectory import x").body[0]) == "mmpc.plan.trajectory"
    assert absolute(PKG / "plan" / "__init__.py", ast.parse("from . import ik").body[0]) == "mmpc.plan"


@pytest.mark.parametrize("package", PACKAGES, ids=lambda p: module_name(p / "__init__.py"))
def test_every_package_has_an_explicit_all(package: Path) -> None:
    name = module_name(package / "__init__.py")
    names = declared_all(package / "__init__.py")
    if name in NO_ALL_YET:
        assert names is None, f"{name} has an __all__ now: remove it from NO_ALL_YET"
        return
    assert names is not None, f"{package / '__init__.py'}: no explicit __all__"
    assert len(names) == len(set(names)), f"{name}.__all__ repeats a name"
    module = importlib.import_module(name)
    missing = [n for n in names if not hasattr(module, n)]
    assert not missing, f"{name}.__all__ names what it does not define: {missing}"


def test_the_library_never_imports_the_application() -> None:
    offenders = [
        f"{path.relative_to(PKG.parent)}:{line}: imports {mod}{'' if not names else ' (' + ', '.join(names) + ')'}"
        for path in MODULES
        if not module_name(path).startswith("mmpc.app")
        for line, mod, names in imports(path)
        if mod == "mmpc.app" or mod.startswith("mmpc.app.") or (mod == "mmpc" and "app" in names)
    ]
    assert not offenders, "the library imports the application:\n" + "\n".join(offenders)


def private_imports(path: Path, source: str | None = None) -> list[str]:
    here = module_name(path)
    found = []
    for line, mod, names in imports(path, source):
        if not (mod == "mmpc" or mod.startswith("mmpc.")) or mod == here:
            continue
        bad = [n for n in names if private(n)]
        if any(private(part) for part in mod.split(".")) or bad:
            found.append(f"{path.relative_to(PKG.parent)}:{line}: from {mod} import {', '.join(bad or names)}")
    return found


def test_no_private_name_is_imported_across_modules() -> None:
    offenders = {module_name(p): private_imports(p) for p in MODULES}
    new = [msg for mod, msgs in offenders.items() if mod not in PRIVATE_IMPORTS_YET for msg in msgs]
    assert not new, "private names imported from another module:\n" + "\n".join(new)
    fixed = sorted(mod for mod in PRIVATE_IMPORTS_YET if not offenders.get(mod))
    assert not fixed, f"these no longer import private names: remove them from PRIVATE_IMPORTS_YET: {fixed}"


def test_private_imports_are_found() -> None:
    """The scan itself: a private name, a private module, a relative import, one inside a function."""
    source = (
        "from mmpc.a import _b, c\n"
        "from mmpc.plan._validate import x\n"
        "from mmpc import __version__\n"
        "from .probe import _own\n"  # its own module: fine
        "if TYPE_CHECKING:\n"
        "    from mmpc.errors import _Hidden\n"
        "def f():\n"
        "    from .trajectory import _R\n"
    )
    assert private_imports(PKG / "plan" / "probe.py", source) == [
        "mmpc/plan/probe.py:1: from mmpc.a import _b",
        "mmpc/plan/probe.py:2: from mmpc.plan._validate import x",
        "mmpc/plan/probe.py:6: from mmpc.errors import _Hidden",
        "mmpc/plan/probe.py:8: from mmpc.plan.trajectory import _R",
    ]
    assert not private("__version__") and private("_x") and private("__x")


def test_the_top_level_api() -> None:
    from mmpc import MmpcError, Robot, load_robot

    assert mmpc.__all__ == ["MmpcError", "Robot", "RobotSource", "__version__", "load_robot"]
    assert issubclass(MmpcError, Exception) and isinstance(Robot, type) and callable(load_robot)
    assert MmpcError is importlib.import_module("mmpc.errors").MmpcError
    assert Robot is importlib.import_module("mmpc.robot").Robot
    assert re.fullmatch(r"\d+\.\d+\.\d+", mmpc.__version__)
