"""The general loop with the plant's step in the native kernel: any Python controller, the rest in one call per step.

:func:`mmpc.sim.simulate` runs a controller that offers no fused form (a researcher's own, a base's or a mobile
manipulator's) in its general loop: per step the controller's call (at control instants), the plant's integration
step, the recording row and the divergence test. When the plant offers its dynamics to the kernel — an arm's
:class:`NativeArmPlant` dynamics (:class:`~mmpc.sim.ArmPlant`, any nq, whose robot keeps ``Robot.integrate``),
or a base's :class:`NativeBasePlant` step (:class:`mmpc.base.DiffDriveModel`) — everything after the controller's
call is one kernel call (mmpc/native/plant_step.hpp, ``mmpc_plant_step``): the integrator of
:mod:`mmpc.sim.integrators` in its order on Pinocchio's ABA (or the base's step of
:meth:`~mmpc.base.DiffDriveModel.native_step`), the rows of the recording and the divergence test. The recording
equals the Python general loop's bit for bit (tests/test_native_general.py).

The controller is handed the state as rows of one preallocated array (the recording's own rows when every step is
recorded), each written once and never again, so a controller that keeps the arrays it was given sees them
unchanged, as with the fresh arrays of the Python loop. The controller boundary is guarded as in the Python loop:
exceptions, the first output in full, later ones for shape, and finiteness (checked by the kernel).
"""

from __future__ import annotations

import ctypes
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from mmpc.errors import DivergenceError, MmpcError
from mmpc.native import BaseStep, NativeRobot, PlantStepArgs, ptr
from mmpc.robot import Robot
from mmpc.sim.buffers import Progress, RecordBuffers, divergence_message
from mmpc.sim.plant import ArmDynamics
from mmpc.sim.settings import SimSettings

if TYPE_CHECKING:
    from mmpc.control.protocol import Controller

__all__ = ["CHUNK", "NativeArmPlant", "NativeBasePlant", "NativePlantStep"]

#: Steps per state array when not every step is recorded (the states then live outside the recording).
CHUNK = 4096


@runtime_checkable
class NativeArmPlant(Protocol):
    """An arm plant whose rates are q̈ = ABA(q, v, tau), w = v, for any nq (:class:`~mmpc.sim.ArmPlant`)."""

    def arm_dynamics(self) -> ArmDynamics | None:
        """The plant as plain terms, or ``None`` when its own Python rates must run."""
        ...


@runtime_checkable
class NativeBasePlant(Protocol):
    """A base plant whose integration step the kernel runs (:class:`mmpc.base.DiffDriveModel`)."""

    def native_base_step(self) -> BaseStep | None:
        """The kernel's step of this plant, or ``None`` when the plant's own Python rates must run."""
        ...


class NativePlantStep:
    """The kernel's step of one plant for the general loop. Build it with :meth:`create`."""

    def __init__(self, plant: Any, robot: NativeRobot, base: BaseStep | None, nw: int, stages: int) -> None:
        self.plant, self.robot, self.base, self.nw, self.stages = plant, robot, base, nw, stages
        self.nq = robot.nq

    @classmethod
    def create(cls, plant: object, stages: int | None) -> NativePlantStep | None:
        """The kernel's step of ``plant``, or ``None``: the integrator has no kernel code (``stages`` not 1 or 4), the
        kernel is not built, or the plant offers neither capability (a subclass of ArmPlant that overrides
        ``rates`` or ``tangent``, a robot whose ``integrate`` is overridden, a base whose rates are overridden)."""
        if stages not in (1, 4):
            return None
        if isinstance(plant, NativeArmPlant):
            dynamics = plant.arm_dynamics()
            robot = getattr(plant, "robot", None)
            if dynamics is None or not isinstance(robot, Robot) or type(robot).integrate is not Robot.integrate:
                return None
            if dynamics.model is not robot.model:
                return None
            native = NativeRobot.create(dynamics.model)
            return None if native is None else cls(plant, native, None, native.nv, stages)
        if isinstance(plant, NativeBasePlant):
            step = plant.native_base_step()
            if step is None:
                return None
            return cls(plant, step.robot, step, int(step.S.shape[1]), stages)
        return None

    def run(
        self,
        controller: Controller,
        command: Any,
        q0: np.ndarray,
        w0: np.ndarray,
        settings: SimSettings,
        recording: tuple[RecordBuffers, tuple[str, ...], dict[str, Any]],
        bar: Progress | None,
    ) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        """The general loop of :func:`mmpc.sim.simulate` (``command``: its controller call with noise, saturation
        and delay); returns (samples recorded, q, w at the end, the torque held over the last step)."""
        buf, phase_names, meta = recording
        n_steps, dt, every, rec_every = settings.n_steps, settings.dt, settings.control_every, settings.record_every
        nq, nw, max_speed = self.nq, self.nw, settings.max_speed
        tb = np.zeros(nw)
        base = self.base
        args = PlantStepArgs(
            robot=self.robot.handle,
            m=nw,
            stages=self.stages,
            rec_every=rec_every,
            dt=dt,
            max_speed=max_speed,
            r=0,
            i=0,
            k=0,
            **{name: ptr(x) for name, x in (("tau", tb), ("rec_a", buf.a), ("rec_tau", buf.tau))},
        )
        if base is not None:
            args.S, args.u, args.yaw_q = ptr(base.S), ptr(base.u), base.yaw_q
        whole = rec_every == 1  # the states are the recording's rows
        if whole:
            Q, W = buf.q, buf.w
        else:
            Q, W = np.empty((CHUNK + 1, nq)), np.empty((CHUNK + 1, nw))
            args.rec_q, args.rec_w = ptr(buf.q), ptr(buf.w)
        Q[0], W[0] = q0, w0
        args.Q, args.W = ptr(Q), ptr(W)
        ref, fn = ctypes.byref(args), self.robot.lib.mmpc_plant_step
        call = controller if command.plain else None
        delayed = None if command.compute is None else command.compute.at  # sim.compute_delay: a late command
        guard = command.guard
        shape, ndarray, f64 = guard.shape, np.ndarray, np.dtype(float)
        outputs = buf.controller_row if buf.widths != (0, 0, 0, 0) or hasattr(controller, "phase") else None
        raw: object = None
        t_c = 0.0
        i0 = 0
        while i0 < n_steps:
            i1 = n_steps if whole else min(n_steps, i0 + CHUNK)
            r0 = i0 if whole else 0
            rows = zip(range(i0, i1), list(Q[r0 : r0 + i1 - i0]), list(W[r0 : r0 + i1 - i0]), strict=True)
            for i, q, w in rows:
                if i % every == 0:
                    t_c = i * dt
                    if call is None:
                        raw = tb[:] = command(t_c, q, w)
                    elif i == 0:
                        raw = tb[:] = guard(t_c, call, q, w)  # the first output, checked in full
                    else:
                        try:
                            raw = call(t_c, q, w)
                        except MmpcError:
                            raise
                        except Exception as exc:
                            raise guard.raised(t_c, exc) from exc
                        if raw.__class__ is ndarray and raw.shape == shape and raw.dtype is f64:
                            tb[:] = raw
                        else:
                            tb[:] = self._later(guard, t_c, raw)
                elif delayed is not None:  # between two control instants, as the Python loop does
                    raw = tb[:] = delayed(i * dt)
                rc = fn(ref)
                if rc:
                    if rc == 3:  # a NaN or inf torque
                        raise guard.problem(t_c, raw)
                    if rc == 2:  # M̄ not positive definite: the plant's own step says so, in its words
                        self.plant.native_step(q, w, tb, dt, args.stages == 4)
                        raise RuntimeError("the kernel's base step failed where the plant's own did not")
                    k = int(args.k)
                    if outputs is not None and i % rec_every == 0:
                        outputs(k - 1, controller)
                    buf.t[:k] = np.arange(0, k * rec_every, rec_every) * dt
                    r = int(args.r)
                    message = divergence_message(i * dt + dt, W[r + 1], max_speed, k)
                    raise DivergenceError(message, buf.recording(k, phase_names, meta))
                if outputs is not None and i % rec_every == 0:
                    outputs(i // rec_every, controller)
                if bar is not None and i % 1000 == 999:
                    bar.update(1000)
            i0 = i1
            if not whole and i0 < n_steps:  # a fresh array: rows handed to the controller are never rewritten
                Q2, W2 = np.empty_like(Q), np.empty_like(W)
                Q2[0], W2[0] = Q[CHUNK], W[CHUNK]
                Q, W = Q2, W2
                args.Q, args.W, args.r = ptr(Q), ptr(W), 0
        k = int(args.k)
        buf.t[:k] = np.arange(0, k * rec_every, rec_every) * dt
        r = int(args.r)
        return k, Q[r], W[r], tb.copy()

    @staticmethod
    def _later(guard: Any, t: float, raw: object) -> np.ndarray:
        """A later output that is not a float64 array of the torque's shape: converted and checked as the Python
        loop's guard does (finiteness: the kernel)."""
        try:
            tau = np.asarray(raw, dtype=float)
        except (TypeError, ValueError):
            raise guard.problem(t, raw) from None
        if tau.shape != guard.shape:
            raise guard.problem(t, raw)
        return tau
