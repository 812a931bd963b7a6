"""Simulink's ``ode45`` (Dormand–Prince with MATLAB's step control): how the thesis integrated its tables."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["simulink_ode45"]

_C = (1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0)
_A = (
    (1 / 5,),
    (3 / 40, 9 / 40),
    (44 / 45, -56 / 15, 32 / 9),
    (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
    (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
    (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84),
)
_E = np.array([71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])


def simulink_ode45(
    f: Callable[[float, np.ndarray], np.ndarray],
    t_end: float,
    x0: np.ndarray,
    rtol: float = 1e-6,
    atol: float = 1e-6,
    max_step: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Output points (t, X) of a Dormand–Prince integration with the step control of MATLAB's ``ode45``.

    Initial step :math:`1/\\|f_0 / \\max(|x_0|, a/r)\\|_\\infty \\cdot 0.8 r^{1/5}` (capped by ``max_step``),
    error :math:`h \\|E f / \\max(|x|, |x_{new}|, a_i/r)\\|_\\infty \\le r`, growth ≤ 5×, shrink ≥ 0.1× after a
    first rejection and 0.5× after the next, no growth after a rejection. Simulink's "auto" absolute tolerance
    raises :math:`a_i` to r × the largest |x_i| seen so far. Default max step: Simulink's t_end/50. One output
    per accepted step (refine factor 1). Used only to show how the thesis sampled its tables.
    """
    hmax = t_end / 50 if max_step is None else max_step
    t, x = 0.0, np.asarray(x0, float).copy()
    k = np.zeros((7, x.size))
    k[0] = f(t, x)
    seen = np.abs(x)
    h = min(hmax, t_end)
    rh = np.max(np.abs(k[0]) / np.maximum(np.abs(x), atol / rtol)) / (0.8 * rtol**0.2)
    if h * rh > 1:
        h = 1 / rh
    ts, xs = [t], [x.copy()]
    while t < t_end:
        h = min(hmax, h)
        if 1.1 * h >= t_end - t:
            h = t_end - t
        failed = False
        while True:
            for i in range(5):
                k[i + 1] = f(t + _C[i] * h, x + h * (np.asarray(_A[i]) @ k[: i + 1]))
            x_new = x + h * (np.asarray(_A[5]) @ k[:6])
            k[6] = f(t + h, x_new)
            weight = np.maximum(np.maximum(np.abs(x), np.abs(x_new)), np.maximum(atol / rtol, seen))
            err = h * np.max(np.abs(_E @ k) / weight)
            if err <= rtol:
                break
            h = max(16 * np.spacing(t), h * max(0.1, 0.8 * (rtol / err) ** 0.2) if not failed else 0.5 * h)
            failed = True
        t, x = t + h, x_new
        k[0] = k[6]
        seen = np.maximum(seen, np.abs(x))
        ts.append(t)
        xs.append(x.copy())
        if not failed:
            grow = 1.25 * (err / rtol) ** 0.2
            h = h / grow if grow > 0.2 else 5 * h
    return np.array(ts), np.array(xs)
