"""The fused arm loop run by the native kernel (mmpc/native/kernel.cpp) instead of Python.

Same inputs and outputs as :meth:`mmpc.sim.fused_loop.FusedArm.run`: the kernel writes the recording rows
itself, stops at the first divergent step, and keeps the controller's held torque, ``a_cmd`` and ``y``
across calls, so the run is cut into chunks only to update a progress bar. Its arithmetic is the general
Python loop's, operation for operation, on Pinocchio's rnea/aba (regrouped to share their first sweep when the
controller's model is the plant's: mmpc/native/shared_pass.hpp), equal bit for bit (tests/test_native.py).
"""

from __future__ import annotations

import ctypes
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from mmpc.errors import DivergenceError
from mmpc.native import FusedArgs, NativeRobot, ptr
from mmpc.sim.buffers import Progress, RecordBuffers, divergence_message
from mmpc.sim.recording import Recording

if TYPE_CHECKING:
    from mmpc.sim.fused_loop import FusedArm

__all__ = ["CHUNK", "NativeArm"]

#: Steps per kernel call when a progress bar is shown.
CHUNK = 4096


class NativeArm:
    """The controller's and the plant's models copied into the kernel, for one fused run."""

    def __init__(self, ctrl: NativeRobot, plant: NativeRobot) -> None:
        self.ctrl, self.plant = ctrl, plant

    @classmethod
    def create(cls, fused: FusedArm) -> NativeArm | None:
        """``None`` when the kernel is unavailable, a model cannot be copied into it, or the integrator has no
        kernel code."""
        if fused.stages not in (1, 4):  # the kernel's schemes (mmpc.sim.integrators.Integrator.kernel_stages)
            return None
        ctrl = NativeRobot.create(fused.terms.model)
        if ctrl is None:
            return None
        model = fused.dynamics.model
        plant = ctrl if model is fused.terms.model else NativeRobot.create(model)
        return None if plant is None else cls(ctrl, plant)

    def run(
        self,
        fused: FusedArm,
        q: np.ndarray,
        w: np.ndarray,
        buf: RecordBuffers,
        bar: Progress | None,
        recording: Callable[[int], Recording],
        rng: np.random.Generator | None = None,
        queue: deque[np.ndarray] | None = None,
    ) -> int:
        """Simulate all steps into ``buf``; return the number of samples; leave the final state in ``fused``.

        Encoder noise: the draws of all control instants are taken from ``rng`` at once (the same numbers as one
        draw per instant). Delay: the commands not yet applied at the end are left in ``queue``.
        """
        st, n = fused.settings, fused.n
        controls = -(-st.n_steps // fused.every)  # control instants inside the run
        noise = None if rng is None or st.noise_std <= 0 else rng.normal(0.0, st.noise_std, (controls, n))
        cmds = np.empty((controls, n)) if st.delay_steps else None
        arrays: dict[str, np.ndarray | None] = {
            "kp": np.ascontiguousarray(fused.terms.kp, dtype=float),
            "kd": np.ascontiguousarray(fused.terms.kd, dtype=float),
            "q_goal": np.ascontiguousarray(fused.terms.q_goal, dtype=float),
            "lim": None if fused.lim is None else np.ascontiguousarray(fused.lim, dtype=float),
            "q": np.array(q, dtype=float),
            "v": np.array(w, dtype=float),
            "tau": np.zeros(n),
            "a_cmd": np.array(fused.terms.a_cmd, dtype=float).reshape(n),
            "y": np.array(fused.terms.y, dtype=float).reshape(n),
            "rec_t": buf.t,
            "rec_q": buf.q,
            "rec_w": buf.w,
            "rec_a": buf.a,
            "rec_tau": buf.tau,
            "rec_y": buf.y,
            "rec_a_cmd": buf.a_cmd,
            "noise": noise,
            "cmds": cmds,
        }
        state = {name: x for name in ("q", "v", "tau", "a_cmd", "y") if (x := arrays[name]) is not None}
        args = FusedArgs(
            ctrl=self.ctrl.handle,
            plant=self.plant.handle,
            k=0,
            stages=fused.stages,
            every=fused.every,
            rec_every=st.record_every,
            dt=st.dt,
            max_speed=st.max_speed,
            delay=st.delay_steps,
            **{name: ptr(x) for name, x in arrays.items()},
        )
        run = self.ctrl.lib.mmpc_fused_run
        n_steps = st.n_steps
        chunk = n_steps if bar is None else CHUNK
        i0 = 0
        while i0 < n_steps:
            args.i0, args.n_steps = i0, min(chunk, n_steps - i0)
            done = run(ctypes.byref(args))
            if args.bad >= 0:
                k = int(args.k)
                self._leave(fused, state, buf, k)
                message = divergence_message(args.bad * st.dt + st.dt, state["v"], st.max_speed, k)
                raise DivergenceError(message, recording(k))
            i0 += done
            if bar is not None:
                bar.update(done)
        k = int(args.k)
        self._leave(fused, state, buf, k)
        if cmds is not None and queue is not None:  # as the general loop's queue: the last `delay` commands
            queue.extend(row.copy() for row in cmds[max(0, controls - st.delay_steps) :])
        return k

    @staticmethod
    def _leave(fused: FusedArm, state: dict[str, np.ndarray], buf: RecordBuffers, k: int) -> None:
        """The set point into the recording; the state, torque and controller outputs where the run left them."""
        buf.y_ref[:k] = fused.terms.q_goal
        fused.q, fused.w, fused.tau = state["q"], state["v"], state["tau"]
        fused.terms.a_cmd[:] = state["a_cmd"]
        fused.terms.y[:] = state["y"]
