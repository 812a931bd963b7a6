"""The controller and reference protocols every control law and simulator speaks.

A controller is "state in, torque out": ``tau = controller(t, q, w)``, where ``q`` is the configuration
(size nq) and ``w`` the plant's velocity-like state (the joint velocities v of an arm, the wheel rates
eta of a nonholonomic base, thesis eq. 3.21). Controllers that work on controlled outputs (joint angles,
the base point C) also keep, after each call, the arrays ``y`` (outputs), ``y_ref``, ``v_ref`` (reference
and its rate) and ``a_cmd`` (the synthetic control, thesis eq. 2.28 / 3.38); the simulator records them when
present. Any object with this shape runs in :func:`mmpc.sim.simulate`, including a researcher's own.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["Controller"]


@runtime_checkable
class Controller(Protocol):
    """State in, torque out. ``reset`` is called once before a run with the initial state.

    The arguments are positional (the simulator passes them so), so an implementation may name them as it likes
    (``v`` for an arm's velocity, ``eta`` for a base's wheel rates).
    """

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray, /) -> None: ...

    def __call__(self, t: float, q: np.ndarray, w: np.ndarray, /) -> np.ndarray: ...
