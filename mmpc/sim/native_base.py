"""The base's tracking loop in the native kernel: the built-in base controller and the plant's step, in C++.

When the controller offers :class:`TrackingController` terms (:meth:`mmpc.control.base_tracking.IOTracking.
tracking_terms`: the closed-form I/O linearization of a differential drive about C, a PD/predictive law, a
straight-line reference; a bare base, or the whole robot under the coupled computed torque of
:class:`mmpc.control.mobile_manipulator.MobileManipulatorController`) and the plant its kernel step
(:meth:`mmpc.base.DiffDriveModel.native_base_step`), :func:`mmpc.sim.simulate`'s general loop hands the whole run to
mmpc/native/base_track.hpp (``mmpc_base_track_run``): the controller's arithmetic, operation for operation, the
plant's step, the recording and the divergence test. The products with the selection matrix (``S @ eta``,
``S.T @ h``) are numpy's own: the kernel calls the BLAS numpy links (its ``cblas_dgemv``, found in the loaded
library and handed over as a function pointer), so the recording equals the Python loop's bit for bit
(tests/test_native_base.py, tests/test_native_mm_phase.py, tests/test_native_mm_coupled.py); without that symbol
the fast path declines. The simulator's saturation (``sim.tau_limit``) runs in the kernel too; encoder noise and delay
decline it (the general loop's step in the kernel, or Python, runs them). The robust mobile manipulator's laws (the
base's integral action, the arm's momentum observer, the controller's saturation) are mmpc.sim.native_robust's.
"""

from __future__ import annotations

import ctypes
import functools
import math
import re
from typing import Any, Literal, Protocol, runtime_checkable

import numpy as np

from mmpc.control.base_tracking import TrackingTerms
from mmpc.control.mobile_manipulator import MobileManipulatorTerms
from mmpc.errors import DivergenceError, SingularityError
from mmpc.native import BaseTrackArgs, NativeRobot, ptr
from mmpc.sim.buffers import Progress, RecordBuffers, divergence_message
from mmpc.sim.native_general import CHUNK, NativeBasePlant, NativePlantStep
from mmpc.sim.native_robust import carry_in, carry_out, robust_args, sim_limit
from mmpc.sim.settings import SimSettings

__all__ = [
    "KernelRoute",
    "MobileManipulatorKernel",
    "NativeBaseTracking",
    "TrackingController",
    "kernel_loop",
    "kernel_route",
    "numpy_ddot",
    "numpy_gemv",
]

#: Where the general loop's steps run: the base's (or the mobile manipulator's) tracking loop in the kernel, the
#: plant's step in the kernel after each Python controller call, or all in Python.
KernelRoute = Literal["kernel_tracking", "kernel_step", "python"]


@runtime_checkable
class TrackingController(Protocol):
    """A base controller a kernel can run (:class:`mmpc.control.base_tracking.IOTracking`)."""

    def tracking_terms(self) -> TrackingTerms | None:
        """The controller as plain terms, or ``None`` when its Python methods must run."""
        ...


_GEMV = ctypes.CFUNCTYPE(
    None,
    *(ctypes.c_int,) * 2,
    *(ctypes.c_int64,) * 2,
    ctypes.c_double,
    ctypes.c_void_p,
    ctypes.c_int64,
    ctypes.c_void_p,
    ctypes.c_int64,
    ctypes.c_double,
    ctypes.c_void_p,
    ctypes.c_int64,
)


_DDOT = ctypes.CFUNCTYPE(ctypes.c_double, *(ctypes.c_int64, ctypes.c_void_p) * 2, ctypes.c_int64)


def _numpy_blas(symbol: str, same: Any) -> int | None:
    """The address of ``symbol`` in the OpenBLAS numpy is linked with (numpy.libs), if ``same`` (a check of it
    against numpy's own arithmetic) holds; else ``None``."""
    try:
        maps = open("/proc/self/maps").read()
    except OSError:
        return None
    for path in sorted(set(re.findall(r"(/\S*numpy\.libs/\S*openblas\S*\.so\S*)", maps))):
        try:
            address = ctypes.cast(getattr(ctypes.CDLL(path), symbol), ctypes.c_void_p).value
        except (OSError, AttributeError):
            continue
        if address is not None and same(address):
            return address
    return None


@functools.cache
def numpy_gemv() -> int | None:
    """The address of ``cblas_dgemv`` in the BLAS numpy is linked with (its OpenBLAS, 64-bit integers), or ``None``:
    none found, or its products differ from numpy's own ``S @ x`` and ``S.T @ x`` on random matrices of the
    sizes the kernel uses (a numpy that does not hand them to that BLAS)."""
    return _numpy_blas("scipy_cblas_dgemv64_", lambda address: _same_as_numpy(_GEMV(address)))


@functools.cache
def numpy_ddot() -> int | None:
    """The address of ``cblas_ddot`` in numpy's OpenBLAS (64-bit integers), or ``None``: none found, or
    ``sqrt(0.0 + ddot(x, x))`` differs from ``np.linalg.norm(x)`` (numpy's ``sqrt(x.dot(x))``) on random vectors of
    two entries, the size of the mobile manipulator's phase test."""
    return _numpy_blas("scipy_cblas_ddot64_", lambda address: _same_norm(_DDOT(address)))


def _same_norm(ddot: Any) -> bool:
    rng = np.random.default_rng(11)
    for _ in range(200):
        x = rng.normal(size=2) * 10.0 ** rng.integers(-6, 3, 2)
        if float(np.sqrt(0.0 + ddot(2, x.ctypes.data, 1, x.ctypes.data, 1))) != float(np.linalg.norm(x)):
            return False
    return True


def _same_as_numpy(gemv: Any) -> bool:
    rng = np.random.default_rng(7)
    for rows, cols in ((5, 2), (11, 2), (11, 8), (17, 10), (6, 6), (7, 7)):  # square: the observer's (mm_robust.hpp)
        for _ in range(4):
            S = rng.normal(size=(rows, cols)) * 10.0 ** rng.integers(-3, 4, (rows, cols))
            x, h = rng.normal(size=cols), rng.normal(size=rows)
            y, g = np.empty(rows), np.empty(cols)
            gemv(101, 111, rows, cols, 1.0, S.ctypes.data, cols, x.ctypes.data, 1, 0.0, y.ctypes.data, 1)
            gemv(101, 112, rows, cols, 1.0, S.ctypes.data, cols, h.ctypes.data, 1, 0.0, g.ctypes.data, 1)
            if not (np.array_equal(y, S @ x) and np.array_equal(g, S.T @ h)):
                return False
    return True


@runtime_checkable
class MobileManipulatorKernel(Protocol):
    """A mobile-manipulator controller a kernel can run, its phase test included; the kernel stops at the switch's step
    for the controller's own call (:class:`mmpc.control.mobile_manipulator.MobileManipulatorController`)."""

    def kernel_terms(self) -> MobileManipulatorTerms | None:
        """The controller as plain terms, or ``None`` when its Python methods must run."""
        ...


def _address(x: np.ndarray) -> int:
    if not x.flags.c_contiguous:
        raise ValueError("the native kernel needs C-contiguous arrays")
    return int(x.ctypes.data)


class NativeBaseTracking:
    """One run of a base (or a mobile manipulator) and its controller in the kernel. Build it with :meth:`create`."""

    def __init__(self, args: BaseTrackArgs, keep: list[Any], plant: Any, mm: MobileManipulatorTerms | None) -> None:
        self.args, self.keep, self.plant, self.mm = args, keep, plant, mm

    @classmethod
    def create(cls, plant: object, controller: object, command: Any, stages: int | None) -> NativeBaseTracking | None:
        """The kernel's run, or ``None``: no kernel, no numpy BLAS symbol, an integrator without kernel code, noise or
        delay, or a plant or controller that does not offer its capability (the simulator's saturation is run)."""
        runs, limit = sim_limit(command)
        if stages not in (1, 4) or not runs or not isinstance(plant, NativeBasePlant):
            return None
        mm: MobileManipulatorTerms | None = None
        if isinstance(controller, MobileManipulatorKernel):
            mm = controller.kernel_terms()
            terms = None if mm is None else mm.base
        elif isinstance(controller, TrackingController):
            terms = controller.tracking_terms()
        else:
            return None
        step = plant.native_base_step()
        n_arm = 0 if mm is None else int(mm.arm_q.size)
        if step is None or terms is None or int(step.S.shape[1]) != 2 + n_arm:
            return None
        geometry = getattr(terms.base, "tracking_geometry", None)
        found = geometry() if callable(geometry) else None
        gemv = numpy_gemv()
        if found is None or gemv is None:
            return None
        c_step, (v0, v1, w0, w1, sr, sl, R, L) = found
        coupled = mm is not None and mm.arm_model is None  # the controller's model is the whole robot
        mc = 2 + n_arm if coupled else 2
        if int(c_step.S.shape[1]) != mc:
            return None
        ctrl = NativeRobot.create(terms.base.model)  # the controller's own copy (its data: RNEA's scratch)
        arm = None if mm is None or mm.arm_model is None else NativeRobot.create(mm.arm_model)
        if ctrl is None or (mm is not None and not coupled and arm is None):
            return None
        x_ca, y_ca, px, py = terms.point
        start, goal, duration, quintic = terms.line
        geo = np.array([v0, v1, w0, w1, x_ca, y_ca, px, py, sr, sl, R, L], dtype=float)
        ref = np.array([*start, *goal, duration], dtype=float)
        gains = [np.ascontiguousarray(x, dtype=float).reshape(2) for x in (terms.kp, terms.kd, terms.ff)]
        args = BaseTrackArgs(
            plant=step.robot.handle,
            S=ptr(step.S),
            u=ptr(step.u),
            m=2 + n_arm,
            mc=mc,
            yaw_q=step.yaw_q,
            stages=stages,
            feedforward=int(bool(terms.feedforward)),
            quintic=int(bool(quintic)),
            c_yaw_q=c_step.yaw_q,
            ctrl=ctrl.handle,
            cS=ptr(c_step.S),
            cu=ptr(c_step.u),
            geo=ptr(geo),
            kp=ptr(gains[0]),
            kd=ptr(gains[1]),
            ff=ptr(gains[2]),
            ref=ptr(ref),
            gemv=gemv,
        )
        keep: list[Any] = [step, c_step, ctrl, geo, ref, gains, arm, limit]
        if limit is not None:
            if limit.shape != (2 + n_arm,):
                return None
            args.rb.sim_limit = ptr(limit)
        if mm is not None:
            arm_gains = [
                np.ascontiguousarray(x, dtype=float).reshape(n_arm)
                for x in (mm.arm_law.kp, mm.arm_law.kd, mm.arm_law.ff)
            ]
            maps = [np.ascontiguousarray(x, dtype=np.int32) for x in (mm.arm_q, mm.map_src, mm.map_dst)]
            ddot = numpy_ddot()
            if mm.q_base.dtype != np.float64 or not mm.q_base.flags.c_contiguous or ddot is None:
                return None
            switch = np.ascontiguousarray(mm.switch, dtype=float).reshape(5)
            args.sw, args.ddot = ptr(switch), ddot
            args.n_arm, args.n_map, args.t_stop = n_arm, int(maps[1].size), float(mm.ref_end)
            args.coupled, args.arm = int(coupled), None if arm is None else arm.handle
            args.arm_q, args.map_src, args.map_dst = (_address(x) for x in maps)
            args.q_base = ptr(mm.q_base)
            args.arm_kp, args.arm_kd, args.arm_ff = (ptr(x) for x in arm_gains)
            keep += [arm_gains, maps, switch]
            if mm.robust is not None:
                held = robust_args(args.rb, mm.robust, n_arm)
                if held is None:
                    return None
                keep += held
        return cls(args, keep, plant, mm)

    def run(
        self,
        controller: Any,
        q0: np.ndarray,
        w0: np.ndarray,
        settings: SimSettings,
        recording: tuple[RecordBuffers, tuple[str, ...], dict[str, Any]],
        bar: Progress | None,
        command: Any,
    ) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        """The general loop of :func:`mmpc.sim.simulate`; returns (samples, q, w at the end, the held torque)."""
        buf, phase_names, meta = recording
        a, mm = self.args, self.mm
        nu = 2 if mm is None else 2 + int(mm.arm_q.size)
        q, w, tau = np.array(q0, dtype=float), np.array(w0, dtype=float), np.zeros(nu)
        names = ("y", "y_ref", "v_ref", "a_cmd")
        base_ctrl = controller if mm is None else controller.base
        outs = [getattr(base_ctrl, name) for name in names]
        recorded = [getattr(controller, name) for name in names]
        n_out = int(recorded[0].size)
        for x, n in [*((x, 2) for x in outs), *((x, n_out) for x in recorded)]:
            if x.dtype != np.float64 or x.shape != (n,) or not x.flags.c_contiguous:
                raise RuntimeError("the controller's outputs must be float64 arrays of their fixed sizes")
        a.rec_every, a.every, a.dt = settings.record_every, settings.control_every, settings.dt
        a.max_speed = settings.max_speed
        a.q, a.eta, a.tau = ptr(q), ptr(w), ptr(tau)
        a.y, a.y_ref, a.v_ref, a.a_cmd = (ptr(x) for x in outs)
        a.o_y, a.o_y_ref, a.o_v_ref, a.o_a_cmd = (ptr(x) for x in recorded)
        a.n_out = n_out
        for name in ("t", "q", "w", "a", "tau", "y", "y_ref", "v_ref", "a_cmd"):
            setattr(a, f"rec_{name}", ptr(getattr(buf, name)))
        a.rec_phase = _address(buf.phase) if mm is not None else None
        a.k = 0
        fn = self.keep[2].lib.mmpc_base_track_run
        a_ref = ctypes.byref(a)
        n_steps, i0 = settings.n_steps, 0
        chunk = n_steps if bar is None else CHUNK
        while i0 < n_steps:
            if mm is not None:
                a.phase = int(controller.phase)
                a.arm_goal = ptr(np.ascontiguousarray(controller.arm_goal, dtype=float))
                self.keep.append(controller.arm_goal)
                since = controller._within_since  # the phase test's dwell, carried between the kernel and Python
                a.within_since = math.nan if since is None else float(since)
                carry_in(a.rb, mm.robust)  # the robust laws' previous times (their arrays are shared)
            a.i0, a.n_steps = i0, min(chunk, n_steps - i0)
            done = fn(a_ref)
            if mm is not None:
                controller._within_since = None if math.isnan(a.within_since) else float(a.within_since)
                carry_out(a.rb, mm.robust)
            if a.bad >= 0 and a.status == 4:  # the switch: the controller's own call at that step re-plans the arm
                if bar is not None:
                    bar.update(done)
                i0 = self._python_steps(controller, int(a.bad), q, w, tau, settings, recording, bar, command)
                continue
            if a.bad >= 0:
                k, i = int(a.k), int(a.bad)
                if a.status == 3:
                    raise command.guard.problem(i * settings.dt, tau.copy())
                if a.status == 2:
                    src = self.plant.robot.source.source
                    raise SingularityError(f"{src}: reduced inertia M̄ is not positive definite (Cholesky failed)")
                message = divergence_message(i * settings.dt + settings.dt, w, settings.max_speed, k)
                raise DivergenceError(message, buf.recording(k, phase_names, meta))
            i0 += done
            if bar is not None:
                bar.update(done)
        return int(a.k), q, w, tau.copy()

    def _python_steps(
        self,
        controller: Any,
        i: int,
        q: np.ndarray,
        w: np.ndarray,
        tau: np.ndarray,
        settings: SimSettings,
        recording: tuple[RecordBuffers, tuple[str, ...], dict[str, Any]],
        bar: Progress | None,
        command: Any,
    ) -> int:
        """The general loop's steps in Python (the controller's own call, the plant's kernel step) from step ``i`` (the
        switch's, where the kernel stopped) while the controller is in its first phase or tracks an arm trajectory;
        the state, torque and sample count left where the kernel resumes. Returns the next step."""
        buf, phase_names, meta = recording
        a, st = self.args, settings
        dt, every, rec_every, max_speed = st.dt, st.control_every, st.record_every, st.max_speed
        rk4 = a.stages == 4
        k = int(a.k)
        held = tau.copy()
        qi, wi = q.copy(), w.copy()
        # the first phase, and an arm phase that tracks a trajectory (the kernel's arm law holds a set point only)
        while i < st.n_steps and (controller.phase == 0 or getattr(controller, "tracks_arm_trajectory", False)):
            if i % every == 0:
                held = command(i * dt, qi, wi)  # the controller's call, the simulator's saturation
            q_next, w_next, dw = self.plant.native_step(qi, wi, held, dt, rk4)
            if i % rec_every == 0:
                buf.t[k] = i * dt
                buf.q[k], buf.w[k], buf.a[k], buf.tau[k] = qi, wi, dw, held
                buf.controller_row(k, controller)
                k += 1
            if not (np.abs(w_next).max() <= max_speed) or not np.isfinite(q_next).all():
                message = divergence_message(i * dt + dt, w_next, max_speed, k)
                raise DivergenceError(message, buf.recording(k, phase_names, meta))
            qi, wi = q_next, w_next
            i += 1
            if bar is not None:
                bar.update(1)
        q[:], w[:], tau[:] = qi, wi, held
        a.k = k
        return i


def kernel_route(plant: object, controller: Any, command: Any, stages: int | None) -> KernelRoute:
    """Which of :func:`kernel_loop`'s paths the general loop takes (the same tests, nothing run)."""
    if NativeBaseTracking.create(plant, controller, command, stages) is not None:
        return "kernel_tracking"
    return "kernel_step" if NativePlantStep.create(plant, stages) is not None else "python"


def kernel_loop(plant: object, controller: Any, command: Any, stages: int | None) -> Any:
    """What runs the general loop of :func:`mmpc.sim.simulate` in the kernel, or ``None`` (the Python loop): the
    base's tracking loop when both offer it, else the plant's step (:class:`~mmpc.sim.native_general.
    NativePlantStep`). Called as ``run(q, w, settings, recording, bar)``."""
    tracking = NativeBaseTracking.create(plant, controller, command, stages)
    if tracking is not None:
        return functools.partial(_run_tracking, tracking, controller, command)
    stepper = NativePlantStep.create(plant, stages)
    if stepper is not None:
        return functools.partial(_run_step, stepper, controller, command)
    return None


Recorded = tuple[RecordBuffers, tuple[str, ...], dict[str, Any]]
Outcome = tuple[int, np.ndarray, np.ndarray, np.ndarray]


def _run_tracking(
    tracking: NativeBaseTracking,
    controller: Any,
    command: Any,
    q: np.ndarray,
    w: np.ndarray,
    settings: SimSettings,
    recording: Recorded,
    bar: Progress | None,
) -> Outcome:
    return tracking.run(controller, q, w, settings, recording, bar, command)


def _run_step(
    stepper: NativePlantStep,
    controller: Any,
    command: Any,
    q: np.ndarray,
    w: np.ndarray,
    settings: SimSettings,
    recording: Recorded,
    bar: Progress | None,
) -> Outcome:
    return stepper.run(controller, command, q, w, settings, recording, bar)
