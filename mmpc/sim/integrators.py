"""Fixed-step integrators on the configuration manifold.

The state is a configuration ``q`` (size nq) and a velocity-like vector ``w``. A plant supplies
``f(q, w) -> (dq, dw)`` where ``dq`` is the configuration rate in the tangent space (size nv; ``dq = w`` for
an arm, ``dq = S(q) w`` for a nonholonomic base whose ``w`` are the wheel rates, thesis eq. 3.21) and ``dw``
the time derivative of ``w``. Configurations are advanced with ``integrate(q, dq * dt)`` (``pin.integrate``)
so that the same code is right when nq != nv.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Rates = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
Integrate = Callable[[np.ndarray, np.ndarray], np.ndarray]

INTEGRATORS = ("rk4", "semi_implicit_euler")


def rk4_step(q: np.ndarray, w: np.ndarray, dt: float, f: Rates, integrate: Integrate) -> tuple[np.ndarray, np.ndarray]:
    """One classical Runge-Kutta 4 step of size ``dt`` [s], stages placed with ``integrate``.

    The stages are evaluated at q ⊕ (c dt dq_prev), which reduces to textbook RK4 when nq == nv and is
    4th-order accurate on the joint manifolds Pinocchio uses (the increments stay in one chart at q).
    """
    q_next, w_next, _ = rk4_step_rate(q, w, dt, f, integrate)
    return q_next, w_next


def rk4_step_rate(
    q: np.ndarray, w: np.ndarray, dt: float, f: Rates, integrate: Integrate
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`rk4_step` that also returns ẇ at the start of the step (the recorded acceleration)."""
    dq1, dw1 = f(q, w)
    h2 = 0.5 * dt
    dq2, dw2 = f(integrate(q, h2 * dq1), w + h2 * dw1)
    dq3, dw3 = f(integrate(q, h2 * dq2), w + h2 * dw2)
    dq4, dw4 = f(integrate(q, dt * dq3), w + dt * dw3)
    s = dt / 6.0
    q_next = integrate(q, s * (dq1 + 2.0 * dq2 + 2.0 * dq3 + dq4))
    w_next = w + s * (dw1 + 2.0 * dw2 + 2.0 * dw3 + dw4)
    return q_next, w_next, dw1


def semi_implicit_euler_step(
    q: np.ndarray,
    w: np.ndarray,
    dt: float,
    f: Rates,
    integrate: Integrate,
    tangent: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Symplectic (semi-implicit) Euler: w⁺ = w + dt ẇ(q, w), q⁺ = q ⊕ dt q̇(q, w⁺).

    ``tangent(q, w)`` maps ``w`` to the configuration rate; default: identity (arms, where w = v).
    """
    q_next, w_next, _ = semi_implicit_euler_step_rate(q, w, dt, f, integrate, tangent)
    return q_next, w_next


def semi_implicit_euler_step_rate(
    q: np.ndarray,
    w: np.ndarray,
    dt: float,
    f: Rates,
    integrate: Integrate,
    tangent: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`semi_implicit_euler_step` that also returns ẇ at the start of the step."""
    _, dw = f(q, w)
    w_next = w + dt * dw
    dq = w_next if tangent is None else tangent(q, w_next)
    return integrate(q, dt * dq), w_next, dw
