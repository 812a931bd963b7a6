"""Fixed-step integrators on the configuration manifold, each defined once, by name, in :data:`INTEGRATORS`.

The state is a configuration ``q`` (size nq) and a velocity-like vector ``w``. A plant supplies
``rates(q, w, tau) -> (dq, dw)`` where ``dq`` is the configuration rate in the tangent space (size nv; ``dq = w``
for an arm, ``dq = S(q) w`` for a nonholonomic base whose ``w`` are the wheel rates, thesis eq. 3.21) and ``dw``
the time derivative of ``w``. Configurations are advanced with ``integrate(q, dq * dt)`` (``pin.integrate``)
so that the same code is right when nq != nv.

Every closed loop (:func:`mmpc.sim.simulate`'s general loop, the fused arm loop in Python or in the native
kernel, :func:`mmpc.sim.simulate_batch` in Python or in the kernel) looks its scheme up with
:func:`integrator`: an unknown name is a :class:`~mmpc.errors.ParameterError` everywhere, and a scheme without
a ``kernel_stages`` runs in the general loop only.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from mmpc.errors import ParameterError

__all__ = [
    "INTEGRATORS",
    "Integrate",
    "Integrator",
    "PlantRates",
    "Rates",
    "StepRate",
    "Tangent",
    "integrator",
    "rk4",
    "rk4_step",
    "rk4_step_rate",
    "semi_implicit_euler",
    "semi_implicit_euler_step",
    "semi_implicit_euler_step_rate",
]

Rates = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
PlantRates = Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
Integrate = Callable[[np.ndarray, np.ndarray], np.ndarray]
Tangent = Callable[[np.ndarray, np.ndarray], np.ndarray]
#: ``step(q, w, tau, dt, rates, integrate, tangent) -> (q_next, w_next, dw at q)``, tau held over the step.
StepRate = Callable[
    [np.ndarray, np.ndarray, np.ndarray, float, PlantRates, Integrate, Tangent | None],
    tuple[np.ndarray, np.ndarray, np.ndarray],
]


def rk4(
    q: np.ndarray,
    w: np.ndarray,
    tau: np.ndarray,
    dt: float,
    rates: PlantRates,
    integrate: Integrate,
    tangent: Tangent | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One classical Runge-Kutta 4 step of size ``dt`` [s] under the held actuation ``tau``, stages placed with
    ``integrate``; returns (q_next, w_next, ẇ at the start of the step).

    The stages are evaluated at q ⊕ (c dt dq_prev), which reduces to textbook RK4 when nq == nv and is
    4th-order accurate on the joint manifolds Pinocchio uses (the increments stay in one chart at q).
    ``tangent`` is unused: the configuration rates come from ``rates``.
    """
    dq1, dw1 = rates(q, w, tau)
    h2 = 0.5 * dt
    dq2, dw2 = rates(integrate(q, h2 * dq1), w + h2 * dw1, tau)
    dq3, dw3 = rates(integrate(q, h2 * dq2), w + h2 * dw2, tau)
    dq4, dw4 = rates(integrate(q, dt * dq3), w + dt * dw3, tau)
    s = dt / 6.0
    q_next = integrate(q, s * (dq1 + 2.0 * dq2 + 2.0 * dq3 + dq4))
    w_next = w + s * (dw1 + 2.0 * dw2 + 2.0 * dw3 + dw4)
    return q_next, w_next, dw1


def semi_implicit_euler(
    q: np.ndarray,
    w: np.ndarray,
    tau: np.ndarray,
    dt: float,
    rates: PlantRates,
    integrate: Integrate,
    tangent: Tangent | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Symplectic (semi-implicit) Euler under the held actuation ``tau``: w⁺ = w + dt ẇ(q, w), q⁺ = q ⊕ dt q̇(q, w⁺);
    returns (q_next, w_next, ẇ at the start of the step).

    ``tangent(q, w)`` maps ``w`` to the configuration rate; ``None``: identity (arms, where w = v).
    """
    _, dw = rates(q, w, tau)
    w_next = w + dt * dw
    dq = w_next if tangent is None else tangent(q, w_next)
    return integrate(q, dt * dq), w_next, dw


@dataclass(frozen=True)
class Integrator:
    """One integration scheme.

    Attributes:
        name: the name :class:`~mmpc.sim.SimSettings` takes (``integrator=``).
        order: order of accuracy [-].
        step_rate: one step, :data:`StepRate`.
        kernel_stages: the scheme's code in the fused arm loop and the native kernels (the number of
            rate evaluations they run per step: 1 semi-implicit Euler, 4 RK4); ``None``: the general loop only.
    """

    name: str
    order: int
    step_rate: StepRate
    kernel_stages: int | None


#: Every integrator, by name.
INTEGRATORS: Mapping[str, Integrator] = MappingProxyType(
    {
        "rk4": Integrator("rk4", 4, rk4, 4),
        "semi_implicit_euler": Integrator("semi_implicit_euler", 1, semi_implicit_euler, 1),
    }
)


def integrator(name: str) -> Integrator:
    """The integrator called ``name``.

    Raises:
        ParameterError: no integrator has that name.
    """
    found = INTEGRATORS.get(name) if isinstance(name, str) else None
    if found is None:
        raise ParameterError(f"sim.integrator = {name!r} is not one of {', '.join(INTEGRATORS)}")
    return found


def _with_tau(f: Rates) -> PlantRates:
    return lambda q, w, _tau: f(q, w)


def rk4_step(q: np.ndarray, w: np.ndarray, dt: float, f: Rates, integrate: Integrate) -> tuple[np.ndarray, np.ndarray]:
    """:func:`rk4` on rates ``f(q, w)`` (actuation inside ``f``): (q_next, w_next)."""
    q_next, w_next, _ = rk4(q, w, np.empty(0), dt, _with_tau(f), integrate)
    return q_next, w_next


def rk4_step_rate(
    q: np.ndarray, w: np.ndarray, dt: float, f: Rates, integrate: Integrate
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`rk4_step` that also returns ẇ at the start of the step (the recorded acceleration)."""
    return rk4(q, w, np.empty(0), dt, _with_tau(f), integrate)


def semi_implicit_euler_step(
    q: np.ndarray, w: np.ndarray, dt: float, f: Rates, integrate: Integrate, tangent: Tangent | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`semi_implicit_euler` on rates ``f(q, w)`` (actuation inside ``f``): (q_next, w_next)."""
    q_next, w_next, _ = semi_implicit_euler(q, w, np.empty(0), dt, _with_tau(f), integrate, tangent)
    return q_next, w_next


def semi_implicit_euler_step_rate(
    q: np.ndarray, w: np.ndarray, dt: float, f: Rates, integrate: Integrate, tangent: Tangent | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`semi_implicit_euler_step` that also returns ẇ at the start of the step."""
    return semi_implicit_euler(q, w, np.empty(0), dt, _with_tau(f), integrate, tangent)
