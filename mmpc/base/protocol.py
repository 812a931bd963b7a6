"""The mobile-base protocol: what a base kind offers the controllers and the simulator.

A base is a robot on a planar root (``load_robot(..., root_joint="planar")``: q = [x, y, theta, ...]) whose
admissible velocities are v = S(q) eta (thesis eq. 3.21), with a reduced velocity eta ordered as

    eta = [drive inputs (n_drive), other joints (n_eta - n_drive), in Pinocchio's v order]

The drive inputs are the actuated coordinates that move the base frame: the two wheel rates [phiR_dot,
phiL_dot] of a differential drive (:class:`mmpc.base.DiffDriveModel`), the root rates (xdot, ydot, thetadot)
of a holonomic base. The other joints (an arm, a torso) are unconstrained and pass through S with the identity.
The reduced dynamics are (eq. 3.24-3.25)::

    M̄(q) etadot + V̄(q, eta) = B̄(q) tau,   M̄ = Sᵀ M S,   V̄ = Sᵀ (M Ṡ eta + C(q, S eta) S eta + g(q))

with ``input_matrix`` B̄ (the identity for both kinds above, where tau is ordered like eta).

A base is also a plant of :func:`mmpc.sim.simulate` (``mmpc.sim.plant.Plant``, w = eta), and may offer the
native integration step as a capability (``has_native_step`` / ``native_step``).

A base kind may also offer the I/O linearization of a point in closed form: a method
``point_output(x_ca, y_ca) -> PointOutput`` (the differential drive does, eq. 3.31-3.36 as the thesis writes
them). :class:`mmpc.control.io_linearization.IOLinearization` uses it when present and its generic form (Γ from
the rows of S and Ṡ eta) otherwise.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

from mmpc.robot import Robot

__all__ = ["BaseRates", "MobileBase", "PointOutput", "ReducedDynamics"]


class ReducedDynamics(NamedTuple):
    """Reduced dynamics M̄ etadot + V̄ = B̄ tau (eq. 3.24-3.25), ordered like eta."""

    M_bar: np.ndarray  # (n_eta, n_eta) [kg m²]: Sᵀ M S, symmetric positive definite
    V_bar: np.ndarray  # (n_eta,) [N m]: Sᵀ (M Ṡ eta + C(q, S eta) S eta + g(q))


class BaseRates(NamedTuple):
    """State derivative for :func:`mmpc.sim.integrators.rk4_step` (eq. 3.27)."""

    dq: np.ndarray  # (nv,) configuration rate in the tangent space, v = S(q) eta
    deta: np.ndarray  # (n_eta,) etadot = M̄⁻¹ (B̄ tau - V̄) [rad/s², m/s²]


@runtime_checkable
class MobileBase(Protocol):
    """Constrained kinematics and reduced dynamics of a mobile base (with any arm on top).

    Attributes:
        robot: the robot (planar root); ``model`` is its ``pin.Model``.
        nv: size of v.
        n_eta: size of eta.
        n_drive: number of drive inputs, eta[:n_drive] (2 for a differential drive, 3 for a holonomic base).
        nw: size of the simulator's velocity state w = eta (= n_eta).
        nu: size of tau (= n_eta when B̄ is square).
        drive_v_index: indices in v of the drive coordinates, in eta order (the wheels; the root x, y, yaw).
        other_v_index: indices in v of the other joints, in v order (eta[n_drive:]).
        reference_point: (x, y) [m] in the base frame of the point the base is steered by (the axle midpoint A
            of a differential drive; the origin O of a holonomic base): output offsets are measured from it.
    """

    robot: Robot
    model: pin.Model
    nv: int
    n_eta: int
    n_drive: int
    nw: int
    nu: int

    @property
    def drive_v_index(self) -> tuple[int, ...]: ...

    @property
    def other_v_index(self) -> tuple[int, ...]: ...

    @property
    def reference_point(self) -> tuple[float, float]: ...

    # --- pose ---------------------------------------------------------------------------------------
    def heading(self, q: np.ndarray) -> float:
        """Yaw theta of the base frame [rad]."""
        ...

    def planar_pose(self, q: np.ndarray) -> np.ndarray:
        """(x, y, theta) [m, m, rad] of the base frame origin O in the world."""
        ...

    def planar_jacobian(self, q: np.ndarray) -> np.ndarray:
        """(3, n_eta): (xdot, ydot, thetadot) of O in the world per unit eta [m/s, rad/s per unit] (rows of S)."""
        ...

    def planar_drift(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """(3,): the same rows of Ṡ(q, eta) eta [m/s², rad/s²], so that the pose acceleration is J etadot + this."""
        ...

    # --- kinematics ---------------------------------------------------------------------------------
    def selection_matrix(self, q: np.ndarray) -> np.ndarray:
        """S(q), nv x n_eta, v = S(q) eta (eq. 3.21)."""
        ...

    def S_dot(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """Ṡ(q, eta) = dS/dt along v = S eta, nv x n_eta."""
        ...

    def velocity(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """v = S(q) eta, in Pinocchio's v order."""
        ...

    def eta_from_velocity(self, v: np.ndarray) -> np.ndarray:
        """eta read from an admissible v (the inverse of :meth:`velocity` on the constraint manifold)."""
        ...

    # --- dynamics -----------------------------------------------------------------------------------
    def input_matrix(self, q: np.ndarray) -> np.ndarray:
        """B̄(q), n_eta x nu: the reduced generalised force per unit actuator torque (eq. 3.25)."""
        ...

    def reduced_dynamics(self, q: np.ndarray, eta: np.ndarray) -> ReducedDynamics:
        """M̄ [kg m²] and V̄ [N m] at (q, eta) (eq. 3.24-3.25)."""
        ...

    def inverse_dynamics(self, q: np.ndarray, eta: np.ndarray, deta: np.ndarray) -> np.ndarray:
        """The actuator torques tau [N m] giving etadot = ``deta`` (B̄ tau = M̄ deta + V̄, eq. 3.37)."""
        ...

    def kinetic_energy(self, q: np.ndarray, eta: np.ndarray) -> float:
        """½ etaᵀ M̄ eta [J]."""
        ...

    # --- plant (mmpc.sim.plant.Plant, w = eta) ----------------------------------------------------
    def rates(self, q: np.ndarray, eta: np.ndarray, tau: np.ndarray) -> BaseRates:
        """(v, etadot) = (S eta, M̄⁻¹ (B̄ tau - V̄)) (eq. 3.27)."""
        ...

    def tangent(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Configuration rate for ``integrate``: v = S(q) w."""
        ...

    def joint_velocity(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Pinocchio's v = S(q) w."""
        ...

    @property
    def has_native_step(self) -> bool:
        """True when :meth:`native_step` runs (a compiled integration step is available); False otherwise."""
        ...

    def native_step(
        self, q: np.ndarray, eta: np.ndarray, tau: np.ndarray, dt: float, rk4: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q⁺, eta⁺, etadot at q) after one step of ``dt`` [s] (only when :attr:`has_native_step`)."""
        ...


class PointOutput(Protocol):
    """The velocity map of a point C fixed to the base, y = (x_c, y_c): ydot = Γ(q) eta[:n_drive] (eq. 3.31-3.36)."""

    def decoupling_matrix(self, q: np.ndarray) -> np.ndarray:
        """Γ(q), 2 x n_drive [m/rad]."""
        ...

    def output_velocity(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """ydot = Γ eta [m/s]."""
        ...

    def decoupling_drift(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """Γ̇ eta [m/s²]."""
        ...

    def wheel_inputs(self, q: np.ndarray, eta: np.ndarray, a_cmd: np.ndarray) -> np.ndarray:
        """The drive accelerations u with Γ u + Γ̇ eta = a_cmd [rad/s²] (n_drive,)."""
        ...
