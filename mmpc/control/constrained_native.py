"""fl-cmpc's step in the native kernel (mmpc/native/cmpc_step.hpp): the binding of one
:class:`~mmpc.control.constrained.ConstrainedMPC` to it — what the kernel computes and what stays in Python is said
in :mod:`mmpc.control.constrained`'s docstring."""

from __future__ import annotations

import ctypes
import time
from typing import TYPE_CHECKING

import numpy as np

from mmpc.control.block_rows import TORQUE_BACKOFF
from mmpc.control.qp import Daqp, QPSolution
from mmpc.control.staged_qp import EPS_ABS
from mmpc.native import CmpcStepArgs, NativeRobot, daqp_c, ptr

if TYPE_CHECKING:  # the host; mmpc.control.constrained imports this module
    from mmpc.control.constrained import ConstrainedMPC

__all__ = ["NativeStep"]


class NativeStep:
    """The kernel's step of one :class:`ConstrainedMPC` (mmpc/native/cmpc_step.hpp): its argument struct, set up
    once, pointing at the controller's constants and at buffers held here; per call only the step's inputs."""

    @classmethod
    def create(cls, c: ConstrainedMPC) -> NativeStep | None:
        robot = NativeRobot.create(c._model)  # None, logged once: no kernel, MMPC_NATIVE=0, a joint it cannot copy
        return None if robot is None else cls(c, robot)

    def __init__(self, c: ConstrainedMPC, robot: NativeRobot) -> None:
        n, N, nb, nz = c.n, c.N, c._nb, c._nz
        self.robot, self.lib = robot, robot.lib
        f = np.ascontiguousarray
        kinds = np.array([0 if k == "v" else 1 for k in c._kinds], dtype=np.int32)
        viable = c._viable.astype(np.int32)
        brake = np.zeros(n) if c.brake_acceleration is None else c.brake_acceleration
        pq_end = c._pq_end if viable.size else np.zeros(nb)
        pv_end = c._pv_end if viable.size else np.zeros(nb)
        # the constants (kept alive here: the struct holds their addresses)
        self._keep = [
            f(c._c.G, dtype=float),
            f(c._c.T, dtype=float),
            f(c._c.kdt.ravel(), dtype=float),
            f(c._qp_tau.H_inv, dtype=float),
            f(c._S_scale, dtype=float) if c._S_scale.size else np.zeros(1),
            f(c._t_end.ravel(), dtype=float),
            *(f(x, dtype=float) for x in (c.tau_min, c.tau_max, c.v_max, c.q_min, c.q_max)),
            kinds if kinds.size else np.zeros(1, np.int32),
            viable if viable.size else np.zeros(1, np.int32),
            *(f(x, dtype=float) for x in (brake, pq_end, pv_end)),
        ]
        self.q_in, self.v_in, self.q, self.v, self.nle, self.tau, self.out = (np.zeros(n) for _ in range(7))
        self.g, self.x, self.x_prev = np.zeros(nz), np.zeros(nz), np.zeros(nz)
        self.pos, self.vel, self.acc = (np.zeros((N + 1, n)) for _ in range(3))  # the reference samples
        self.sent = np.zeros(n)
        a = CmpcStepArgs()
        a.robot = robot.handle
        a.n, a.N, a.nb, a.m = n, N, nb, c._C.shape[0]
        a.n_kinds, a.n_viable = len(c._kinds), int(viable.size)
        a.dt, a.backoff, a.eps = c.dt, TORQUE_BACKOFF, EPS_ABS
        names = ("G", "T", "kdt", "H_inv", "S_scale", "t_end", "tau_min", "tau_max", "v_max", "q_min", "q_max")
        for name, arr in zip(names, self._keep, strict=False):
            setattr(a, name, ptr(arr))
        a.kinds, a.viable = self._keep[11].ctypes.data, self._keep[12].ctypes.data
        a.brake, a.pq_end, a.pv_end = (ptr(x) for x in self._keep[13:16])
        a.q_in, a.v_in, a.x_prev, a.sent = ptr(self.q_in), ptr(self.v_in), ptr(self.x_prev), ptr(self.sent)
        a.ref_pos, a.ref_vel, a.ref_acc = ptr(self.pos), ptr(self.vel), ptr(self.acc)
        self.tau = c.tau_unclipped  # written in place
        outputs = (self.q, self.v, self.nle, self.g, self.x, self.tau, self.out)
        a.q, a.v, a.nle, a.g, a.x, a.tau, a.out = (ptr(x) for x in outputs)
        a.C, a.lo, a.hi = ptr(c._C), ptr(c._lo), ptr(c._hi)  # the controller's rows: its QP stages read them
        # a reference the kernel evaluates itself (its capability): the samples are then written into pos, vel, acc
        knots_of = getattr(c.reference, "constant_acceleration_knots", None)
        knots = knots_of() if callable(knots_of) else None
        self.knots = knots is not None
        if knots is not None:
            h, kq, kv, ka = knots
            rest = (c.reference.sample(-1.0).pos, c.reference.sample(c.reference.duration + 1.0).pos)
            arrays = [f(x, dtype=float) for x in (c._times, kq, kv, ka, *rest)]
            self._keep += arrays
            a.ref_k, a.ref_h, a.ref_duration = ka.shape[0], float(h), float(c.reference.duration)
            a.times, a.knot_q, a.knot_v, a.knot_a, a.ref_start, a.ref_goal = (ptr(x) for x in arrays)
        a.a_cmd, a.y, a.y_ref, a.v_ref = ptr(c.a_cmd), ptr(c.y), ptr(c.y_ref), ptr(c.v_ref)  # written in place
        self.args, self._p = a, ctypes.pointer(a)
        self._last: QPSolution | None = None
        self._stepped = False
        self.qp = self._compile_qp(c)

    def _compile_qp(self, c: ConstrainedMPC) -> tuple[daqp_c.DaqpWorkspace, daqp_c.DaqpWorkspace | None] | None:
        """The QP stage in the kernel (cmpc_qp.hpp) when the spec's solver is DAQP and its C API passed the check
        (:func:`mmpc.native.daqp_c.api`): the two workspaces, or ``None`` (the staged solve in Python)."""
        tau, full = c._qp_tau, c._qp_full
        if not isinstance(tau, Daqp) or not (full is None or isinstance(full, Daqp)):
            return None
        functions = daqp_c.api()  # None: declined, with a warning
        if functions is None:
            return None
        nz, m, a = c._nz, c._C.shape[0], self.args
        ws_tau = daqp_c.DaqpWorkspace(self.lib, functions, tau.H, nz, tau.eps_abs, tau.max_iter)
        ws_full = None
        if full is not None:
            ws_full = daqp_c.DaqpWorkspace(self.lib, functions, full.H, m, full.eps_abs, full.max_iter)
        self.warm_idx = np.ascontiguousarray(c._warm_index(nz)[:nz], dtype=np.int32)
        self.z_tau, self.z_full, self.z0 = np.zeros(nz), np.zeros(m), np.zeros(m)
        a.qp_tau, a.qp_full = ws_tau.handle, None if ws_full is None else ws_full.handle
        a.warm_idx, a.warm_start = self.warm_idx.ctypes.data, int(c.warm_start)
        a.z_tau, a.z_full, a.z0 = ptr(self.z_tau), ptr(self.z_full), ptr(self.z0)
        return ws_tau, ws_full

    def state_rows_ok(self, x: np.ndarray) -> bool:
        """StagedSolve._within on the rows after the torque rows, in the kernel."""
        self.x[:] = x
        return bool(self.lib.mmpc_cmpc_state_rows_ok(self._p))

    def solution(self) -> QPSolution | None:
        """The last step's applied solution (:attr:`ConstrainedMPC.last`; ``None`` before a step), built from the
        kernel's buffers when asked: the kernel's step leaves it there."""
        if self._last is None and self._stepped:
            a = self.args
            if a.stage == 0:
                self._last = QPSolution(self.x.copy(), np.zeros(0), 0, "unconstrained", 0.0)
            else:
                z = (self.z_full if a.applied == 2 else self.z_tau).copy()
                self._last = QPSolution(self.x.copy(), z, a.qp_iter, Daqp._STATUS.get(a.qp_flag, "failed"), 0.0)
        return self._last

    def __call__(self, c: ConstrainedMPC, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        a, st, rec, prev = self.args, c.stats, c.record_times, c._prev
        if rec:
            t_start, c_start = time.perf_counter(), time.thread_time()
        self.q_in[:] = q
        self.v_in[:] = v
        if c.delay > 0.0:
            t = t + c.delay
        if self.knots:
            a.t = t
        else:
            ref = c._samples(t)
            np.copyto(self.pos, ref.pos)
            np.copyto(self.vel, ref.vel)
            np.copyto(self.acc, ref.acc)
        np.copyto(self.sent, c.sent)
        a.delay, a.feedforward, a.has_prev = c.delay, c.feedforward == "mean", prev["x"] is not None
        if self.qp is not None:
            a.has_z_tau, a.has_z_full = prev["z_tau"] is not None, prev["z_full"] is not None
        if rec:
            t_solve, c_solve = time.perf_counter(), time.thread_time()
        self._last, self._stepped = None, True
        qp = self.lib.mmpc_cmpc_step(self._p)  # with the compiled QP stage: the whole step, torque and outputs
        if qp == 0:
            st.unconstrained += 1
            prev["x"] = self.x_prev  # the kernel's copy of the plan (reset() sets None)
        elif self.qp is not None:  # the QP stage ran in the kernel: its counters and multipliers
            st.iterations += a.iterations
            st.fallbacks += a.fallbacks
            st.cold_retries += a.cold_retries
            if a.stage == 1:
                st.torque_qp += 1
            else:
                st.full_qp += 1
            prev["x"], prev["z_tau"] = self.x_prev, self.z_tau  # the kernel's buffers
            if a.has_z_full:
                prev["z_full"] = self.z_full
        else:  # the staged solve in Python (another solver than the compiled one), then the torque
            sol = c._solve_qp(self.g)
            self.x[:] = sol.x
            self.lib.mmpc_cmpc_torque(self._p)
            self._last, prev["x"] = sol, sol.x
        if rec:
            st.solve_times.append(time.perf_counter() - t_solve)
            st.solve_cpu.append(time.thread_time() - c_solve)
        st.steps += 1
        st.tau_excess = max(st.tau_excess, a.excess)
        out = self.out.copy()
        c.sent = out
        if rec:
            st.step_times.append(time.perf_counter() - t_start)
            st.step_cpu.append(time.thread_time() - c_start)
            st.active.append(qp != 0)
        return out
