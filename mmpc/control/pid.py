"""Independent-joint PID without dynamics compensation (the thesis's literature baseline, section 1.1.1).

    tau_i = Kp_i e_i + Ki_i ∫ e_i dt + Kd_i ė_i,   e = q_ref − q

Each joint is treated as a SISO system; gravity and coupling are left to the feedback. The integral is
accumulated with the time between calls (the controller period), and clamped to ``integral_limit`` [rad s]
(anti-windup) when one is given.
"""

from __future__ import annotations

import numpy as np

from mmpc.control.laws import per_output
from mmpc.errors import ParameterError
from mmpc.plan.trajectory import Reference

__all__ = ["PID"]


class PID:
    """Independent-joint PID: ``kp`` [N m/rad], ``ki`` [N m/(rad s)], ``kd`` [N m s/rad] per joint."""

    def __init__(
        self,
        kp: float | np.ndarray,
        ki: float | np.ndarray,
        kd: float | np.ndarray,
        reference: Reference,
        n: int,
        integral_limit: float | None = None,
    ) -> None:
        self.kp, self.ki, self.kd = per_output("kp", kp, n), per_output("ki", ki, n), per_output("kd", kd, n)
        if np.any(self.kp < 0) or np.any(self.ki < 0) or np.any(self.kd < 0):
            raise ParameterError("PID gains kp, ki, kd must be >= 0")
        if integral_limit is not None and not integral_limit > 0:
            raise ParameterError(f"integral_limit = {integral_limit} must be > 0")
        self.reference = reference
        self.integral_limit = integral_limit
        self._integral = np.zeros(n)
        self._t_prev: float | None = None
        self.y = np.zeros(n)
        self.y_ref = np.zeros(n)
        self.v_ref = np.zeros(n)

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        self._integral[:] = 0.0
        self._t_prev = None

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        ref = self.reference.sample(t)
        e = ref.pos - q
        if self._t_prev is not None:
            self._integral += (t - self._t_prev) * e
            if self.integral_limit is not None:
                np.clip(self._integral, -self.integral_limit, self.integral_limit, out=self._integral)
        self._t_prev = t
        self.y[:] = q
        self.y_ref[:] = ref.pos
        self.v_ref[:] = ref.vel
        return self.kp * e + self.ki * self._integral + self.kd * (ref.vel - v)
