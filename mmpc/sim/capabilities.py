"""The capabilities a fast path is found by: what a controller and a plant offer, never their type.

:func:`mmpc.sim.simulate` runs an arm and a computed-torque PD law on a set point fused (one RNEA and one ABA
per stage, in the native kernel when it is built, :mod:`mmpc.sim.fused_loop`) when the controller offers
:class:`FusedController` terms and the plant :class:`FusedPlant` dynamics; anything else runs in the general
loop, the same numbers. :class:`~mmpc.control.ComputedTorque` and :class:`~mmpc.sim.ArmPlant` offer them, and so
do their subclasses, unless a subclass overrides a method the fused loop replaces (``__call__`` of the
controller, ``rates`` or ``tangent`` of the plant; ``__call__`` of the law, ``sample`` of the reference): then the
capability returns ``None`` and the override is honoured. Override ``fused_terms`` / ``fused_dynamics`` too to
keep the fast path, or return ``None`` from them to refuse it.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from mmpc.control.computed_torque import SetpointPD
from mmpc.sim.plant import ArmDynamics

__all__ = ["FusedController", "FusedPlant"]


@runtime_checkable
class FusedController(Protocol):
    """A controller a fused loop can run: tau = RNEA(q, v, kp (q_goal − q) − kd v)."""

    def fused_terms(self) -> SetpointPD | None:
        """The controller as plain terms, or ``None`` when it is not (or no longer) that law."""
        ...


@runtime_checkable
class FusedPlant(Protocol):
    """A plant a fused loop can run: q̈ = ABA(q, v, tau), nq == nv."""

    def fused_dynamics(self) -> ArmDynamics | None:
        """The plant as plain terms, or ``None`` when it is not that plant."""
        ...
