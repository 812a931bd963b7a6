"""DAQP's C API for the kernel (mmpc/native/daqp_route.hpp): the functions' addresses in the installed ``daqp``
extension, which exports DAQP's C symbols (the kernel links nothing of DAQP), as numpy's ``cblas_dgemv`` is found
for the base's kernel (:func:`mmpc.sim.native_base.numpy_gemv`).

The kernel declares DAQP 0.11's structs itself (read off the extension's debug information); ``pyproject.toml``
pins ``daqp`` to 0.11.x. At first use (:func:`api`, once per process) the route is checked: the settings the
workspace's ``settings`` pointer leads to must be DAQP's defaults (the workspace layout), and a sequence of QPs
(cold and warm starts, data updated between solves, an infeasible one) solved through the kernel must give the
same primal, multipliers, iterations and status, bit for bit, as :class:`mmpc.control.qp.Daqp` through daqp's
Python binding. Any difference, another daqp version or a missing symbol declines the route with one warning on
the ``mmpc.native`` logger (``mmpc`` prints it on stderr): fl-cmpc then solves its QPs through the binding, as
before.
"""

from __future__ import annotations

import ctypes
import functools
from importlib import metadata
from typing import Any

import numpy as np

from mmpc.native import loader
from mmpc.native.abi import DaqpApi
from mmpc.native.loader import log

__all__ = ["SUPPORTED", "DaqpWorkspace", "api", "check_route", "status"]

#: The daqp releases whose struct layouts daqp_route.hpp declares (major, minor).
SUPPORTED = (0, 11)

_FUNCTIONS = {
    "allocate_settings": "allocate_daqp_settings",
    "setup_main": "setup_daqp_main",
    "update_ldp": "daqp_update_ldp",
    "solve": "daqp_solve",
    "free_workspace": "free_daqp_workspace",
    "free_ldp": "free_daqp_ldp",
}
_LOGGED: set[str] = set()
_WHY: list[str] = []  # why the last api() declined


def _decline(why: str) -> None:
    _WHY[:] = [why]
    if why not in _LOGGED:
        _LOGGED.add(why)
        log.warning("DAQP's C API not used by the kernel: %s; fl-cmpc's QPs go through daqp's Python binding", why)


class DaqpWorkspace:
    """One DAQP workspace in the kernel (``DaqpQP``): n variables, m rows, H fixed; freed with this object."""

    def __init__(self, lib: ctypes.CDLL, functions: DaqpApi, H: np.ndarray, m: int, eps: float, max_iter: int):
        self.lib, self._api = lib, functions  # the struct is read at setup only; kept for the handle's lifetime
        self._H = np.ascontiguousarray(H, dtype=float)
        self.n, self.m = self._H.shape[0], int(m)
        flag = ctypes.c_int(0)
        self.handle = lib.mmpc_daqp_new(
            ctypes.addressof(functions), self.n, self.m, self._H.ctypes.data, eps, max_iter, ctypes.addressof(flag)
        )
        if not self.handle:
            raise RuntimeError(f"DAQP setup through its C API failed (exit flag {flag.value})")

    def __del__(self) -> None:
        handle, self.handle = getattr(self, "handle", None), None
        if handle:
            self.lib.mmpc_daqp_free(handle)

    def solve(
        self, g: np.ndarray, C: np.ndarray, lo: np.ndarray, hi: np.ndarray, z0: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, int, int]:
        """(x, multipliers, iterations, exit flag) of one solve, warm-started by the active set of ``z0``."""
        arrays = [np.ascontiguousarray(a, dtype=float) for a in (g, C, lo, hi)]
        x, lam, it = np.zeros(self.n), np.zeros(self.m), ctypes.c_int(0)
        z = None if z0 is None else np.ascontiguousarray(z0, dtype=float)
        flag = self.lib.mmpc_daqp_solve(
            self.handle,
            *(a.ctypes.data for a in arrays),
            None if z is None else z.ctypes.data,
            x.ctypes.data,
            lam.ctypes.data,
            ctypes.addressof(it),
        )
        return x, lam, it.value, int(flag)


def _functions() -> tuple[DaqpApi | None, str]:
    try:
        version = metadata.version("daqp")
        import daqp
    except (metadata.PackageNotFoundError, ImportError):
        return None, "daqp is not installed"
    if tuple(int(p) for p in version.split(".")[:2] if p.isdigit()) != SUPPORTED:
        return None, f"daqp {version} installed, the kernel declares the structs of {'.'.join(map(str, SUPPORTED))}.x"
    try:
        ext = ctypes.CDLL(str(daqp.__file__))  # already loaded: the same mapping as the binding's
        functions = DaqpApi(**{f: ctypes.cast(getattr(ext, s), ctypes.c_void_p).value for f, s in _FUNCTIONS.items()})
        default = ext.daqp_default_settings
    except (OSError, AttributeError, TypeError) as exc:
        return None, f"the daqp extension does not export DAQP's C API ({exc})"
    return _layout_ok(functions, default)


def _layout_ok(functions: DaqpApi, default: Any) -> tuple[DaqpApi | None, str]:
    """The workspace's settings pointer (at the offset daqp_route.hpp declares) must lead to DAQP's defaults."""
    lib = loader.library()
    if lib is None:
        return None, "no kernel"
    size = 136  # sizeof(DAQPSettings) in 0.11
    ours, theirs = ctypes.create_string_buffer(size), ctypes.create_string_buffer(size)
    default.argtypes, default.restype = [ctypes.c_void_p], None
    default(ctypes.addressof(theirs))
    if lib.mmpc_daqp_settings(ctypes.addressof(functions), ctypes.addressof(ours), size) != 0 or ours.raw != theirs.raw:
        return None, "the workspace's settings are not DAQP's defaults (another workspace layout)"
    return functions, ""


def _problems() -> list[tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]]]]:
    """QPs like fl-cmpc's (block-diagonal torque rows, dense state rows): H and a sequence of (g, C, lo, hi, warm)."""
    rng = np.random.default_rng(11)
    out = []
    for n, blocks, extra in ((2, 3, 0), (2, 3, 6), (3, 4, 4)):
        nz = n * blocks
        R = rng.normal(size=(nz, nz))
        H = R @ R.T + nz * np.eye(nz)
        seq = []
        for k in range(8):
            M = rng.normal(size=(n, n))
            M = M @ M.T + n * np.eye(n)
            C = np.vstack([np.kron(np.eye(blocks), M), rng.normal(size=(extra, nz))])
            width = 0.2 + rng.uniform(0.0, 3.0, size=C.shape[0])
            mid = rng.normal(size=C.shape[0])
            lo, hi = mid - width, mid + width
            if k == 3:
                hi[0] = np.inf  # no bound (clipped to ±1e20 as the binding's caller does)
            if k == 5:  # infeasible: a row twice, with disjoint bounds
                C[-1] = C[-2]
                lo[-1], hi[-1] = hi[-2] + 1.0, hi[-2] + 2.0
            seq.append((20.0 * rng.normal(size=nz), C, lo, hi, k % 4 != 0))
        out.append((H, seq))
    return out


def check_route(lib: ctypes.CDLL, functions: DaqpApi) -> str | None:
    """Why the kernel's DAQP solves differ from :class:`mmpc.control.qp.Daqp`'s (daqp's binding), or ``None``."""
    from mmpc.control.qp import Daqp

    for H, seq in _problems():
        m = seq[0][1].shape[0]
        ref, ours = Daqp(H, m, 1e-6, shortcut=False), DaqpWorkspace(lib, functions, H, m, 1e-6, 1000)
        z_prev: np.ndarray | None = None
        for i, (g, C, lo, hi, warm) in enumerate(seq):
            z0 = z_prev if warm else None
            want = ref.solve(g, C, lo, hi, None if z0 is None else np.zeros(H.shape[0]), z0)
            x, lam, it, flag = ours.solve(g, C, lo, hi, z0)  # the kernel clips the bounds itself
            got_status = Daqp._STATUS.get(flag, "failed")
            same = np.array_equal(x, want.x) and np.array_equal(lam, want.z) and it == want.iterations
            if not (same and got_status == want.status):
                return f"QP {i} of size {H.shape[0]}x{m}: the kernel's solve differs from the binding's"
            z_prev = want.z
    return None


@functools.cache
def api() -> DaqpApi | None:
    """DAQP's C functions for the kernel, checked (module docstring); ``None``, with one warning, when declined."""
    lib = loader.library()
    if lib is None:
        return None  # the kernel's own line says why
    functions, why = _functions()
    if functions is None:
        _decline(why)
        return None
    why_not = check_route(lib, functions)
    if why_not is not None:
        _decline(why_not)
        return None
    log.debug("DAQP's C API: %s", {f: hex(getattr(functions, f) or 0) for f in _FUNCTIONS})
    return functions


def status() -> str:
    """One line (``mmpc doctor``): whether fl-cmpc's QP stage runs in the kernel on DAQP's C API, or why not."""
    if loader.library() is None:
        return "not used: no kernel"
    if api() is None:
        return f"not used: {_WHY[0] if _WHY else 'declined'}; fl-cmpc's QPs go through daqp's Python binding"
    return f"daqp {metadata.version('daqp')}'s C API: fl-cmpc's QP stage in the kernel (checked against the binding)"
