"""Compile the native kernel (kernel.cpp) at run time against the Pinocchio of the installed ``pin`` wheel.

``pip install`` builds the kernel through the package's build backend (CMakeLists.txt; the loader uses that
library first). This module is the run-time build for a tree used without an install (``PYTHONPATH``), an
editable install whose kernel sources changed since, or a ``pin`` other than the one the wheel was built
against: ``python -m mmpc.native.build``, one ``c++`` call, ~25 s. With the package's library loaded it
reports it and compiles nothing (``--force`` compiles anyway). The kernel links
``libpinocchio_default`` (the library behind ``pin``'s bindings) and its compiled ``rnea``/``aba``; Eigen's
headers come from ``cmeel-eigen``. The shared object is cached under a key of the source, the ``pin`` version
and its location, and the compiler, in ``mmpc/native/_build`` (or ``~/.cache/mmpc/native`` when the package is
read-only); a build that fails leaves nothing behind and mmpc runs its Python loop instead.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from importlib import metadata
from pathlib import Path

SOURCE = Path(__file__).with_name("kernel.cpp")
#: included by SOURCE
HEADERS = tuple(
    Path(__file__).with_name(f)
    for f in (
        "robot.hpp",
        "shared_pass.hpp",
        "base_step.hpp",
        "batch.hpp",
        "plant_step.hpp",
        "base_track.hpp",
        "base_batch.hpp",
        "cmpc_step.hpp",
        "cmpc_qp.hpp",
        "daqp_route.hpp",
    )
)

#: The compile definitions ``pinocchioConfig.cmake`` exports (INTERFACE_COMPILE_DEFINITIONS of pinocchio::
#: pinocchio_default): the Boost.MPL limits its 25-type joint variant needs, and the switch that turns the
#: algorithm templates into ``extern template`` declarations of the library's instantiations.
DEFINES = (
    "PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION",
    "BOOST_MPL_LIMIT_LIST_SIZE=30",
    "BOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
    "BOOST_FUSION_INVOKE_MAX_ARITY=12",
    "NDEBUG",
)

#: -ffp-contract=off: no fused multiply-add in shared_pass.hpp, as in the x86-64 wheel's library (built for the
#: baseline ISA, which has none). Where the library itself was built with contraction (aarch64), the kernel would
#: round differently: NativeRobot's check then finds its shared sweep not bit-equal to the library and mmpc runs
#: its Python loop. -O3: the header-compiled CRBA of a base's step (shared_pass.hpp crba_rnea) is ~10 % faster than at
#: -O2 (at -O2 it was slower than the library's compiled crba + rnea); the bits are the same (no contraction, no
#: reassociation at either level: every bit-for-bit test holds).
FLAGS = ("-O3", "-ffp-contract=off", "-std=c++17", "-fPIC", "-shared")


#: The Pinocchio versions shared_pass.hpp was verified on (restating 4.1's rnea/aba steps); CMakeLists.txt too.
VERIFIED = ((4, 1),)


class BuildError(RuntimeError):
    """The kernel could not be compiled (no compiler, headers or library; or the compiler failed)."""


def source_hash() -> str:
    """The hash of the kernel's sources, as CMakeLists.txt computes it into the library (``mmpc_source_hash``)."""
    joined = "".join(hashlib.sha256(p.read_bytes()).hexdigest() + "\n" for p in (SOURCE, *HEADERS))
    return hashlib.sha256(joined.encode()).hexdigest()[:16]


def verified(version: str) -> bool:
    """Whether shared_pass.hpp was verified on this Pinocchio version (``"4.1.0"``)."""
    return tuple(int(x) for x in version.split(".")[:2]) in VERIFIED


def prefix() -> Path:
    """The cmeel prefix of the installed ``pin`` wheel (headers in include/, libpinocchio_default in lib/)."""
    for root in (sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"], *sys.path):
        p = Path(root) / "cmeel.prefix"
        if (p / "include" / "pinocchio").is_dir():
            return p
    raise BuildError("the pin wheel's cmeel.prefix (Pinocchio headers and library) was not found on sys.path")


def compiler() -> str:
    cxx = os.environ.get("CXX") or shutil.which("c++") or shutil.which("g++")
    if not cxx:
        raise BuildError("no C++ compiler (set CXX or install g++)")
    return cxx


def _compiler_id(cxx: str) -> str:
    try:
        return subprocess.run([cxx, "--version"], capture_output=True, text=True, timeout=30).stdout.splitlines()[0]
    except (OSError, subprocess.SubprocessError, IndexError) as exc:
        raise BuildError(f"{cxx} --version failed: {exc}") from exc


def key(cxx: str | None = None) -> str:
    """What the shared object depends on: the sources and flags, the pin version and where it is (the object's rpath
    points into that environment), the compiler."""
    h = hashlib.sha256(SOURCE.read_bytes())
    for header in HEADERS:
        h.update(header.read_bytes())
    h.update(" ".join((*FLAGS, *DEFINES)).encode())
    for dist in ("pin", "cmeel-eigen", "cmeel-boost"):  # libpinocchio, and the headers compiled into the kernel
        try:
            h.update(f"{dist}={metadata.version(dist)}".encode())
        except metadata.PackageNotFoundError:
            h.update(f"{dist}=?".encode())
    h.update(str(prefix()).encode())
    h.update(_compiler_id(cxx or compiler()).encode())
    return h.hexdigest()[:16]


def candidates(k: str) -> list[Path]:
    """Where the shared object of key ``k`` may be, in the order it is looked for."""
    name = f"kernel-{k}.so"
    return [Path(__file__).with_name("_build") / name, Path.home() / ".cache" / "mmpc" / "native" / name]


def command(out: Path, cxx: str) -> list[str]:
    p = prefix()
    eigen = p / "include" / "eigen3"
    if not (eigen / "Eigen" / "Core").is_file():
        raise BuildError(f"Eigen headers not found in {eigen} (pip install cmeel-eigen)")
    lib = p / "lib"
    return [
        cxx,
        *FLAGS,
        *(f"-D{d}" for d in DEFINES),
        f"-I{eigen}",
        f"-I{p / 'include'}",
        str(SOURCE),
        "-o",
        str(out),
        f"-L{lib}",
        "-lpinocchio_default",
        f"-Wl,-rpath,{lib}",
        *(["-Wl,--no-undefined"] if sys.platform.startswith("linux") else []),  # a missing symbol fails here
    ]


def build(force: bool = False) -> Path:
    """Compile the kernel unless a build of the same key exists; return the shared object's path."""
    import pinocchio

    if not verified(pinocchio.__version__):
        raise BuildError(f"Pinocchio {pinocchio.__version__}: shared_pass.hpp is verified on 4.1.x only")
    cxx = compiler()
    k = key(cxx)
    if not force:
        for path in candidates(k):
            if path.is_file():
                return path
    last: Exception | None = None
    for path in candidates(k):
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=path.parent) as tmp:
                staged = Path(tmp) / path.name
                run = subprocess.run(command(staged, cxx), capture_output=True, text=True)
                if run.returncode != 0:
                    tail = "\n".join(run.stderr.strip().splitlines()[-15:])
                    raise BuildError(f"{cxx} failed (exit {run.returncode}):\n{tail}")
                os.replace(staged, path)  # atomic: a reader sees no half-written object
            if path == candidates(k)[0]:  # the package's own _build (not the per-user cache other venvs share):
                for old in path.parent.glob("kernel-*.so"):  # drop the builds of older sources
                    if old != path:
                        old.unlink(missing_ok=True)
            from mmpc.native import loader

            loader.load.cache_clear()  # this process may have looked for the kernel before it existed
            return path
        except OSError as exc:  # read-only package directory: try the next place
            last = exc
    raise BuildError(f"cannot write the kernel: {last}")


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if "--force" not in args:
        from mmpc import native

        path, _ = native.installed()
        if path is not None:
            print(f"mmpc native kernel: {path} (the package's build)")
            return 0
    try:
        path = build(force="--force" in args)
    except BuildError as exc:
        print(f"mmpc.native.build: {exc}", file=sys.stderr)
        return 1
    print(f"mmpc native kernel: {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
