r"""The arm's set-point swing as the closed loop runs it: the path a PD (computed-torque) step takes, to check it.

An arm driven to a set point g by a computed torque whose outer law is a_cmd = kp e + kd ė (e = g − q; the
thesis's arm phase, eq. 2.76, and the whole-body mode's reach) obeys, on its model, per joint

.. math::

    \ddot e_i + k_{d,i} \dot e_i + k_{p,i} e_i = 0, \qquad e_i(0) = g_i - q_i(0),\ \dot e_i(0) = 0

(the arm at rest when it starts): each joint's error decays by its own second-order response, so with different
gains per joint the swing is *not* the straight joint-space segment from the start to the goal. :func:`pd_step_path`
gives that swing, x_{k+1} = Φ x_k with Φ = expm([[0, 1], [−kp, −kd]] dt) per joint (exact for the linear
system), sampled so that two kept samples differ by at most ``resolution`` [rad] in every joint, until every
joint is within ``resolution`` / 10 of the goal (and its rate within that per second); the goal itself is the
last sample. The planners check those configurations (:mod:`mmpc.app.tasks.scene_plan`): what is checked is what
the closed loop runs, up to the controller's model error (a decoupled controller ignores the base's reaction;
saturation is not modelled).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.linalg import expm

from mmpc.errors import ParameterError
from mmpc.validate import positive

__all__ = ["SwingPath", "pd_step_path"]


@dataclass(frozen=True)
class SwingPath:
    """A predicted set-point swing: times ``t`` (k,) [s] from the step, configurations ``q`` (k, n) [rad]."""

    t: np.ndarray
    q: np.ndarray


def pd_step_path(
    start: npt.ArrayLike,
    goal: npt.ArrayLike,
    kp: npt.ArrayLike,
    kd: npt.ArrayLike,
    resolution: float = 0.01,
    dt: float = 1e-3,
    t_max: float = 60.0,
) -> SwingPath:
    """The closed loop's swing from rest at ``start`` to the set point ``goal`` under per-joint gains ``kp``
    [1/s²], ``kd`` [1/s] (module docstring), sampled at ``resolution`` [rad] on a grid of ``dt`` [s].

    Raises:
        ParameterError: mismatched sizes, gains <= 0 (an unstable or undamped loop never settles), or not within
            ``resolution`` / 10 of the goal by ``t_max`` [s].
    """
    q0, g = np.asarray(start, dtype=float).ravel(), np.asarray(goal, dtype=float).ravel()
    p, d = (
        np.broadcast_to(np.asarray(kp, dtype=float), q0.shape),
        np.broadcast_to(np.asarray(kd, dtype=float), q0.shape),
    )
    if g.shape != q0.shape:
        raise ParameterError(f"pd_step_path: start has {q0.size} joints, goal {g.size}")
    if np.any(p <= 0.0) or np.any(d <= 0.0):
        raise ParameterError("pd_step_path: kp and kd must be > 0 (a stable, damped loop)")
    positive("resolution", resolution)
    positive("dt", dt)
    phi = np.array([expm(np.array([[0.0, 1.0], [-pi, -di]]) * dt) for pi, di in zip(p, d, strict=True)])
    e, ed = q0 - g, np.zeros_like(q0)  # q - g and its rate
    ts, qs = [0.0], [q0.copy()]
    last, prev, t_prev = q0.copy(), q0.copy(), 0.0
    tol = resolution / 10.0
    for k in range(1, int(np.ceil(t_max / dt)) + 1):
        e, ed = phi[:, 0, 0] * e + phi[:, 0, 1] * ed, phi[:, 1, 0] * e + phi[:, 1, 1] * ed
        q = g + e
        if np.max(np.abs(q - last)) > resolution:  # keep the previous grid point: within resolution of the last
            if np.max(np.abs(q - prev)) > resolution:
                raise ParameterError(f"pd_step_path: a step of dt = {dt:g} s moves more than {resolution:g} rad")
            ts.append(t_prev)
            qs.append(prev)
            last = prev
        prev, t_prev = q, k * dt
        if np.max(np.abs(e)) <= tol and np.max(np.abs(ed)) <= tol:
            if np.max(np.abs(g - last)) > resolution:
                ts.append(t_prev)
                qs.append(q)
            ts.append(t_prev)
            qs.append(g.copy())
            return SwingPath(np.array(ts), np.array(qs))
    raise ParameterError(f"pd_step_path: not within {tol:g} rad of the goal after {t_max:g} s")
