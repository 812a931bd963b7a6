r"""The I/O linearization of a point C of a differential drive in closed form (thesis eq. 3.31-3.36, corrected).

With the body-frame velocity of C, (fwd − thetadot y_c^a, thetadot x_c^a) (fwd: forward speed of the axle
midpoint A, eq. 3.10-3.11), rotated into the world, Γ, Γ̇ eta and Γ⁻¹ need no matrix: Γ̇ eta = thetadot J ydot
(only Rot(theta) varies) and Γ⁻¹ is the inverse of [[1, −y_c^a], [0, x_c^a]] and of eq. 3.11. This is the
arithmetic the thesis's reproduction was computed with; the generic form of
:class:`mmpc.control.io_linearization.IOLinearization` (from the rows of S and Ṡ eta) gives the same numbers
to round-off (tests/test_base_protocol.py).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from mmpc.base.diff_drive import DiffDriveModel

__all__ = ["DiffDrivePointOutput"]


class DiffDrivePointOutput:
    """ydot = Γ(q) eta of the point C at (x_c^a, y_c^a) [m] from the axle midpoint A, in closed form.

    A :class:`mmpc.base.PointOutput`; x_c^a != 0 is checked by the caller (Γ is singular on the wheel axis).
    """

    def __init__(self, base: DiffDriveModel, x_ca: float, y_ca: float) -> None:
        self.base = base
        self.x_ca = float(x_ca)
        self.y_ca = float(y_ca)
        self._yaw_q = base.geometry.yaw_q_index

    def kernel_terms(self) -> tuple[float, float] | None:
        """(x_c^a, y_c^a) for a kernel evaluating these maps as written here (mmpc.sim.native_base); ``None`` in a
        subclass that overrides one of them."""
        cls = type(self)
        names = ("_body", "_cs", "output_velocity", "decoupling_drift", "wheel_inputs")
        if any(getattr(cls, n) is not getattr(DiffDrivePointOutput, n) for n in names):
            return None
        return self.x_ca, self.y_ca

    def _body(self, eta: np.ndarray) -> tuple[float, float, float]:
        """Body-frame velocity of C [m/s] and thetadot [rad/s]."""
        fwd, thd = self.base.unicycle_velocity(eta)
        return fwd - thd * self.y_ca, thd * self.x_ca, thd

    def _cs(self, q: np.ndarray) -> tuple[float, float]:
        th = float(q[self._yaw_q])
        return math.cos(th), math.sin(th)

    def decoupling_matrix(self, q: np.ndarray) -> np.ndarray:
        """Γ(q), 2 x 2 [m/rad] (eq. 3.31-3.33 corrected): the world velocity of C per unit wheel rate."""
        c, s = self._cs(q)
        gamma = np.empty((2, 2))
        for j, e in enumerate((np.array([1.0, 0.0]), np.array([0.0, 1.0]))):
            bx, by, _ = self._body(e)
            gamma[0, j], gamma[1, j] = c * bx - s * by, s * bx + c * by
        return gamma

    def output_velocity(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """ydot = Γ eta [m/s] (eq. 3.31)."""
        c, s = self._cs(q)
        bx, by, _ = self._body(eta)
        return np.array([c * bx - s * by, s * bx + c * by])

    def decoupling_drift(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """Γ̇ eta [m/s²] (eq. 3.34): only Rot(theta) varies, so Γ̇ eta = thetadot J ydot."""
        c, s = self._cs(q)
        bx, by, thd = self._body(eta)
        return thd * np.array([-(s * bx + c * by), c * bx - s * by])

    def wheel_inputs(self, q: np.ndarray, eta: np.ndarray, a_cmd: np.ndarray) -> np.ndarray:
        """u = Γ⁻¹ (a_cmd − Γ̇ eta) [rad/s²], the wheel accelerations giving ÿ = a_cmd (eq. 3.36)."""
        c, s = self._cs(q)
        bx, by, thd = self._body(eta)
        # a_cmd − Γ̇ eta in the base frame, then invert [[1, −y], [0, x]] and eq. 3.11 in closed form
        wx = float(a_cmd[0]) + thd * (s * bx + c * by)
        wy = float(a_cmd[1]) - thd * (c * bx - s * by)
        rx, ry = c * wx + s * wy, -s * wx + c * wy
        thdd = ry / self.x_ca
        fwd = rx + self.y_ca * thdd
        return self.base.wheel_rates(fwd, thdd)
