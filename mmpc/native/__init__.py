"""The native kernel: the fused computed-torque closed loop in C++ on Pinocchio's rnea/aba.

:func:`mmpc.sim.simulate` uses it, when it is built, for the loop :class:`mmpc.sim.fused_loop.FusedArm`
otherwise runs in Python (an arm, computed torque with a PD law on a set point; encoder noise and actuation
delay only here); the results are those of the general Python loop, bit for bit (tests/test_native.py). Its
step runs RNEA and ABA with one shared forward sweep when the controller's model is the plant's (shared_pass.hpp).
:class:`mmpc.base.DiffDriveModel` uses it for its reduced dynamics (M̄, V̄: one CRBA, one RNEA and the
products with S in one call) and for its whole integration step (:class:`BaseStep`). ``pip install``
builds it (CMakeLists.txt, installed as ``mmpc/native/libmmpc_kernel.so``); a work tree without an install
builds it at run time with ``python -m mmpc.native.build``. The package's build is used first, the run-time
build otherwise; either is used only when its ABI, argument-struct sizes, Pinocchio version and (for the
package's build) sources match this module's (``mmpc_layout``). ``MMPC_NATIVE=0`` switches it off.

:class:`NativeRobot` copies a ``pin.Model`` into the kernel (revolute and prismatic joints about one axis,
nv = 1 each; continuous ones with nq = 2) and checks the copy against ``pin.rnea``, ``pin.aba`` and
``pin.crba`` at a random state; a model it cannot copy exactly gives ``None`` and Python runs.

Whenever the kernel is not used, one line on the ``mmpc.native`` logger says why, once per reason and process:
a warning when it is enabled but unavailable (not built, built for another ``pin``, a stale ABI), an info line
when ``MMPC_NATIVE=0`` switched it off or a model has a joint it does not copy. The ``mmpc`` command prints
them on stderr (``--quiet`` silences them); ``mmpc doctor`` prints :func:`status`.
"""

from __future__ import annotations

import ctypes
import logging
import os
import threading
import weakref
from collections import OrderedDict
from collections.abc import Callable
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin

ABI_VERSION = 7

log = logging.getLogger(__name__)
_LOGGED: set[str] = set()


def _not_used(why: str, level: int = logging.INFO) -> None:
    """Log once per process why the kernel is not used (``why`` is the whole reason, in words)."""
    if why not in _LOGGED:
        _LOGGED.add(why)
        log.log(level, "native kernel not used: %s; mmpc runs its Python loops", why)


_P = ctypes.c_void_p  # float64 arrays pass as addresses (ndarray.ctypes.data: ~20x cheaper than data_as)
_KINDS = {
    "JointModelRX": 0,
    "JointModelRY": 1,
    "JointModelRZ": 2,
    "JointModelRevoluteUnaligned": 3,
    "JointModelPX": 4,
    "JointModelPY": 5,
    "JointModelPZ": 6,
    "JointModelPrismaticUnaligned": 7,
    "JointModelRUBX": 8,
    "JointModelRUBY": 9,
    "JointModelRUBZ": 10,
}  # not the continuous joint about an arbitrary axis: its binding does not expose the axis
_AXIS = (3, 7)  # kinds with an axis


class FusedArgs(ctypes.Structure):
    """The arguments of ``mmpc_fused_run`` (kernel.cpp); arrays are float64, nv long (rec_*: rows of nv)."""

    _fields_ = [
        ("ctrl", ctypes.c_void_p),
        ("plant", ctypes.c_void_p),
        ("i0", ctypes.c_int64),
        ("n_steps", ctypes.c_int64),
        ("k", ctypes.c_int64),
        ("bad", ctypes.c_int64),
        ("stages", ctypes.c_int32),
        ("every", ctypes.c_int32),
        ("rec_every", ctypes.c_int32),
        ("pad", ctypes.c_int32),
        ("dt", ctypes.c_double),
        ("max_speed", ctypes.c_double),
        *((name, _P) for name in ("kp", "kd", "q_goal", "lim", "q", "v", "tau", "a_cmd", "y")),
        *((f"rec_{name}", _P) for name in ("t", "q", "w", "a", "tau", "y", "a_cmd")),
        ("noise", _P),
        ("cmds", _P),
        ("delay", ctypes.c_int32),
        ("pad2", ctypes.c_int32),
    ]


def ptr(x: np.ndarray | None) -> int | None:
    """The address of the data of a C-contiguous float64 array (``None``: NULL)."""
    if x is None:
        return None
    if x.dtype != np.float64 or not x.flags.c_contiguous:
        raise ValueError("the native kernel needs C-contiguous float64 arrays")
    return x.ctypes.data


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

    here = Path(__file__).resolve().parent
    dirs = [here]
    for entry in sys.path:
        d = Path(entry or ".").resolve() / "mmpc" / "native"
        if d not in dirs:
            dirs.append(d)
    return dirs


def _layout_mismatch(lib: ctypes.CDLL) -> str | None:
    """Why the library's ABI, struct sizes, Pinocchio or sources differ from this module's, or ``None``."""
    from mmpc.native import build

    if not hasattr(lib, "mmpc_layout"):
        return "no mmpc_layout (an older kernel)"
    lib.mmpc_layout.restype = ctypes.c_int
    lib.mmpc_layout.argtypes = [ctypes.c_void_p, ctypes.c_int]
    out = (ctypes.c_int64 * 7)()
    if lib.mmpc_layout(out, 7) < 7:
        return "mmpc_layout reports too few values"
    abi, fused, batch, base, *built = list(out)
    if abi != ABI_VERSION:
        return f"ABI {abi} != {ABI_VERSION}"
    want = (ctypes.sizeof(FusedArgs), ctypes.sizeof(BatchArgs), ctypes.sizeof(BaseStepArgs))
    if (fused, batch, base) != want:
        return f"argument struct sizes {(fused, batch, base)} != the loader's {want}"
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
            why = _layout_mismatch(lib)
            return (None, f"{path}: {why}") if why else (path, "")
        skipped = d / SKIPPED
        if skipped.is_file():
            return None, f"the package was installed without it ({skipped.read_text().strip()})"
    return None, "the package has no build of it (pip install .)"


@cache
def _load() -> tuple[ctypes.CDLL | None, str]:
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
    why = _layout_mismatch(lib)
    if why:
        return None, f"{path}: {why} (python -m mmpc.native.build --force)"
    return _declare(lib), f"{path} (run-time build)"


def _declare(lib: ctypes.CDLL) -> ctypes.CDLL:
    """Set the argument and result types of the kernel's functions."""
    lib.mmpc_robot_new.restype = ctypes.c_void_p
    lib.mmpc_robot_new.argtypes = [ctypes.c_int, _P, _P, _P, _P, _P, _P, _P]
    lib.mmpc_robot_clone.restype = ctypes.c_void_p
    lib.mmpc_robot_clone.argtypes = [ctypes.c_void_p]
    lib.mmpc_robot_free.argtypes = [ctypes.c_void_p]
    lib.mmpc_robot_nv.argtypes = [ctypes.c_void_p]
    lib.mmpc_robot_nq.argtypes = [ctypes.c_void_p]
    lib.mmpc_crba.argtypes = [ctypes.c_void_p, _P, _P]
    lib.mmpc_reduced.argtypes = [ctypes.c_void_p, _P, _P, ctypes.c_int, _P, _P, _P, _P]
    for name in ("mmpc_rnea", "mmpc_aba", "mmpc_aba_lean"):
        getattr(lib, name).argtypes = [ctypes.c_void_p, _P, _P, _P, _P]
    lib.mmpc_rnea_aba.argtypes = [ctypes.c_void_p, _P, _P, _P, _P, _P]
    lib.mmpc_fused_run.restype = ctypes.c_int64
    lib.mmpc_fused_run.argtypes = [ctypes.POINTER(FusedArgs)]
    lib.mmpc_floor.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int64, ctypes.c_int32, _P, _P, _P, _P]
    lib.mmpc_batch_setpoint.argtypes = [ctypes.POINTER(BatchArgs)]
    lib.mmpc_base_step.restype = ctypes.c_int
    lib.mmpc_base_step.argtypes = [ctypes.POINTER(BaseStepArgs)]
    lib.mmpc_floor_shared.argtypes = [ctypes.c_void_p, ctypes.c_int64, ctypes.c_int32, _P, _P, _P, _P]
    return lib


def library() -> ctypes.CDLL | None:
    """The loaded kernel, or ``None`` (not built, disabled, or built for another pin / compiler).

    ``None`` is logged once on the ``mmpc.native`` logger with the reason (:func:`status`).
    """
    if not enabled():
        _not_used("disabled (MMPC_NATIVE=0)")
        return None
    lib, where = _load()
    if lib is None:
        _not_used(f"unavailable: {where}", logging.WARNING)
    return lib


def status() -> str:
    """One line: where the kernel is, or why it is not used."""
    if not enabled():
        return "disabled (MMPC_NATIVE=0)"
    lib, where = _load()
    return f"loaded from {where}" if lib is not None else f"unavailable: {where}"


#: Checked copies by model content (most recent last): templates that :meth:`NativeRobot.create` clones, never
#: computed with (so threads may clone one at once).
_COPIES: OrderedDict[tuple, NativeRobot] = OrderedDict()
_COPIES_KEPT = 32
_COPIES_LOCK = threading.Lock()


class NativeRobot:
    """A copy of a ``pin.Model`` (and its own data) in the kernel.

    Use :meth:`create`, which returns ``None`` when the kernel is unavailable or the model has a joint it
    does not copy (anything but a one-axis revolute, continuous or prismatic joint), or when the copy's
    ``rnea``/``aba``/``crba`` differ from Pinocchio's at a random state.

    Copying and checking a model takes ~0.5 ms, as long as 100 steps of a 6-joint arm, so :meth:`create`
    keeps the last 32 checked copies, keyed by everything that is copied (a model changed in place gets a new
    one), and hands out clones of them: every ``NativeRobot`` has its own data (its scratch space), like a
    ``pin.Data``; one must not be used by two threads at once.
    """

    def __init__(self, lib: ctypes.CDLL, handle: int, nq: int, nv: int) -> None:
        self.lib, self.handle, self.nq, self.nv = lib, handle, nq, nv
        self._finalizer = weakref.finalize(self, lib.mmpc_robot_free, handle)

    @classmethod
    def create(cls, model: pin.Model) -> NativeRobot | None:
        lib = library()
        if lib is None:
            return None
        arrays = _model_arrays(model)
        if arrays is None:
            _not_used(f"model {model.name!r}: {_why_not_copied(model)}")
            return None
        armature = np.ascontiguousarray(model.armature, dtype=float)
        gravity = np.ascontiguousarray(model.gravity.linear, dtype=float)
        key = (model.nq, *(x.tobytes() for x in (*arrays, armature, gravity)))
        with _COPIES_LOCK:
            template = _COPIES.get(key)
            if template is not None:
                _COPIES.move_to_end(key)
        if template is None:
            template = cls._checked_copy(lib, model, arrays, armature, gravity)
            if template is None:
                _not_used(f"model {model.name!r}: the kernel's copy differs from Pinocchio's rnea/aba/crba")
                return None
            with _COPIES_LOCK:
                _COPIES[key] = template
                while len(_COPIES) > _COPIES_KEPT:
                    _COPIES.popitem(last=False)
        handle = lib.mmpc_robot_clone(template.handle)
        return cls(lib, handle, model.nq, model.nv) if handle else None

    @classmethod
    def _checked_copy(
        cls, lib: ctypes.CDLL, model: pin.Model, arrays: tuple[np.ndarray, ...], armature: np.ndarray, g: np.ndarray
    ) -> NativeRobot | None:
        parents, kinds, axes, placements, inertias = arrays
        handle = lib.mmpc_robot_new(
            len(parents),
            parents.ctypes.data,
            kinds.ctypes.data,
            ptr(axes),
            ptr(placements),
            ptr(inertias),
            ptr(armature),
            ptr(g),
        )
        if not handle:
            return None
        robot = cls(lib, handle, model.nq, model.nv)
        same = robot.nv == lib.mmpc_robot_nv(handle) and robot.nq == lib.mmpc_robot_nq(handle)
        return robot if same and robot._agrees(model) else None

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Pinocchio's RNEA on the copy [N m]."""
        return self._call(self.lib.mmpc_rnea, q, v, a)

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Pinocchio's ABA on the copy [rad/s²]."""
        return self._call(self.lib.mmpc_aba, q, v, tau)

    def aba_shared(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """ABA as the loop runs it (shared_pass.hpp), equal to :meth:`aba` bit for bit [rad/s²]."""
        return self._call(self.lib.mmpc_aba_lean, q, v, tau)

    def rnea_aba(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``tau = rnea(q, v, a)`` and ``aba(q, v, tau)`` in one shared sweep (shared_pass.hpp) [N m, rad/s²]."""
        v, a = (np.ascontiguousarray(u, dtype=float).reshape(self.nv) for u in (v, a))
        tau, ddq = np.empty(self.nv), np.empty(self.nv)
        self.lib.mmpc_rnea_aba(self.handle, ptr(self._q(q)), ptr(v), ptr(a), ptr(tau), ptr(ddq))
        return tau, ddq

    def crba(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's CRBA on the copy, both triangles [kg m²]."""
        out = np.empty((self.nv, self.nv))
        self.lib.mmpc_crba(self.handle, ptr(self._q(q)), ptr(out))
        return out

    def reduced(self, S: np.ndarray) -> ReducedTerms:
        """The reduced-dynamics call of a base whose selection matrix lives in the buffer ``S``."""
        return ReducedTerms(self, S)

    def base_step(self, S: np.ndarray, u: tuple[tuple[float, float], ...], yaw_q: int) -> BaseStep:
        """The integration step of a base whose selection matrix lives in ``S`` (see :class:`BaseStep`)."""
        return BaseStep(self, S, u, yaw_q)

    def _q(self, q: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(q, dtype=float).reshape(self.nq)

    def _call(self, fn: Callable[..., object], x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        y, z = (np.ascontiguousarray(u, dtype=float).reshape(self.nv) for u in (y, z))
        out = np.empty(self.nv)
        fn(self.handle, ptr(self._q(x)), ptr(y), ptr(z), ptr(out))
        return out

    def _separately(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        tau = self.rnea(q, v, a)
        return tau, self.aba(q, v, tau)

    def _agrees(self, model: pin.Model, tol: float = 1e-9) -> bool:
        rng = np.random.default_rng(0)
        dq, v, a = (rng.uniform(-1.0, 1.0, model.nv) for _ in range(3))
        q = pin.integrate(model, pin.neutral(model), dq)  # unit-complex angles stay normalised
        data = model.createData()
        tau = pin.rnea(model, data, q, v, a).copy()
        ddq = pin.aba(model, data, q, v, tau).copy()
        M = pin.crba(model, data, q)
        return bool(
            np.abs(self.rnea(q, v, a) - tau).max() <= tol * (1.0 + np.abs(tau).max())
            and np.abs(self.aba(q, v, tau) - ddq).max() <= tol * (1.0 + np.abs(ddq).max())
            # the shared sweep promises the library's bits (a build that rounds otherwise runs in Python)
            and np.array_equal(self.aba_shared(q, v, tau), self.aba(q, v, tau))
            and all(map(np.array_equal, self.rnea_aba(q, v, a), self._separately(q, v, a)))
            and np.abs(self.crba(q) - M).max() <= tol * (1.0 + np.abs(M).max())
        )


class ReducedTerms:
    """v = S eta, M̄ = Sᵀ M S, V̄ = Sᵀ RNEA(q, v, Ṡ eta) in one kernel call (kernel.cpp ``mmpc_reduced``): the
    terms of :meth:`mmpc.base.DiffDriveModel.reduced_dynamics` (thesis eq. 3.24-3.25).

    The arguments go through buffers whose addresses are taken once: ``ndarray.ctypes`` costs ~1 µs an array,
    more than the call itself. ``S`` is the caller's buffer (row-major, nv x n_eta), read at every call.
    """

    def __init__(self, robot: NativeRobot, S: np.ndarray) -> None:
        if S.dtype != np.float64 or not S.flags.c_contiguous or S.shape[0] != robot.nv:
            raise ValueError("S must be a C-contiguous float64 nv x n_eta array")
        m = S.shape[1]
        self.robot, self.S, self.m = robot, S, m
        self.q, self.eta = np.empty(robot.nq), np.empty(m)
        self.v, self.M_bar, self.V_bar = np.empty(robot.nv), np.empty((m, m)), np.empty(m)
        self._fn = robot.lib.mmpc_reduced
        self._args = (robot.handle, *(ptr(x) for x in (self.q, S)), m, *(ptr(x) for x in (self.eta, self.v)))
        self._out = (ptr(self.M_bar), ptr(self.V_bar))

    def __call__(self, q: np.ndarray, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(v, M̄, V̄), fresh arrays."""
        self.q[:] = q
        self.eta[:] = eta
        self._fn(*self._args, *self._out)
        return self.v.copy(), self.M_bar.copy(), self.V_bar.copy()


class BatchArgs(ctypes.Structure):
    """The arguments of ``mmpc_batch_setpoint`` (batch.hpp): (B, n) float64 arrays, C-ordered."""

    _fields_ = [
        ("robot", ctypes.c_void_p),
        ("batch", ctypes.c_int64),
        ("n_steps", ctypes.c_int64),
        ("stages", ctypes.c_int32),
        ("block", ctypes.c_int32),
        ("dt", ctypes.c_double),
        ("max_speed", ctypes.c_double),
        *(
            (name, _P)
            for name in (
                "q",
                "v",
                "kp",
                "kd",
                "goal",
                "tol",
                "ndir",
                "sum_e2",
                "sum_ed2",
                "last_out",
                "beyond",
                "tau_min",
                "tau_max",
                "power_sum",
                "p_first",
                "p_last",
                "diverged",
                "t_div",
            )
        ),
    ]


class BaseStepArgs(ctypes.Structure):
    """The arguments of ``mmpc_base_step`` (kernel.cpp)."""

    _fields_ = [
        ("robot", ctypes.c_void_p),
        ("S", _P),
        ("u", _P),
        ("m", ctypes.c_int32),
        ("yaw_q", ctypes.c_int32),
        ("stages", ctypes.c_int32),
        ("pad", ctypes.c_int32),
        ("dt", ctypes.c_double),
        *((name, _P) for name in ("q", "eta", "tau", "q_next", "eta_next", "deta")),
    ]


class BaseStep:
    """One integration step of a differential-drive base (or mobile manipulator) in one kernel call
    (kernel.cpp ``mmpc_base_step``): the rates of :meth:`mmpc.base.DiffDriveModel.rates` (eq. 3.27) at every
    stage and Pinocchio's ``integrate``, RK4 or semi-implicit Euler as in :mod:`mmpc.sim.integrators`.

    ``S`` is the caller's selection-matrix buffer (row-major, nv x n_eta, its constant entries set); the kernel
    writes its x, y rows from the yaw ``q[yaw_q]`` as ``R(yaw) [u0 u1]``.
    """

    def __init__(self, robot: NativeRobot, S: np.ndarray, u: tuple[tuple[float, float], ...], yaw_q: int) -> None:
        if S.dtype != np.float64 or not S.flags.c_contiguous or S.shape[0] != robot.nv:
            raise ValueError("S must be a C-contiguous float64 nv x n_eta array")
        m = S.shape[1]
        self.robot, self.S = robot, S
        self.u = np.array(u, dtype=float).reshape(4)
        self.q, self.eta, self.tau = np.empty(robot.nq), np.empty(m), np.empty(m)
        self.q_next, self.eta_next, self.deta = np.empty(robot.nq), np.empty(m), np.empty(m)
        self._args = BaseStepArgs(
            robot=robot.handle,
            m=m,
            yaw_q=yaw_q,
            **{name: ptr(getattr(self, name)) for name in ("S", "u", "q", "eta", "tau", "q_next", "eta_next", "deta")},
        )
        self._ref = ctypes.byref(self._args)
        self._fn = robot.lib.mmpc_base_step

    def __call__(
        self, q: np.ndarray, eta: np.ndarray, tau: np.ndarray, dt: float, rk4: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(q_next, eta_next, etadot at q), fresh arrays; ``None`` when M̄ is not positive definite."""
        self.q[:] = q
        self.eta[:] = eta
        self.tau[:] = tau
        self._args.dt = dt
        self._args.stages = 4 if rk4 else 1
        if self._fn(self._ref) != 0:
            return None
        return self.q_next.copy(), self.eta_next.copy(), self.deta.copy()


def _model_arrays(model: pin.Model) -> tuple[np.ndarray, ...] | None:
    """parents, kinds, axes, placements, inertias of every joint, or ``None`` if one cannot be copied."""
    nj = model.njoints - 1
    if nj < 1 or model.nv != nj:
        return None
    parents = np.empty(nj, dtype=np.intc)
    kinds = np.empty(nj, dtype=np.intc)
    axes = np.zeros((nj, 3))
    placements = np.empty((nj, 12))
    inertias = np.empty((nj, 10))
    iq = 0
    for j in range(1, model.njoints):
        joint = model.joints[j]
        kind = _KINDS.get(joint.shortname())
        if kind is None or joint.idx_q != iq or joint.idx_v != j - 1:  # the copy numbers q and v in this order
            return None
        iq += joint.nq
        if kind in _AXIS:
            axes[j - 1] = joint.extract().axis
        kinds[j - 1] = kind
        parents[j - 1] = model.parents[j]
        m = model.jointPlacements[j]
        placements[j - 1, :9] = m.rotation.reshape(9)
        placements[j - 1, 9:] = m.translation
        body = model.inertias[j]
        inertia = body.inertia
        inertias[j - 1] = [
            body.mass,
            *body.lever,
            inertia[0, 0],
            inertia[0, 1],
            inertia[1, 1],
            inertia[0, 2],
            inertia[1, 2],
            inertia[2, 2],
        ]
    return parents, kinds, axes, placements, inertias


def _why_not_copied(model: pin.Model) -> str:
    """In words, why :func:`_model_arrays` gives ``None`` for ``model`` (for the log line)."""
    if model.njoints < 2:
        return "no joints"
    for j in range(1, model.njoints):
        name = model.joints[j].shortname()
        if name not in _KINDS:
            return f"joint {model.names[j]!r} is a {name} (the kernel copies one-axis revolute/prismatic joints)"
    return "its joints are not numbered in order in q and v"


def kernel_path() -> Path | None:
    """The loaded shared object's path (``None`` when not loaded)."""
    lib, where = _load()
    return Path(where.rsplit(" (", 1)[0]) if lib is not None else None
