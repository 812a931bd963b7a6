"""Copies of Pinocchio models in the kernel (:class:`NativeRobot`), checked against ``pin.rnea``/``aba``/``crba``,
and the base's entry points on them (:class:`ReducedTerms`, :class:`BaseStep`)."""

from __future__ import annotations

import ctypes
import threading
import weakref
from collections import OrderedDict
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from mmpc.native import loader
from mmpc.native.abi import BaseStepArgs, ptr

__all__ = ["BaseStep", "NativeRobot", "ReducedTerms"]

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
        lib = loader.library()
        if lib is None:
            return None
        arrays = _model_arrays(model)
        if arrays is None:
            loader.not_used(f"model {model.name!r}: {_why_not_copied(model)}")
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
                loader.not_used(f"model {model.name!r}: the kernel's copy differs from Pinocchio's rnea/aba/crba")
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

    def crba_rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``crba(q)`` and ``rnea(q, v, a)`` in one sweep (shared_pass.hpp, a base's step) [kg m², N m]."""
        v, a = (np.ascontiguousarray(u, dtype=float).reshape(self.nv) for u in (v, a))
        M, tau = np.empty((self.nv, self.nv)), np.empty(self.nv)
        self.lib.mmpc_crba_rnea(self.handle, ptr(self._q(q)), ptr(v), ptr(a), ptr(M), ptr(tau))
        return M, tau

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
        self.robot, self.S, self.yaw_q = robot, S, yaw_q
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
