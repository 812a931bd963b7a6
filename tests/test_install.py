"""A non-editable install of mmpc works from any folder: the wheel carries the shipped specs, the URDFs, the
native kernel built by the build backend (CMakeLists.txt) and its sources.

The module builds the wheel once from a copy of the work tree (``pip wheel --no-deps``; with
``--no-build-isolation`` when the environment has scikit-build-core and CMake, as the dev extra installs them:
offline, against the environment's pin; otherwise in an isolated build environment from PyPI), installs it
with ``pip install --no-deps --target SITE`` and runs ``python -m mmpc.app.cli`` with ``PYTHONPATH=SITE`` from
an empty folder, with ``HOME`` in a temporary folder (the kernel's per-user cache). Every run checks that the
``mmpc`` it imported is the installed one, not the repository. ~90 s, most of it the kernel's compilation and
``reproduce chapter2``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import NamedTuple

import pytest

from mmpc.native import build as build_module

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.install

#: What a build of the work tree does not need (and must not pick up: a stale build/ holds deleted modules).
SKIP = shutil.ignore_patterns(
    ".git", ".venv", "build", "dist", "*.egg-info", "out", "_build", "__pycache__", ".*_cache", ".hypothesis"
)


class Installed(NamedTuple):
    site: Path  # the --target folder, put on PYTHONPATH
    cwd: Path  # an empty folder the commands run in
    env: dict[str, str]


def _offline_backend() -> bool:
    """scikit-build-core and a CMake in this environment: the wheel builds without build isolation."""
    try:
        metadata.version("scikit-build-core")
    except metadata.PackageNotFoundError:
        return False
    return shutil.which("cmake", path=str(Path(sys.executable).parent)) is not None or shutil.which("cmake") is not None


def _check(cmd: list[str], cwd: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    run = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, env=env)
    assert run.returncode == 0, f"{' '.join(cmd)} exited {run.returncode}:\n{run.stdout}\n{run.stderr}"
    return run


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Installed:
    tmp = tmp_path_factory.mktemp("install")
    src, wheels, site, home, cwd = (tmp / d for d in ("src", "wheels", "site", "home", "cwd"))
    shutil.copytree(ROOT, src, symlinks=True, ignore=SKIP)  # the data links stay links, as in a clone
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--no-input", "-q"]
    isolation = ["--no-build-isolation"] if _offline_backend() else []
    _check([*pip, "wheel", "--no-deps", *isolation, "-w", str(wheels), str(src)], cwd=tmp)
    (wheel,) = wheels.glob("mmpc-*.whl")
    _check([*pip, "install", "--no-deps", "--no-compile", "--target", str(site), str(wheel)], cwd=tmp)
    home.mkdir()
    cwd.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "MMPC_NATIVE", "CXX")}
    env |= {"PYTHONPATH": str(site), "HOME": str(home), "PYTHONDONTWRITEBYTECODE": "1"}
    return Installed(site, cwd, env)


#: Run first in every subprocess of the installed package: drop the editable install's import hooks (the venv's
#: ``pip install -e .`` maps ``import mmpc`` to the repository ahead of PYTHONPATH), so the wheel in SITE is what
#: runs — as on a machine where only the wheel is installed.
_NO_EDITABLE = (
    "import sys; sys.meta_path[:] = [f for f in sys.meta_path "
    "if 'editable' not in (getattr(f, '__module__', None) or type(f).__module__).lower()]; "
)


def installed_python(*args: str) -> list[str]:
    """``python`` with the editable hooks dropped, then ``-m MODULE ARGS`` or ``-c CODE`` as ``args`` say."""
    if args[0] == "-m":
        return [
            sys.executable,
            "-c",
            _NO_EDITABLE + f"import runpy; sys.argv = {[args[1], *args[2:]]!r}; "
            f"runpy.run_module({args[1]!r}, run_name='__main__', alter_sys=True)",
        ]
    assert args[0] == "-c"
    return [sys.executable, "-c", _NO_EDITABLE + args[1]]


def mmpc(inst: Installed, *args: str) -> str:
    """``python -m mmpc.app.cli ARGS`` of the installed package, from the empty folder; its stdout."""
    return _check(installed_python("-m", "mmpc.app.cli", *args), cwd=inst.cwd, env=inst.env).stdout


def python(inst: Installed, code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(installed_python("-c", code), capture_output=True, text=True, cwd=inst.cwd, env=inst.env)


def test_the_installed_package_is_what_runs(installed: Installed) -> None:
    run = python(installed, "import mmpc, mmpc.app.resources as r; print(mmpc.__file__); print(r.specs_dir())")
    assert run.returncode == 0, run.stderr
    module, specs = (Path(line) for line in run.stdout.split())
    assert module.is_relative_to(installed.site), module
    assert specs.is_relative_to(installed.site) and not specs.is_symlink(), specs  # copies, not links
    assert (installed.site / "mmpc" / "py.typed").is_file()
    assert not list(installed.cwd.iterdir())


def test_specs_lists_every_shipped_spec(installed: Installed) -> None:
    listed = [line.split()[0] for line in mmpc(installed, "specs").splitlines()]
    assert listed == sorted(p.stem for p in (ROOT / "controllers").glob("*.toml"))
    urdfs = sorted(p.name for p in (installed.site / "mmpc" / "app" / "data" / "urdf").glob("*.urdf"))
    assert urdfs == sorted(p.name for p in (ROOT / "urdf").glob("*.urdf"))


def test_run_by_name_prints_the_repositorys_metrics(installed: Installed) -> None:
    """Both runs in the Python loop (MMPC_NATIVE=0): whether a kernel is built in either place then does not
    matter (the native loop of this spec differs from the Python one in the last digits: docs/design.md)."""
    python_loop = installed._replace(env=installed.env | {"MMPC_NATIVE": "0"})
    got = json.loads(mmpc(python_loop, "run", "thesis_2dof_mpc", "--json"))
    repo_env = python_loop.env | {"PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "mmpc.app.cli", "run", str(ROOT / "controllers" / "thesis_2dof_mpc.toml"), "--json"]
    want = json.loads(_check(cmd, cwd=installed.cwd, env=repo_env).stdout)
    source = Path(got["robot"].pop("source"))
    assert source.is_relative_to(installed.site) and source.name == "planar_2dof.urdf", source
    want["robot"].pop("source")
    assert got == want


def test_reproduce_chapter2(installed: Installed) -> None:
    out = json.loads(mmpc(installed, "reproduce", "chapter2", "--json"))
    first = out["tables"][0]
    assert first["title"].startswith("Table 2.2")
    h = first["columns"]["omega0 = 1 rad/s"]["h"]  # h = √2/ω0 (eq. 2.38), the thesis prints 1.41
    assert h["thesis"] == 1.41 and h["mmpc"] == pytest.approx(2**0.5, rel=1e-12)


def test_the_wheel_carries_the_kernel_and_loads_it_without_a_compiler(installed: Installed) -> None:
    """The build backend compiled the kernel into the wheel: with no C++ compiler on PATH the installed package
    loads it (nothing is compiled at run time), and ``python -m mmpc.native.build`` reports it."""
    kernel = installed.site / "mmpc" / "native" / "libmmpc_kernel.so"
    assert kernel.is_file()
    bare = installed._replace(env=installed.env | {"PATH": str(installed.cwd / "no-bin")})
    code = "import shutil; from mmpc import native; print([shutil.which(c) for c in ('c++', 'g++', 'cc')]); "
    run = python(bare, code + "print(native.status())")
    assert run.returncode == 0, run.stderr
    assert run.stdout.splitlines() == ["[None, None, None]", f"loaded from {kernel} (the package's build)"]
    build = subprocess.run(
        installed_python("-m", "mmpc.native.build"), capture_output=True, text=True, cwd=bare.cwd, env=bare.env
    )
    assert build.returncode == 0 and build.stdout.strip() == f"mmpc native kernel: {kernel} (the package's build)"


def test_native_kernel_builds_from_the_installed_sources(installed: Installed) -> None:
    """The run-time build still works from the installed sources (``--force``: the package's build is there).
    The package's own ``_build`` cannot be made (a file in its way, as in a read-only site-packages): the
    kernel goes to the per-user cache. Without a compiler the build fails in one line."""
    (installed.site / "mmpc" / "native" / "_build").write_text("in the way")
    build = subprocess.run(
        installed_python("-m", "mmpc.native.build", "--force"),
        capture_output=True,
        text=True,
        cwd=installed.cwd,
        env=installed.env,
    )
    try:
        build_module.compiler()
    except build_module.BuildError:  # no compiler here
        assert build.returncode == 1 and build.stderr.startswith("mmpc.native.build: "), build.stderr
        return
    assert build.returncode == 0, build.stderr
    cache = Path(installed.env["HOME"]) / ".cache" / "mmpc" / "native"
    (kernel,) = cache.glob("kernel-*.so")
    assert build.stdout.strip() == f"mmpc native kernel: {kernel}"
