"""The robust mobile manipulator's laws in the kernel's tracking loop (mmpc.sim.native_base, mm_robust.hpp).

:meth:`mmpc.control.mobile_manipulator_robust.RobustMobileManipulatorController.kernel_terms` hands over the base's
integral action (ki, the band, the tracker's own ``z``), the arm's momentum observer (its gain and its own arrays
r, the integral, beta, tau_prev) and the torque limit. The kernel advances those arrays in place; the two previous
times (the tracker's and the observer's ``_t_prev``, ``None`` as NaN) are read into the kernel's arguments before
each of its calls and written back after, so that the Python steps between (the switch's call) continue the same
state, as the phase test's dwell is carried. The simulator's own saturation (``sim.tau_limit``, without noise or
delay) is the kernel's too: np.minimum(np.maximum(tau, -limit), limit) of the checked command.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mmpc.control.mobile_manipulator_robust import RobustTerms
from mmpc.native import NativeRobot, ptr

__all__ = ["carry_in", "carry_out", "robust_args", "sim_limit"]


def sim_limit(command: Any) -> tuple[bool, np.ndarray | None]:
    """Whether the kernel runs the simulator's command (the controller's output itself, or saturated only), and the
    limit (one per actuator) it saturates at, or ``None``."""
    if command.plain:
        return True, None
    if command.rng is not None or command.delay or command.compute is not None or command.lim is None:
        return False, None
    return True, np.ascontiguousarray(command.lim, dtype=float)


def _time(t: float | None) -> float:
    return math.nan if t is None else float(t)


def robust_args(rb: Any, robust: RobustTerms, n_arm: int) -> list[Any] | None:
    """Fill the kernel's ``RobustArgs`` ``rb`` from the controller's terms; returns what must outlive the run (the
    observer's copy of the arm model, the arrays), or ``None`` when the kernel cannot run them."""
    keep: list[Any] = []
    if robust.integral is not None:
        it = robust.integral
        rb.integral, rb.banded = 1, int(it.band is not None)
        rb.ki, rb.z = ptr(it.ki), ptr(it.z)
        rb.band = None if it.band is None else ptr(it.band)
        keep += [it.ki, it.band, it.z]
    obs = robust.observer
    if obs is not None:
        copy = NativeRobot.create(obs._model)  # the observer's own data, as in Python
        if copy is None:
            return None
        rb.n_obs, rb.obs = n_arm, copy.handle
        rb.gain, rb.r, rb.integ, rb.beta, rb.tau_prev = (
            ptr(x) for x in (obs.gain, obs.r, obs._integral, obs._beta, obs._tau_prev)
        )
        keep += [copy, obs]
    if robust.tau_limit is not None:
        if robust.tau_limit.shape != (2 + n_arm,):
            return None
        rb.tau_limit = ptr(robust.tau_limit)
        keep.append(robust.tau_limit)
    return keep


def carry_in(rb: Any, robust: RobustTerms | None) -> None:
    """The Python objects' previous times into the kernel's arguments (before a kernel call)."""
    if robust is None:
        return
    if robust.integral is not None:
        rb.z_t_prev = _time(robust.integral.owner._t_prev)
    if robust.observer is not None:
        rb.t_prev = _time(robust.observer._t_prev)


def carry_out(rb: Any, robust: RobustTerms | None) -> None:
    """The kernel's previous times back into the Python objects (after a kernel call)."""
    if robust is None:
        return
    if robust.integral is not None:
        robust.integral.owner._t_prev = None if math.isnan(rb.z_t_prev) else float(rb.z_t_prev)
    if robust.observer is not None:
        robust.observer._t_prev = None if math.isnan(rb.t_prev) else float(rb.t_prev)
