"""The batched loop's common case in the native kernel (mmpc/native/batch.hpp), for :mod:`mmpc.sim.batch`."""

from __future__ import annotations

import ctypes
from typing import TYPE_CHECKING

import numpy as np

from mmpc.robot import Robot
from mmpc.sim.integrators import integrator
from mmpc.sim.settings import SimSettings

if TYPE_CHECKING:
    from mmpc.sim.batch import BatchLoop

__all__ = ["native_run"]


#: The float64 arrays of ``BatchLoop`` the kernel reads or fills (BatchArgs fields of the same names).
_FLOAT_ARRAYS = (
    "q", "v", "kp", "kd", "goal", "tol", "ndir", "sum_e2", "sum_ed2", "beyond", "tau_min", "tau_max",
    "power_sum", "p_first", "p_last", "t_div",
)  # fmt: skip


def native_run(loop: BatchLoop, robot: Robot, settings: SimSettings, block: int) -> bool:
    """The common case in the native kernel (batch.hpp): a set point, the exact identity (the plant is the
    controller's model), a command every step, no torque limit. Fills ``loop``'s state and accumulators exactly as
    :meth:`BatchLoop.run` would (bit for bit); False when the case or the kernel is not there."""
    stages = integrator(settings.integrator).kernel_stages
    if loop.ref is not None or loop.lim is not None or not loop.matched or settings.control_every != 1:
        return False
    if stages not in (1, 4):  # the kernel's schemes
        return False
    batch = loop.q.shape[0]
    from mmpc import native

    copy = native.NativeRobot.create(robot.model)
    if copy is None:
        return False
    arrays = {name: np.ascontiguousarray(getattr(loop, name), dtype=float) for name in _FLOAT_ARRAYS}
    last_out = np.ascontiguousarray(loop.last_out, dtype=np.int64)
    diverged = np.ascontiguousarray(loop.diverged, dtype=np.bool_)
    args = native.BatchArgs(
        robot=copy.handle,
        batch=batch,
        n_steps=settings.n_steps,
        stages=stages,
        block=block,
        dt=settings.dt,
        max_speed=settings.max_speed,
        last_out=last_out.ctypes.data,
        diverged=diverged.ctypes.data,
        **{name: native.ptr(x) for name, x in arrays.items()},
    )
    copy.lib.mmpc_batch_setpoint(ctypes.byref(args))
    for name, x in arrays.items():
        setattr(loop, name, x)
    loop.last_out, loop.diverged = last_out, diverged
    loop.k0 = settings.n_steps + 1
    return True
