"""The reduced dynamics of a bare planar differential drive in closed form, from the model's parameters.

For a base whose only joints are the planar root (x, y, yaw) and the two drive wheels, with the wheels' centres of
mass on their axes, their inertias symmetric about them and the axes horizontal, the kinetic energy is

    T = ½ ξᵀ M_b ξ + ½ I_R φ̇_R² + ½ I_L φ̇_L²,   ξ = (v_x, v_y, ω) = J η   (body frame of O, J constant),

with M_b the planar inertia of the whole robot about the base frame's origin O (total mass m, centre of mass c
from O, yaw inertia I_O about O: every body's, the wheels' included) and I_R, I_L the wheels' inertias about their
axes (+ armature). Lagrange-d'Alembert on the constraint ξ = J η (Euler-Poincaré on SE(2), Bloch 2003 §5.2) gives,
exactly,

    M̄ = Jᵀ M_b J + diag(I_R, I_L)   (constant),      V̄(η) = Jᵀ b(J η),
    b(ξ) = (−ω p_y, ω p_x, v_x p_y − v_y p_x),  p = M_b ξ,     B̄ = I,

gravity doing no work in the plane. They equal :meth:`mmpc.base.DiffDriveModel.reduced_dynamics` (Pinocchio's CRBA
and RNEA, Sᵀ M S and Sᵀ RNEA(q, S η, Ṡ η)) to round-off (tests/test_closed_form.py: 1e-12 at random states), at
a few dozen flops instead of a CRBA and an RNEA: what a batched tuner needs (mmpc/native/base_batch.hpp).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mmpc.base.protocol import ReducedDynamics

__all__ = ["ClosedFormDynamics", "closed_form_of"]


@dataclass(frozen=True)
class ClosedFormDynamics:
    """The constants of the closed form (module docstring).

    Attributes:
        J: (3, 2) body velocity (v_x, v_y) of O [m/rad] and yaw rate ω [1] per unit wheel rate [φ̇_R, φ̇_L].
        mass: m [kg].
        com: (2,) centre of mass from O in the base frame [m].
        yaw_inertia: I_O about O's vertical axis [kg m²] (the yaw joint's armature included).
        wheel_inertia: (2,) I_R, I_L about the wheel axes [kg m²] (armature included).
    """

    J: np.ndarray
    mass: float
    com: np.ndarray
    yaw_inertia: float
    wheel_inertia: np.ndarray

    @property
    def planar_inertia(self) -> np.ndarray:
        """M_b (3, 3) [kg, kg m, kg m²]: ξᵀ M_b ξ / 2 is the kinetic energy of the robot moving with the base."""
        m, (cx, cy) = self.mass, self.com
        return np.array([[m, 0.0, -m * cy], [0.0, m, m * cx], [-m * cy, m * cx, self.yaw_inertia]])

    @property
    def M_bar(self) -> np.ndarray:
        """M̄ = Jᵀ M_b J + diag(I_R, I_L) (2, 2) [kg m²], constant."""
        return self.J.T @ self.planar_inertia @ self.J + np.diag(self.wheel_inertia)

    def V_bar(self, eta: np.ndarray) -> np.ndarray:
        """V̄(η) = Jᵀ b(J η) (2,) [N m]: the Coriolis and centripetal terms (no gravity in the plane)."""
        xi = self.J @ np.asarray(eta, dtype=float)[:2]
        p = self.planar_inertia @ xi
        vx, vy, w = xi
        return self.J.T @ np.array([-w * p[1], w * p[0], vx * p[1] - vy * p[0]])

    def reduced_dynamics(self, eta: np.ndarray) -> ReducedDynamics:
        """M̄ and V̄(η), as :meth:`mmpc.base.DiffDriveModel.reduced_dynamics` (they do not depend on q)."""
        return ReducedDynamics(self.M_bar, self.V_bar(eta))

    def constants(self) -> np.ndarray:
        """The kernel's 14 values (base_batch.hpp): J's columns (u_x, u_y, ω per wheel) as (ux0, uy0, ux1, uy1, w0,
        w1), m, c_x, c_y, I_O, then M̄ row-major."""
        J = self.J
        head = [J[0, 0], J[1, 0], J[0, 1], J[1, 1], J[2, 0], J[2, 1], self.mass, *self.com, self.yaw_inertia]
        return np.array([*head, *self.M_bar.reshape(4)], dtype=float)


def closed_form_of(
    model: pin.Model,
    root_v: tuple[int, int, int],
    wheel_v: tuple[int, int],
    J: np.ndarray,
) -> tuple[ClosedFormDynamics | None, str]:
    """The closed form of a bare differential drive, or (None, why not).

    Args:
        model: the robot's model (planar root of three scalar joints, then the wheels).
        root_v: v indices of the root's x, y, yaw joints.
        wheel_v: v indices of the right and left wheel joints.
        J: (3, 2) body velocity of O and yaw rate per unit wheel rate (DiffDriveModel's u and w).
    """
    idx = {int(model.idx_vs[j]): j for j in range(1, model.njoints) if model.nvs[j] == 1}
    if model.nv != 5 or set(idx) != set(range(5)):
        return None, "the model has joints besides the planar root and the two wheels"
    jx, jy, jyaw = (idx[i] for i in root_v)
    jr, jl = (idx[i] for i in wheel_v)
    if not (model.parents[jy] == jx and model.parents[jyaw] == jy and model.parents[jr] == jyaw == model.parents[jl]):
        return None, "the joint tree is not x -> y -> yaw -> wheels"
    g = np.asarray(model.gravity.linear)
    if abs(g[0]) > 0.0 or abs(g[1]) > 0.0:
        return None, "gravity is not vertical"
    for j in (jx, jy, jyaw):
        if not np.array_equal(model.jointPlacements[j].rotation, np.eye(3)):
            return None, "the planar root's joint frames are rotated"
    arm = np.asarray(model.armature)
    if arm[root_v[0]] != 0.0 or arm[root_v[1]] != 0.0:
        return None, "the root's x or y joint has an armature"
    if model.inertias[jx].mass != 0.0 or model.inertias[jy].mass != 0.0:
        return None, "the root's x or y body has a mass"
    bodies = [(model.inertias[jyaw], pin.SE3.Identity())]
    wheel_axial = []
    for j, iv in ((jr, wheel_v[0]), (jl, wheel_v[1])):
        Y, placement = model.inertias[j], model.jointPlacements[j]
        axis = _axis(model.joints[j].shortname())
        if axis is None:
            return None, f"wheel joint {model.names[j]} is not about a frame axis"
        others = [k for k in range(3) if k != axis]
        I = np.asarray(Y.inertia)
        off_axis = [I[axis, k] for k in others] + [I[others[0], others[1]]]
        if any(abs(x) > 1e-12 * max(1.0, abs(I).max()) for x in off_axis) or any(Y.lever[k] != 0.0 for k in others):
            return None, f"wheel {model.names[j]}: centre of mass off the axis, or products of inertia about it"
        if abs(I[others[0], others[0]] - I[others[1], others[1]]) > 1e-12 * max(1.0, abs(I).max()):
            return None, f"wheel {model.names[j]}'s inertia is not symmetric about its axis"
        world_axis = placement.rotation[:, axis]
        if abs(world_axis[2]) > 1e-12:
            return None, f"wheel {model.names[j]}'s axis is not horizontal"
        wheel_axial.append(I[axis, axis] + arm[iv])
        bodies.append((Y, placement))
    mass, first, yaw = 0.0, np.zeros(2), 0.0
    for Y, placement in bodies:
        c = placement.act(Y.lever)  # centre of mass in the base frame
        Ib = placement.rotation @ np.asarray(Y.inertia) @ placement.rotation.T  # about the COM, base axes
        mass += Y.mass
        first += Y.mass * c[:2]
        yaw += Ib[2, 2] + Y.mass * (c[0] ** 2 + c[1] ** 2)
    if not mass > 0.0:
        return None, "the base has no mass"
    cf = ClosedFormDynamics(
        J=np.array(J, dtype=float).reshape(3, 2),
        mass=float(mass),
        com=first / mass,
        yaw_inertia=float(yaw + arm[root_v[2]]),
        wheel_inertia=np.array(wheel_axial, dtype=float),
    )
    return cf, ""


_AXES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2, "JointModelRUBX": 0, "JointModelRUBY": 1}
_AXES["JointModelRUBZ"] = 2


def _axis(shortname: str) -> int | None:
    """The frame axis (0, 1, 2) of a revolute joint about X, Y or Z (bounded or continuous), else None."""
    return _AXES.get(shortname)
