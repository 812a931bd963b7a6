r"""An exciting joint reference for identification and adaptation: a windowed finite Fourier series.

    q_ref(t) = q0 + s(t/T) (q_goal − q0) + w(t) Σ_{k=1..H} (A_j / H) sin(k ω t + φ_jk),     0 <= t <= T,

with s the quintic smoothstep (:class:`~mmpc.plan.StraightLine`'s ``"quintic"`` profile), the window
w(t) = sin⁴(π t / T) (zero with its first two derivatives at both ends, so the reference starts at rest at q0 and
ends at rest at q_goal with zero acceleration), ω = 2π / ``period`` and the phases φ_jk = 2π frac((j H + k) φ_g)
with φ_g the golden ratio's fractional part (deterministic, spread so that no two joints move in phase);
|offset_j| <= A_j.
Velocity and acceleration are the exact derivatives (tests/test_adaptive.py checks them by finite differences).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from mmpc.errors import ParameterError
from mmpc.plan.trajectory import ClampedReference

__all__ = ["FourierExcitation"]

_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


class FourierExcitation(ClampedReference):
    """The windowed Fourier-series reference of the module docstring (a :class:`~mmpc.plan.Reference`).

    Args:
        q0: start [rad] (nq == nv joints).
        q_goal: end [rad].
        duration: T [s], > 0: the excitation's length; at rest at q_goal afterwards.
        amplitude: A_j [rad] per joint (scalar or vector), >= 0.
        period: the fundamental's period [s], > 0.
        harmonics: H >= 1.
    """

    def __init__(
        self,
        q0: npt.ArrayLike,
        q_goal: npt.ArrayLike,
        duration: float,
        amplitude: float | npt.ArrayLike,
        period: float,
        harmonics: int = 3,
    ) -> None:
        start = np.asarray(q0, dtype=float).reshape(-1)
        goal = np.asarray(q_goal, dtype=float).reshape(-1)
        if goal.size != start.size or not (np.all(np.isfinite(start)) and np.all(np.isfinite(goal))):
            raise ParameterError(f"q0 and q_goal must be finite and of one size (got {start.size}, {goal.size})")
        if not (math.isfinite(duration) and duration > 0):
            raise ParameterError(f"excitation duration = {duration!r} [s] must be > 0")
        if not (math.isfinite(period) and period > 0):
            raise ParameterError(f"excitation_period = {period!r} [s] must be > 0")
        if isinstance(harmonics, bool) or not (isinstance(harmonics, int) and harmonics >= 1):
            raise ParameterError(f"excitation_harmonics = {harmonics!r} must be an integer >= 1")
        amp = np.broadcast_to(np.asarray(amplitude, dtype=float), start.shape).copy()
        if not (np.all(np.isfinite(amp)) and np.all(amp >= 0)):
            raise ParameterError(f"excitation_amplitude = {amp.tolist()} [rad] must be finite and >= 0")
        super().__init__(start, goal, duration)
        self.amplitude, self.period, self.harmonics = amp, float(period), harmonics
        n = start.size
        k = np.arange(1, harmonics + 1)
        self._omega = 2.0 * math.pi / self.period * k  # (H,)
        j = np.arange(n)[:, None]
        self._phase = 2.0 * math.pi * np.mod((j * harmonics + k[None, :]) * _GOLDEN, 1.0)  # (n, H)
        self._coef = amp[:, None] / harmonics  # (n, H)

    def _inside(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        T = self._duration
        tau = ts / T
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
        ds = 30.0 * tau**2 * (1.0 - tau) ** 2 / T
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / T**2
        c = math.pi / T
        u, du = np.sin(c * ts), np.cos(c * ts)
        w = u**4
        dw = 4.0 * c * u**3 * du
        ddw = c * c * (12.0 * u**2 * du**2 - 4.0 * u**4)
        arg = ts[:, None, None] * self._omega[None, None, :] + self._phase[None, :, :]  # (N, n, H)
        f = (self._coef * np.sin(arg)).sum(-1)
        df = (self._coef * self._omega * np.cos(arg)).sum(-1)
        ddf = -(self._coef * self._omega**2 * np.sin(arg)).sum(-1)
        delta = self._goal - self._start
        pos = self._start + s[:, None] * delta + w[:, None] * f
        vel = ds[:, None] * delta + dw[:, None] * f + w[:, None] * df
        acc = dds[:, None] * delta + ddw[:, None] * f + 2.0 * dw[:, None] * df + w[:, None] * ddf
        return pos, vel, acc
