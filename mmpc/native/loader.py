"""Finding and loading the kernel: the package's build (``pip install``) first, else the run-time build of
:mod:`mmpc.native.build`, each used only when its layout matches (:func:`layout_mismatch`); one log line, once,
whenever it is not used."""

from __future__ import annotations

import ctypes
import logging
import os
from functools import cache
from pathlib import Path

import pinocchio as pin

from mmpc.native.abi import (
    ABI_VERSION,
    ADDR,
    BaseBatchArgs,
    BaseStepArgs,
    BaseTrackArgs,
    BatchArgs,
    CmpcStepArgs,
    FusedArgs,
    PlantStepArgs,
)

__all__ = [
    "LIBRARY",
    "SKIPPED",
    "enabled",
    "installed",
    "kernel_path",
    "layout_mismatch",
    "library",
    "load",
    "log",
    "not_used",
    "status",
]

log = logging.getLogger(__name__)
_LOGGED: set[str] = set()


def not_used(why: str, level: int = logging.INFO) -> None:
    """Log once per process why the kernel is not used (``why`` is the whole reason, in words)."""
    if why not in _LOGGED:
        _LOGGED.add(why)
        log.log(level, "native kernel not used: %s; mmpc runs its Python loops", why)


def enabled() -> bool:
    """False when ``MMPC_NATIVE=0`` is set."""
    return os.environ.get("MMPC_NATIVE", "1") != "0"


#: The library the build backend installs into the package (CMakeLists.txt), and the file it installs instead
#: when it does not build the kernel (its one line says why).
LIBRARY = "libmmpc_kernel.so"
SKIPPED = "kernel-skipped.txt"


def _package_dirs() -> list[Path]:
    """Where the package's own build may be: next to this file, then ``mmpc/native`` in every ``sys.path`` entry
    (an editable install keeps its compiled files in site-packages, its sources in the work tree)."""
    import sys

    here = Path(__file__).resolve().parent  # the package's folder (loader.py sits in it)
    dirs = [here]
    for entry in sys.path:
        d = Path(entry or ".").resolve() / "mmpc" / "native"
        if d not in dirs:
            dirs.append(d)
    return dirs


def layout_mismatch(lib: ctypes.CDLL) -> str | None:
    """Why the library's ABI, struct sizes, Pinocchio or sources differ from this module's, or ``None``."""
    from mmpc.native import build

    if not hasattr(lib, "mmpc_layout"):
        return "no mmpc_layout (an older kernel)"
    lib.mmpc_layout.restype = ctypes.c_int
    lib.mmpc_layout.argtypes = [ctypes.c_void_p, ctypes.c_int]
    out = (ctypes.c_int64 * 10)()
    if lib.mmpc_layout(out, 10) < 10:
        return "mmpc_layout reports too few values"
    abi, fused, batch, base, step, track, base_batch, *built = list(out)
    if abi != ABI_VERSION:
        return f"ABI {abi} != {ABI_VERSION}"
    structs = (FusedArgs, BatchArgs, BaseStepArgs, PlantStepArgs, BaseTrackArgs, BaseBatchArgs)
    want = tuple(ctypes.sizeof(s) for s in structs)
    if (fused, batch, base, step, track, base_batch) != want:
        return f"argument struct sizes {(fused, batch, base, step, track, base_batch)} != the loader's {want}"
    lib.mmpc_cmpc_args_size.restype = ctypes.c_int64
    if lib.mmpc_cmpc_args_size() != ctypes.sizeof(CmpcStepArgs):
        return f"CmpcStepArgs has {lib.mmpc_cmpc_args_size()} bytes, the loader's {ctypes.sizeof(CmpcStepArgs)}"
    running = tuple(int(x) for x in pin.__version__.split(".")[:3])
    if tuple(built) != running:
        return f"built against Pinocchio {'.'.join(map(str, built))}, running {pin.__version__}"
    lib.mmpc_source_hash.restype = ctypes.c_char_p
    got = (lib.mmpc_source_hash() or b"").decode()
    if got and got != build.source_hash():
        return "built from other kernel sources than these (pip install -e . again, or python -m mmpc.native.build)"
    return None


def installed() -> tuple[Path | None, str]:
    """The package's own build of the kernel if it is present and matches (path, ""), else (None, why not)."""
    for d in _package_dirs():
        path = d / LIBRARY
        if path.is_file():
            try:
                lib = ctypes.CDLL(str(path))
            except OSError as exc:
                return None, f"{path}: {exc}"
            why = layout_mismatch(lib)
            return (None, f"{path}: {why}") if why else (path, "")
        skipped = d / SKIPPED
        if skipped.is_file():
            return None, f"the package was installed without it ({skipped.read_text().strip()})"
    return None, "the package has no build of it (pip install .)"


@cache
def load() -> tuple[ctypes.CDLL | None, str]:
    """The kernel: the package's build (``pip install``) first, else the run-time build cache of
    :mod:`mmpc.native.build`; with where it was loaded from and why, or why neither was."""
    from mmpc.native import build

    package, why_not_package = installed()
    if package is not None:
        return _declare(ctypes.CDLL(str(package))), f"{package} (the package's build)"
    if "has no build" in why_not_package:  # a work tree run without an install: the run-time build is the way
        log.debug("native kernel: %s; trying the run-time build", why_not_package)
    else:  # there is one, and it is not used: say so
        log.info("native kernel: the package's build not used: %s; trying the run-time build", why_not_package)
    try:
        if not build.verified(pin.__version__):
            return None, f"Pinocchio {pin.__version__}: shared_pass.hpp is verified on 4.1.x only"
        k = build.key()
    except build.BuildError as exc:
        return None, f"{why_not_package}; run-time build: {exc}"
    path = next((p for p in build.candidates(k) if p.is_file()), None)
    if path is None:
        return None, f"{why_not_package}; run-time build: not built (python -m mmpc.native.build)"
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as exc:
        return None, f"{path}: {exc}"
    why = layout_mismatch(lib)
    if why:
        return None, f"{path}: {why} (python -m mmpc.native.build --force)"
    return _declare(lib), f"{path} (run-time build)"


def _declare(lib: ctypes.CDLL) -> ctypes.CDLL:
    """Set the argument and result types of the kernel's functions."""
    lib.mmpc_robot_new.restype = ctypes.c_void_p
    lib.mmpc_robot_new.argtypes = [ctypes.c_int, ADDR, ADDR, ADDR, ADDR, ADDR, ADDR, ADDR]
    lib.mmpc_robot_clone.restype = ctypes.c_void_p
    lib.mmpc_robot_clone.argtypes = [ctypes.c_void_p]
    lib.mmpc_robot_free.argtypes = [ctypes.c_void_p]
    lib.mmpc_robot_nv.argtypes = [ctypes.c_void_p]
    lib.mmpc_robot_nq.argtypes = [ctypes.c_void_p]
    lib.mmpc_crba.argtypes = [ctypes.c_void_p, ADDR, ADDR]
    for name in ("mmpc_reduced", "mmpc_reduced_dense"):
        getattr(lib, name).argtypes = [ctypes.c_void_p, ADDR, ADDR, ctypes.c_int, ADDR, ADDR, ADDR, ADDR]
    lib.mmpc_spd_solve.restype = ctypes.c_int
    lib.mmpc_spd_solve.argtypes = [ctypes.c_int, ADDR, ADDR, ctypes.c_int]
    for name in ("mmpc_rnea", "mmpc_aba", "mmpc_aba_lean"):
        getattr(lib, name).argtypes = [ctypes.c_void_p, ADDR, ADDR, ADDR, ADDR]
    lib.mmpc_rnea_aba.argtypes = [ctypes.c_void_p, ADDR, ADDR, ADDR, ADDR, ADDR]
    lib.mmpc_crba_rnea.argtypes = [ctypes.c_void_p, ADDR, ADDR, ADDR, ADDR, ADDR]
    lib.mmpc_fused_run.restype = ctypes.c_int64
    lib.mmpc_fused_run.argtypes = [ctypes.POINTER(FusedArgs)]
    lib.mmpc_floor.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int64, ctypes.c_int32, ADDR, ADDR, ADDR, ADDR]
    lib.mmpc_batch_setpoint.argtypes = [ctypes.POINTER(BatchArgs)]
    lib.mmpc_base_step.restype = ctypes.c_int
    lib.mmpc_base_step.argtypes = [ctypes.POINTER(BaseStepArgs)]
    lib.mmpc_plant_step.restype = ctypes.c_int
    lib.mmpc_base_track_run.restype = ctypes.c_int64
    lib.mmpc_base_track_run.argtypes = [ctypes.POINTER(BaseTrackArgs)]
    lib.mmpc_floor_crba_rnea.argtypes = [ctypes.c_void_p, ctypes.c_int64, ctypes.c_int32, ADDR, ADDR, ADDR, ADDR]
    lib.mmpc_floor_crba_rnea_shared.argtypes = lib.mmpc_floor_crba_rnea.argtypes
    lib.mmpc_plant_step.argtypes = [ctypes.POINTER(PlantStepArgs)]
    lib.mmpc_base_batch_run.argtypes = [ctypes.POINTER(BaseBatchArgs)]
    lib.mmpc_cmpc_step.restype = ctypes.c_int
    lib.mmpc_cmpc_step.argtypes = [ctypes.POINTER(CmpcStepArgs)]
    lib.mmpc_cmpc_torque.argtypes = [ctypes.POINTER(CmpcStepArgs)]
    lib.mmpc_cmpc_state_rows_ok.restype = ctypes.c_int
    lib.mmpc_daqp_new.restype = ctypes.c_void_p
    lib.mmpc_daqp_new.argtypes = [ADDR, ctypes.c_int, ctypes.c_int, ADDR, ctypes.c_double, ctypes.c_int, ADDR]
    lib.mmpc_daqp_free.argtypes = [ctypes.c_void_p]
    lib.mmpc_daqp_solve.restype = ctypes.c_int
    lib.mmpc_daqp_solve.argtypes = [ctypes.c_void_p, *(ADDR,) * 8]
    lib.mmpc_daqp_settings.restype = ctypes.c_int
    lib.mmpc_daqp_settings.argtypes = [ADDR, ADDR, ctypes.c_int]
    lib.mmpc_cmpc_state_rows_ok.argtypes = [ctypes.POINTER(CmpcStepArgs)]
    lib.mmpc_floor_shared.argtypes = [ctypes.c_void_p, ctypes.c_int64, ctypes.c_int32, ADDR, ADDR, ADDR, ADDR]
    return lib


def library() -> ctypes.CDLL | None:
    """The loaded kernel, or ``None`` (not built, disabled, or built for another pin / compiler).

    ``None`` is logged once on the ``mmpc.native`` logger with the reason (:func:`status`).
    """
    if not enabled():
        not_used("disabled (MMPC_NATIVE=0)")
        return None
    lib, where = load()
    if lib is None:
        not_used(f"unavailable: {where}", logging.WARNING)
    return lib


def status() -> str:
    """One line: where the kernel is, or why it is not used."""
    if not enabled():
        return "disabled (MMPC_NATIVE=0)"
    lib, where = load()
    return f"loaded from {where}" if lib is not None else f"unavailable: {where}"


def kernel_path() -> Path | None:
    """The loaded shared object's path (``None`` when not loaded)."""
    lib, where = load()
    return Path(where.rsplit(" (", 1)[0]) if lib is not None else None
