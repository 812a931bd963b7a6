"""Omnidirectional base on four mecanum wheels: roller constraints, S(q), reduced dynamics, wheel torques to wrench.

The second implementation of :class:`mmpc.base.MobileBase` (the first is the differential drive), for any robot
loaded with ``root_joint="planar"`` whose four wheels are 1-DOF joints of the base body turning about the base
y axis (the built-in ``"omni"`` base of :func:`mmpc.compose.compose_mobile_manipulator`, or a base URDF).

Kinematics. A mecanum wheel i of radius R, centred at (x_i, y_i) in the base frame, carries free rollers whose
axis, at the contact, makes the angle gamma (45° by default) with the wheel's axle. The rollers are massless and
spin freely (their inertia is not modelled), and each wheel rolls without slipping *along its roller's axis*:
the velocity of the hub's material point at the contact, projected on the roller axis a_i, is zero. With the
base frame velocity of O, (u, w, r) = (forward, leftward, yaw rate), the hub centre moves at
(u - r y_i, w + r x_i), the wheel's spin adds -s_i R phidot_i along x (s_i = +1 when the joint axis is +y), and
a_i = (sigma_i sin gamma, cos gamma), so the constraint is (one row per wheel, [m/s])::

    s_i R phidot_i = u + kappa_i w + (kappa_i x_i - y_i) r,      kappa_i = sigma_i cot gamma

with sigma_i = -1 for the front-left and rear-right wheels (x_i y_i > 0) and +1 for the other two: the usual
"X" layout, phidot_FL = (u - w - (l_x + l_y) r) / R at 45°. Four constraints on seven coordinates (x, y, theta
and the four wheel angles) leave three degrees of freedom: the base moves in x, y and yaw independently.

Reduced velocity. eta = [u, w, r, other joints...]: the base frame's velocity in its own frame (n_drive = 3),
then every other joint (an arm) in Pinocchio's v order. So v = S(q) eta with::

    S = [[Rot(theta) (2 x 2), 0, 0], [0 0 1, 0], [W (4 x 3), 0], [0, I]]
    W_i = (s_i / R) [1, kappa_i, kappa_i x_i - y_i]

(rows in v order; only the x, y rows depend on q). Ṡ eta has the same two non-zero entries as the differential
drive's, (-thetadot ydot, thetadot xdot), so the reduced dynamics and the integration step run in the same
native-kernel entry points (:mod:`mmpc.native`).

Dynamics. M̄ = Sᵀ M S and V̄ = Sᵀ RNEA(q, S eta, Ṡ eta) (Pinocchio's CRBA and RNEA on the full model, wheels
included), and the actuators are the four wheel joints and the other joints: tau = [tau_FL, tau_FR, tau_RL,
tau_RR, tau_other...] (nu = n_eta + 1). B̄ = Sᵀ B is constant; its drive block Wᵀ (3 x 4) maps the wheel torques
to the planar wrench on the base, (F_x, F_y, M_z) in the base frame. The dynamics are
M̄ etadot + V̄ = B̄ tau; :meth:`OmniBase.inverse_dynamics` gives the least-norm torques (the minimum-norm
distribution of the wrench over the four wheels, B̄⁺).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from mmpc.base.diff_drive_geometry import PLANAR_ROOT
from mmpc.base.planar_layout import PlanarRootLayout
from mmpc.base.protocol import BaseRates, ReducedDynamics
from mmpc.errors import ParameterError, RobotLoadError, SingularityError
from mmpc.native import NativeRobot
from mmpc.robot import Robot

__all__ = ["OMNI_WHEEL_JOINTS", "OmniBase", "OmniGeometry", "read_omni_geometry"]

#: Default wheel joint names, in the order of eta's wheel torques: front left, front right, rear left, rear right.
OMNI_WHEEL_JOINTS = (
    "wheel_front_left_joint",
    "wheel_front_right_joint",
    "wheel_rear_left_joint",
    "wheel_rear_right_joint",
)
_YAW_ID = 3
_AXIS_TOL = 1.0e-6


@dataclass(frozen=True)
class OmniGeometry:
    """Geometric constants of a four-wheel mecanum base, read from the model.

    Attributes:
        wheel_radius: R [m].
        roller_angle: gamma [rad], between the roller axis at the contact and the wheel axle.
        wheel_centres: (x_i, y_i) [m] of each wheel centre in the base frame (joint order of ``wheel_joints``).
        wheel_signs: s_i = +1 when the joint axis is +y (a positive angle rolls forward), -1 for -y.
        roller_signs: sigma_i: -1 for the wheels with x_i y_i > 0 (front left, rear right), +1 otherwise.
        wheel_v_index: indices in v of the four wheel rates.
        other_v_index: indices in v of the other non-root joints, in v order (eta[3:]).
        yaw_q_index: index of theta in q.
    """

    wheel_radius: float
    roller_angle: float
    wheel_centres: tuple[tuple[float, float], ...]
    wheel_signs: tuple[float, ...]
    roller_signs: tuple[float, ...]
    wheel_v_index: tuple[int, ...]
    other_v_index: tuple[int, ...]
    yaw_q_index: int

    def wheel_matrix(self) -> np.ndarray:
        """W, 4 x 3 [rad/m, rad]: the wheel rates per unit (u, w, r) of the base frame (module docstring)."""
        cot = 1.0 / math.tan(self.roller_angle)
        rows = []
        for (x, y), s, sig in zip(self.wheel_centres, self.wheel_signs, self.roller_signs, strict=True):
            k = sig * cot
            rows.append([s / self.wheel_radius * c for c in (1.0, k, k * x - y)])
        return np.array(rows)

    def roller_axes(self) -> np.ndarray:
        """a_i, 4 x 2: the roller axis at each contact, in the base frame (unit vectors)."""
        g = self.roller_angle
        return np.array([[sig * math.sin(g), math.cos(g)] for sig in self.roller_signs])


def _visual_radius(robot: Robot, jid: int) -> float | None:
    if robot.visual_model is None:
        return None
    radii = [
        float(g.geometry.radius)
        for g in robot.visual_model.geometryObjects
        if g.parentJoint == jid and type(g.geometry).__name__ == "Cylinder"
    ]
    return radii[0] if len(set(radii)) == 1 else None


def read_omni_geometry(
    robot: Robot, wheel_radius: float | None, wheel_joints: tuple[str, ...] | list[str], roller_angle: float
) -> OmniGeometry:
    """The :class:`OmniGeometry` of ``robot`` (arguments as :class:`OmniBase`'s).

    Raises:
        RobotLoadError: no planar root, a wheel joint missing or not a 1-DOF joint of the base body turning about
            the base y axis, or wheel positions that do not give three independent motions.
        ParameterError: four wheel names are not given, R or gamma is out of range, or R cannot be read.
    """
    model = robot.model
    src = robot.source.source
    if not (model.njoints > _YAW_ID and tuple(model.joints[i].shortname() for i in (1, 2, 3)) == PLANAR_ROOT):
        raise RobotLoadError(f"{src}: OmniBase needs the root x, y, yaw of load_robot(..., root_joint='planar')")
    names = tuple(str(n) for n in wheel_joints)
    if len(names) != 4 or len(set(names)) != 4:
        raise ParameterError(f"{src}: an omni base needs four distinct wheel joint names, got {list(names)}")
    if not (isinstance(roller_angle, int | float) and 0.0 < roller_angle < 0.5 * math.pi):
        raise ParameterError(f"{src}: roller_angle = {roller_angle!r} must be in (0, pi/2) [rad]")
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    centres, signs, ids = [], [], []
    for name in names:
        if not model.existJointName(name):
            raise RobotLoadError(f"{src}: no wheel joint '{name}'")
        jid = int(model.getJointId(name))
        if model.joints[jid].nv != 1 or model.parents[jid] != _YAW_ID:
            raise RobotLoadError(f"{src}: wheel joint '{name}' must be a 1-DOF joint of the base body")
        col = pin.getJointJacobian(model, data, jid, pin.LOCAL_WORLD_ALIGNED)[:, model.idx_vs[jid]]
        if not (np.linalg.norm(col[:3]) < _AXIS_TOL and abs(abs(col[4]) - 1.0) < _AXIS_TOL):
            raise RobotLoadError(
                f"{src}: wheel joint '{name}' is not a revolute joint about the base y axis (axis {col[3:].round(6)})"
            )
        c = data.oMi[jid].translation
        centres.append((float(c[0]), float(c[1])))
        signs.append(math.copysign(1.0, col[4]))
        ids.append(jid)
    radius = wheel_radius
    if radius is None:
        found = {_visual_radius(robot, j) for j in ids}
        radius = found.pop() if len(found) == 1 else None
        if radius is None:
            raise ParameterError(
                f"{src}: wheel radius not found (no single cylinder visual per wheel): pass wheel_radius"
            )
    if not (math.isfinite(radius) and radius > 0.0):
        raise ParameterError(f"{src}: wheel_radius = {radius} must be a positive finite length [m]")
    wheel_v = tuple(int(model.idx_vs[j]) for j in ids)
    g = OmniGeometry(
        wheel_radius=float(radius),
        roller_angle=float(roller_angle),
        wheel_centres=tuple(centres),
        wheel_signs=tuple(signs),
        roller_signs=tuple(-1.0 if x * y > 0 else 1.0 for x, y in centres),
        wheel_v_index=wheel_v,
        other_v_index=tuple(i for i in range(3, model.nv) if i not in wheel_v),
        yaw_q_index=int(model.idx_qs[_YAW_ID]),
    )
    sv = np.linalg.svd(g.wheel_matrix(), compute_uv=False)
    if not sv[-1] > 1e-9 * sv[0]:
        raise RobotLoadError(
            f"{src}: wheel centres {[list(np.round(c, 4)) for c in centres]} with roller angle {roller_angle:g} rad "
            "do not give three independent base motions (the wheel matrix W has rank < 3)"
        )
    return g


class OmniBase(PlanarRootLayout):
    """Kinematics and reduced dynamics of a four-wheel mecanum base (with any arm on top): module docstring.

    A :class:`mmpc.base.MobileBase` with n_drive = 3 (eta[:3] = the base frame's (u, w, r)), the reference point
    O (the base frame origin), nu = n_eta + 1 actuators (four wheels, then the other joints) and B̄ = Sᵀ B. Also a
    plant for the simulator (w = eta), with the native integration step when the kernel copies the model.

    Args:
        robot: a robot loaded with ``root_joint="planar"`` (its data is not used: this object keeps its own).
        wheel_radius: R [m]; default: the radius of the wheels' cylinder visuals.
        wheel_joints: the four wheel joints (default :data:`OMNI_WHEEL_JOINTS`), in the order of the torques.
        roller_angle: gamma [rad] between the roller axis and the wheel axle (default pi/4, a mecanum wheel).

    Raises:
        RobotLoadError, ParameterError: as :func:`read_omni_geometry`.
    """

    n_drive = 3
    geometry: OmniGeometry

    def __init__(
        self,
        robot: Robot,
        wheel_radius: float | None = None,
        wheel_joints: tuple[str, ...] | list[str] = OMNI_WHEEL_JOINTS,
        roller_angle: float = 0.25 * math.pi,
    ) -> None:
        g = read_omni_geometry(robot, wheel_radius, wheel_joints, roller_angle)
        model = robot.model
        self.robot, self.model, self.data, self.geometry = robot, model, model.createData(), g
        self.nv = model.nv
        n_other = len(g.other_v_index)
        self.n_eta = self.nw = 3 + n_other
        self.nu = 4 + n_other
        self._yaw_q = g.yaw_q_index
        others = np.asarray(g.other_v_index, dtype=int)
        self._S = np.zeros((self.nv, self.n_eta))
        self._S[2, 2] = 1.0
        self._S[np.asarray(g.wheel_v_index), :3] = g.wheel_matrix()
        self._S[others, 3 + np.arange(n_other)] = 1.0
        self._actuated_v = np.array([*g.wheel_v_index, *g.other_v_index], dtype=int)
        self._B_bar = np.ascontiguousarray(self._S[self._actuated_v].T)  # n_eta x nu, constant
        self._B_pinv = np.linalg.pinv(self._B_bar)
        self._a = np.zeros(self.nv)
        self._fill_S(pin.neutral(model))
        native = NativeRobot.create(model)
        self._native = None if native is None else native.reduced(self._S)
        self._step = None if native is None else native.base_step(self._S, ((1.0, 0.0), (0.0, 1.0)), self._yaw_q)

    # --- protocol attributes -------------------------------------------------------------------------
    @property
    def drive_v_index(self) -> tuple[int, ...]:
        """The root x, y, yaw: eta[:3] = (u, w, r) moves them (through Rot(theta))."""
        return (0, 1, 2)

    @property
    def actuated_v_index(self) -> tuple[int, ...]:
        """Indices in v of the actuators, in tau order: the four wheels, then the other joints."""
        return tuple(int(i) for i in self._actuated_v)

    @property
    def reference_point(self) -> tuple[float, float]:
        """The base frame origin O: an omni base needs no offset point (it is holonomic)."""
        return (0.0, 0.0)

    # --- pose and kinematics -------------------------------------------------------------------------
    def _fill_S(self, q: np.ndarray) -> np.ndarray:
        th = float(q[self._yaw_q])
        c, s = math.cos(th), math.sin(th)
        S = self._S
        S[0, 0], S[0, 1], S[1, 0], S[1, 1] = c, -s, s, c
        return S

    def selection_matrix(self, q: np.ndarray) -> np.ndarray:
        """S(q), nv x n_eta (module docstring): v = S(q) eta."""
        return self._fill_S(q).copy()

    def _yaw_rate(self, eta: np.ndarray) -> float:
        """θ̇ [rad/s] of eta: its r."""
        return float(eta[2])

    def eta_from_velocity(self, v: np.ndarray) -> np.ndarray:
        """eta from an admissible v: (u, w, r) = W⁺ phidot from the wheel rates (exact on the constraint manifold,
        W has full column rank), then the other joints."""
        eta = np.empty(self.n_eta)
        eta[:3] = np.linalg.lstsq(self._S[np.asarray(self.geometry.wheel_v_index), :3], v[self._actuated_v[:4]])[0]
        eta[3:] = v[np.asarray(self.geometry.other_v_index, dtype=int)]
        return eta

    def constraint_matrix(self, q: np.ndarray) -> np.ndarray:
        """Λ(q), 4 x nv [m/s per unit v]: row i is the contact slip speed along roller i's axis (Λ S = 0)."""
        g = self.geometry
        th = float(q[self._yaw_q])
        c, s = math.cos(th), math.sin(th)
        lam = np.zeros((4, self.nv))
        for i, ((x, y), a, sw, iv) in enumerate(
            zip(g.wheel_centres, g.roller_axes(), g.wheel_signs, g.wheel_v_index, strict=True)
        ):
            # hub centre in the base frame: Rotᵀ (xdot, ydot) + thetadot (-y, x); the spin: -s R phidot along x
            lam[i, 0] = a[0] * c - a[1] * s
            lam[i, 1] = a[0] * s + a[1] * c
            lam[i, 2] = -a[0] * y + a[1] * x
            lam[i, iv] = -a[0] * sw * g.wheel_radius
        return lam

    def roller_residuals(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Slip speed of each wheel's contact along its roller axis [m/s] (Λ v): zero without slip."""
        return self.constraint_matrix(q) @ v

    # --- dynamics ------------------------------------------------------------------------------------
    def input_matrix(self, q: np.ndarray) -> np.ndarray:
        """B̄ = Sᵀ B, n_eta x nu (constant): its block [:3, :4] = Wᵀ maps wheel torques to (F_x, F_y, M_z)."""
        return self._B_bar.copy()

    def wheel_wrench(self, tau_wheels: np.ndarray) -> np.ndarray:
        """(F_x [N], F_y [N], M_z [N m]) on the base, in its frame, from the four wheel torques [N m]."""
        return self._B_bar[:3, :4] @ np.asarray(tau_wheels, dtype=float)

    def _terms(self, q: np.ndarray, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        S = self._fill_S(q)
        if self._native is not None:
            return self._native(q, eta)
        v = S @ eta
        a = self._a
        a[0], a[1] = -v[2] * v[1], v[2] * v[0]
        M = pin.crba(self.model, self.data, q)
        M = np.triu(M) + np.triu(M, 1).T
        return v, S.T @ (M @ S), S.T @ pin.rnea(self.model, self.data, q, v, a)

    def reduced_dynamics(self, q: np.ndarray, eta: np.ndarray) -> ReducedDynamics:
        """M̄ = Sᵀ M S [kg, kg m, kg m²] and V̄ = Sᵀ RNEA(q, S eta, Ṡ eta) [N, N m]."""
        _, M_bar, V_bar = self._terms(q, eta)
        return ReducedDynamics(M_bar, V_bar)

    def rates(self, q: np.ndarray, eta: np.ndarray, tau: np.ndarray) -> BaseRates:
        """(v, etadot) = (S eta, M̄⁻¹ (B̄ tau − V̄)); tau = [4 wheel torques, other joints] (nu,) [N m].

        Raises:
            SingularityError: M̄ is not positive definite.
        """
        v, M_bar, V_bar = self._terms(q, eta)
        _, deta, info = lapack.dposv(M_bar, self._B_bar @ tau - V_bar)
        if info != 0:
            raise SingularityError(f"{self.robot.source.source}: reduced inertia M̄ is not positive definite")
        return BaseRates(v, deta)

    def inverse_dynamics(self, q: np.ndarray, eta: np.ndarray, deta: np.ndarray) -> np.ndarray:
        """The least-norm tau [N m] with B̄ tau = M̄ deta + V̄ = Sᵀ RNEA(q, S eta, S deta + Ṡ eta) (one RNEA)."""
        S = self._fill_S(q)
        v = S @ eta
        acc = S @ deta
        acc[0] -= v[2] * v[1]
        acc[1] += v[2] * v[0]
        return self._B_pinv @ (S.T @ pin.rnea(self.model, self.data, q, v, acc))

    def kinetic_energy(self, q: np.ndarray, eta: np.ndarray) -> float:
        return float(pin.computeKineticEnergy(self.model, self.data, q, self.velocity(q, eta)))

    @property
    def has_native_step(self) -> bool:
        """True when the kernel copied the model and :meth:`rates` is this class's (a subclass's own rates run in
        Python)."""
        return self._step is not None and type(self).rates is OmniBase.rates

    def native_step(
        self, q: np.ndarray, eta: np.ndarray, tau: np.ndarray, dt: float, rk4: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One step in the kernel's ``mmpc_base_step`` with the generalised force B̄ tau (the differential drive's
        entry point: the same S layout and Ṡ eta)."""
        if self._step is None:
            raise RuntimeError("the native kernel is not available for this model (see has_native_step)")
        out = self._step(q, eta, self._B_bar @ tau, dt, rk4)
        if out is None:
            raise SingularityError(f"{self.robot.source.source}: reduced inertia M̄ is not positive definite")
        return out
