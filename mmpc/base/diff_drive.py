"""Differential-drive base: nonholonomic constraints, selection matrix S(q), reduced dynamics M̄, V̄.

Thesis sections 3.2-3.3 (eq. 3.1-3.25) and the state-space form of 3.4.1 (eq. 3.26-3.29), written for any
robot loaded with ``load_robot(..., root_joint="planar")`` whose two driving wheels are continuous joints of the
base body: the thesis base ``urdf/ddmr.urdf``, the mobile manipulator ``urdf/mmr_6dof.urdf``
and TIAGo (``tiago_no_hand``).

Coordinates. The planar root gives q = [x, y, theta, ...] and v = [xdot, ydot, thetadot, ...] with (x, y)
the world position of the base frame origin O and thetadot the yaw rate (eq. 3.1, 3.9). The thesis puts O at
the axle midpoint A; here A may sit anywhere on the base frame's y-parallel axle line (it does sit at O in
the three robots above).

Ordering of eta versus v. Pinocchio orders the joints depth-first with siblings sorted by name, so for
``ddmr.urdf`` v = [xdot, ydot, thetadot, phiL_dot, phiR_dot] (left wheel first) and for ``mmr_6dof.urdf``
v = [xdot, ydot, thetadot, q1_dot..q6_dot, phiL_dot, phiR_dot]. The reduced velocity follows the thesis
(eq. 3.23): eta = [phiR_dot, phiL_dot, w_1, ..., w_k], right wheel first, then every other non-root joint
velocity w in Pinocchio's v order (arm, torso, head: unconstrained, passed through with identity). The
wheels are found by joint NAME, never by position; ``DiffDriveModel.wheel_v_index`` gives their v indices
and ``eta_from_velocity`` / ``velocity`` map between the two vectors.

The constrained motion v = S(q) eta (eq. 3.21) spans the null space of Λ(q) (eq. 3.7-3.8, Λ S = 0), and
the reduced dynamics (eq. 3.24-3.25, corrected in docs/errata.md) are::

    M̄(q) etadot + V̄(q, eta) = tau,   M̄ = Sᵀ M S,   V̄ = Sᵀ (M Ṡ eta + C(q, S eta) S eta + g(q))

with M and the bias from Pinocchio (CRBA and RNEA), never hand-coded, and tau = [tau_R, tau_L, tau_w...]
ordered like eta (B̄ = Sᵀ B = I, eq. 3.25). The output map and decoupling matrix of the input-output
linearization (eq. 3.30-3.37) are in :mod:`mmpc.control.io_linearization`.

:class:`DiffDriveModel` implements :class:`mmpc.base.MobileBase` with n_drive = 2 (the wheels) and the
reference point A; the geometry is read by :mod:`mmpc.base.diff_drive_geometry`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from mmpc.base.diff_drive_closed_form import ClosedFormDynamics, closed_form_of
from mmpc.base.diff_drive_geometry import DiffDriveGeometry, read_diff_drive_geometry
from mmpc.base.diff_drive_output import DiffDrivePointOutput
from mmpc.base.planar_layout import PlanarRootLayout
from mmpc.base.protocol import BaseRates, ReducedDynamics
from mmpc.errors import SingularityError
from mmpc.native import BaseStep, NativeRobot
from mmpc.robot import Robot

__all__ = ["DiffDriveModel", "RollingResiduals", "UnicycleVelocity"]


class RollingResiduals(NamedTuple):
    """Pure-rolling residuals (rows 2-3 of Λ v, eq. 3.6): wheel-centre forward speed minus rim speed [m/s]."""

    right: float
    left: float


class UnicycleVelocity(NamedTuple):
    """Forward speed of the axle midpoint A and yaw rate (eq. 3.10-3.11)."""

    forward: float  # [m/s]
    yaw_rate: float  # [rad/s]


class DiffDriveModel(PlanarRootLayout):
    """Constrained kinematics and reduced dynamics of a differential-drive base (with any arm on top).

    A :class:`mmpc.base.MobileBase` whose drive inputs are the wheel rates eta[:2] = [phiR_dot, phiL_dot] and
    whose reference point is the axle midpoint A. It is also a plant for the simulator
    (``mmpc.sim.plant.Plant``: ``nw``, ``nu``, ``rates``, ``tangent``, ``joint_velocity``) with w = eta.

    Args:
        robot: a robot loaded with ``root_joint="planar"``; its model is used, its data is not (this object
            keeps its own ``pin.Data``, so it never clobbers the robot's).
        wheel_radius: R [m]. Default: the radius of the wheels' cylinder visual (it is not in the kinematic
            tree); required when the robot has no such visual (TIAGo's wheels are meshes: R = 0.0985 m).
        right_wheel: name of the right driving-wheel joint.
        left_wheel: name of the left driving-wheel joint.

    Raises:
        RobotLoadError: no planar root, a wheel joint is missing or not a 1-DOF joint of the base body, the
            wheel axes are not along the base y axis, or the wheel centres are not on one axle line.
        ParameterError: R is not a positive finite number, or it cannot be read from the visuals.
    """

    geometry: DiffDriveGeometry

    def __init__(
        self,
        robot: Robot,
        wheel_radius: float | None = None,
        right_wheel: str = "wheel_right_joint",
        left_wheel: str = "wheel_left_joint",
    ) -> None:
        g = read_diff_drive_geometry(robot, wheel_radius, right_wheel, left_wheel)
        model = robot.model
        iv_r, iv_l = g.wheel_v_index
        others = g.other_v_index
        yr, yl = g.wheel_y
        signs = g.wheel_signs
        self.robot = robot
        self.model = model
        self.data = model.createData()
        self.geometry = g
        self.nv = model.nv
        self.n_eta = 2 + len(others)
        self.n_drive = 2  # eta[:2]: the wheels
        self.nw = self.n_eta  # mmpc.sim.plant.Plant: size of the velocity-like state w = eta
        self.nu = self.n_eta  # ... and of tau (B̄ = I)
        self._eta_to_v = np.array([iv_r, iv_l, *others])

        R, L = self.geometry.wheel_radius, self.geometry.half_track
        xa, ya = self.geometry.axle_midpoint
        sr, sl = signs
        a, b = 0.5 * R, 0.5 * R / L
        # Body-frame velocity of O and yaw rate per unit wheel rate (eq. 3.11, moved from A to O):
        # u_O = (v + thetadot y_A, -thetadot x_A), v = a (sr phiR_dot + sl phiL_dot), thetadot = b (...).
        self._u = ((sr * (a + b * ya), -sr * b * xa), (sl * (a - b * ya), sl * b * xa))
        self._w = (sr * b, -sl * b)  # thetadot per unit wheel rate
        self._v_of = (sr * a, sl * a)  # forward speed of A per unit wheel rate
        self._yaw_q = self.geometry.yaw_q_index

        # Constant parts of S (wheels and other joints pass through) and of Λ (wheel columns).
        self._S = np.zeros((self.nv, self.n_eta))
        self._S[self._eta_to_v, np.arange(self.n_eta)] = 1.0
        self._S[2, 0], self._S[2, 1] = self._w
        self._lambda_rows = ((xa,), (-yr, iv_r, -sr * R), (-yl, iv_l, -sl * R))
        self._a = np.zeros(self.nv)  # Ṡ eta, only its x, y entries are ever non-zero

        # Recent Pinocchio fills the whole of data.M in crba, older ones only its upper triangle: check once.
        q1 = pin.integrate(model, pin.neutral(model), np.full(model.nv, 0.3))
        M = pin.crba(model, model.createData(), q1)
        self._crba_full = bool(np.allclose(M, M.T))
        native = NativeRobot.create(model)  # the terms in one C++ call, when the kernel is built
        self._native = None if native is None else native.reduced(self._S)
        self._step = None if native is None else native.base_step(self._S, self._u, self._yaw_q)

    # --- kinematics -------------------------------------------------------------------------------
    @property
    def drive_v_index(self) -> tuple[int, ...]:
        """Indices in v of the drive inputs eta[:2]: the (right, left) wheel rates."""
        return self.geometry.wheel_v_index

    @property
    def reference_point(self) -> tuple[float, float]:
        """The axle midpoint A in the base frame [m]: the thesis's offsets of C are measured from it."""
        return self.geometry.axle_midpoint

    def axle_midpoint(self, q: np.ndarray) -> np.ndarray:
        """World position of the axle midpoint A, (x_a, y_a) [m] (eq. 3.1)."""
        th = float(q[self._yaw_q])
        c, s = math.cos(th), math.sin(th)
        xa, ya = self.geometry.axle_midpoint
        return np.array([q[0] + c * xa - s * ya, q[1] + s * xa + c * ya])

    def unicycle_velocity(self, eta: np.ndarray) -> UnicycleVelocity:
        """Forward speed of A [m/s] and yaw rate [rad/s] from the wheel rates (eq. 3.10-3.11)."""
        er, el = float(eta[0]), float(eta[1])
        return UnicycleVelocity(self._v_of[0] * er + self._v_of[1] * el, self._w[0] * er + self._w[1] * el)

    def wheel_rates(self, forward: float, yaw_rate: float) -> np.ndarray:
        """[phiR_dot, phiL_dot] [rad/s] giving A the forward speed [m/s] and the yaw rate [rad/s] (eq. 3.11)."""
        g = self.geometry
        R, L = g.wheel_radius, g.half_track
        sr, sl = g.wheel_signs
        return np.array([sr * (forward + L * yaw_rate) / R, sl * (forward - L * yaw_rate) / R])

    def point_output(self, x_ca: float, y_ca: float) -> DiffDrivePointOutput:
        """The I/O linearization of the point C at (x_c^a, y_c^a) [m] from A in closed form (eq. 3.31-3.36)."""
        return DiffDrivePointOutput(self, x_ca, y_ca)

    def _fill_S(self, q: np.ndarray) -> np.ndarray:
        """The internal S buffer updated at q (only its 2 x 2 block of x, y rows depends on q)."""
        th = float(q[self._yaw_q])
        c, s = math.cos(th), math.sin(th)
        S = self._S
        (ux0, uy0), (ux1, uy1) = self._u
        S[0, 0], S[1, 0] = c * ux0 - s * uy0, s * ux0 + c * uy0
        S[0, 1], S[1, 1] = c * ux1 - s * uy1, s * ux1 + c * uy1
        return S

    def selection_matrix(self, q: np.ndarray) -> np.ndarray:
        """S(q), nv x n_eta, such that v = S(q) eta (eq. 3.21, 3.23 extended to the other joints).

        Columns: eta = [phiR_dot, phiL_dot, other joints...]; the x, y rows are eq. 3.12 (A at O) rotated
        into the world frame, the wheel and other-joint rows are the identity. Units: [m/rad] in the x, y
        rows, [rad/rad] in the others.
        """
        return self._fill_S(q).copy()

    def _yaw_rate(self, eta: np.ndarray) -> float:
        """θ̇ [rad/s] of eta: the wheels' (eq. 3.11)."""
        return self._w[0] * float(eta[0]) + self._w[1] * float(eta[1])

    def eta_from_velocity(self, v: np.ndarray) -> np.ndarray:
        """eta = [phiR_dot, phiL_dot, other joints...] read from a v (the inverse of ``velocity`` on Λ v = 0)."""
        return v[self._eta_to_v].copy()

    def constraint_matrix(self, q: np.ndarray) -> np.ndarray:
        """Λ(q), 3 x nv, with Λ(q) v = 0 for every admissible v (eq. 3.7-3.8).

        Rows: no lateral slip of A (eq. 3.3, [m/s] per unit v), pure rolling of the right then the left
        wheel (eq. 3.6). The other joints' columns are zero (they are unconstrained).
        """
        th = float(q[self._yaw_q])
        c, s = math.cos(th), math.sin(th)
        (xa,), (yr_n, ir, kr), (yl_n, il, kl) = self._lambda_rows
        lam = np.zeros((3, self.nv))
        lam[0, :3] = -s, c, xa
        lam[1, :3] = c, s, yr_n
        lam[2, :3] = c, s, yl_n
        lam[1, ir] = kr
        lam[2, il] = kl
        return lam

    def lateral_slip_velocity(self, q: np.ndarray, v: np.ndarray) -> float:
        """Lateral velocity of A in the base frame [m/s] (row 1 of Λ v, eq. 3.3): zero without slip."""
        th = float(q[self._yaw_q])
        return float(-math.sin(th) * v[0] + math.cos(th) * v[1] + self._lambda_rows[0][0] * v[2])

    def rolling_residuals(self, q: np.ndarray, v: np.ndarray) -> RollingResiduals:
        """Wheel-centre forward speed minus R phi_dot for each wheel [m/s] (rows 2-3 of Λ v, eq. 3.6)."""
        lam = self.constraint_matrix(q)
        r = lam[1:] @ v
        return RollingResiduals(float(r[0]), float(r[1]))

    # --- dynamics ---------------------------------------------------------------------------------
    def input_matrix(self, q: np.ndarray) -> np.ndarray:
        """B̄ = Sᵀ B = I (n_eta x n_eta): tau = [tau_R, tau_L, other joints] is ordered like eta (eq. 3.25)."""
        return np.eye(self.n_eta)

    def _terms(self, q: np.ndarray, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """S (internal buffer), v = S eta, M̄, V̄: one CRBA and one RNEA call (in the native kernel when built)."""
        S = self._fill_S(q)
        if self._native is not None:
            return (S, *self._native(q, eta))
        v = S @ eta
        thd = float(v[2])
        a = self._a
        a[0], a[1] = -thd * v[1], thd * v[0]  # Ṡ eta
        M = pin.crba(self.model, self.data, q)
        if not self._crba_full:
            M = np.triu(M) + np.triu(M, 1).T
        M_bar = S.T @ (M @ S)
        # RNEA(q, v, Ṡ eta) = M Ṡ eta + C(q, v) v + g(q): the whole bracket of V̄ in one call.
        V_bar = S.T @ pin.rnea(self.model, self.data, q, v, a)
        return S, v, M_bar, V_bar

    def reduced_dynamics(self, q: np.ndarray, eta: np.ndarray) -> ReducedDynamics:
        """M̄ = Sᵀ M S [kg m²] and V̄ = Sᵀ (M Ṡ eta + C(q, S eta) S eta + g(q)) [N m] (eq. 3.24-3.25)."""
        _, _, M_bar, V_bar = self._terms(q, eta)
        return ReducedDynamics(M_bar, V_bar)

    def rates(self, q: np.ndarray, eta: np.ndarray, tau: np.ndarray) -> BaseRates:
        """(v, etadot) = (S eta, M̄⁻¹ (tau - V̄)) (eq. 3.27), the ``f(q, w)`` of ``rk4_step`` with w = eta.

        Args:
            q: configuration (nq,).
            eta: reduced velocity (n_eta,) [rad/s].
            tau: wheel torques [tau_R, tau_L] then the other joints' torques (n_eta,) [N m].

        Raises:
            SingularityError: M̄ is not positive definite (a massless chain, for instance).
        """
        _, v, M_bar, V_bar = self._terms(q, eta)
        _, deta, info = lapack.dposv(M_bar, tau - V_bar)
        if info != 0:
            src = self.robot.source.source
            raise SingularityError(f"{src}: reduced inertia M̄ is not positive definite (LAPACK dposv info {info})")
        return BaseRates(v, deta)

    @property
    def has_native_step(self) -> bool:
        """True when :meth:`native_step` runs: the native kernel is built and copied this model, and :meth:`rates`
        is this class's (a subclass that changes the rates, with friction say, integrates them in Python)."""
        return self._step is not None and type(self).rates is DiffDriveModel.rates

    def tracking_geometry(self) -> tuple[BaseStep, tuple[float, ...]] | None:
        """The kernel's step of this model and the constants of its closed-form point output (``unicycle_velocity``,
        ``wheel_rates``: v_of, w, signs, R, L), for a kernel running an I/O-linearizing controller on it
        (mmpc.sim.native_base); ``None`` without the kernel, or in a subclass overriding a method that kernel
        replaces."""
        cls = type(self)
        names = ("unicycle_velocity", "wheel_rates", "inverse_dynamics", "planar_pose", "point_output", "_fill_S")
        if self._step is None or any(getattr(cls, n) is not getattr(DiffDriveModel, n) for n in names):
            return None
        R, L = self.geometry.wheel_radius, self.geometry.half_track
        sr, sl = self.geometry.wheel_signs
        return self._step, (*self._v_of, *self._w, float(sr), float(sl), float(R), float(L))

    def native_base_step(self) -> BaseStep | None:
        """The kernel's step of this plant (:class:`mmpc.sim.native_general.NativeBasePlant`), for the general loop
        to run it with the recording in one call per step; ``None`` unless :attr:`has_native_step` and
        :meth:`native_step` is this class's."""
        if not self.has_native_step or type(self).native_step is not DiffDriveModel.native_step:
            return None
        return self._step

    def native_step(
        self, q: np.ndarray, eta: np.ndarray, tau: np.ndarray, dt: float, rk4: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q⁺, eta⁺, etadot at q) after one step of ``dt`` [s] with ``tau`` held, in one native-kernel call.

        The arithmetic of :func:`mmpc.sim.integrators.rk4_step_rate` (``rk4``) or
        :func:`~mmpc.sim.integrators.semi_implicit_euler_step_rate` on :meth:`rates` and ``pin.integrate``;
        equal to them to round-off (the products and the Cholesky solve are Eigen's, not numpy's and LAPACK's).
        :func:`mmpc.sim.simulate` uses it when :attr:`has_native_step`.

        Raises:
            SingularityError: M̄ is not positive definite at one of the stages.
        """
        if self._step is None:
            raise RuntimeError("the native kernel is not available for this model (see has_native_step)")
        out = self._step(q, eta, tau, dt, rk4)
        if out is None:
            src = self.robot.source.source
            raise SingularityError(f"{src}: reduced inertia M̄ is not positive definite (Cholesky failed)")
        return out

    def inverse_dynamics(self, q: np.ndarray, eta: np.ndarray, deta: np.ndarray) -> np.ndarray:
        """tau = M̄ deta + V̄ [N m] (eq. 3.24, 3.37), the inverse of :meth:`rates`, ordered like eta.

        Computed as Sᵀ RNEA(q, S eta, Ṡ eta + S deta), one RNEA call and no M: RNEA(q, v, a) = M a + C v + g.

        Args:
            q: configuration (nq,).
            eta: reduced velocity (n_eta,) [rad/s].
            deta: reduced acceleration (n_eta,) [rad/s²]: wheels, then the other joints.
        """
        S = self._fill_S(q)
        v = S @ eta
        acc = S @ deta
        acc[0] -= v[2] * v[1]  # + Ṡ eta, whose only non-zero entries are x, y
        acc[1] += v[2] * v[0]
        return S.T @ pin.rnea(self.model, self.data, q, v, acc)

    def closed_form_dynamics(self) -> ClosedFormDynamics | None:
        """This base's reduced dynamics in closed form (:mod:`mmpc.base.diff_drive_closed_form`: constant M̄, V̄
        quadratic in eta, from the model's masses, inertias and placements), or ``None``: the robot has other joints
        than the planar root and the wheels, its wheels are not symmetric about their axes, ..., or a subclass
        overrides a method that form replaces (the dynamics, the rates, the wheels' velocity map).

        Examples:
            >>> import numpy as np
            >>> from mmpc.base import DiffDriveModel
            >>> from mmpc.compose import base_robot
            >>> base = DiffDriveModel(base_robot("diff_drive"))
            >>> cf = base.closed_form_dynamics()
            >>> q, eta = base.robot.neutral(), np.array([2.0, -1.0])
            >>> bool(np.allclose(cf.M_bar, base.reduced_dynamics(q, eta).M_bar, rtol=1e-12))
            True
            >>> bool(np.allclose(cf.V_bar(eta), base.reduced_dynamics(q, eta).V_bar, rtol=1e-12))
            True
        """
        cls = type(self)
        names = ["_terms", "reduced_dynamics", "rates", "native_step", "inverse_dynamics"]
        names += ["unicycle_velocity", "_fill_S"]
        if any(getattr(cls, n) is not getattr(DiffDriveModel, n) for n in names):
            return None
        (ux0, uy0), (ux1, uy1) = self._u
        J = np.array([[ux0, ux1], [uy0, uy1], list(self._w)])
        return closed_form_of(self.model, (0, 1, 2), self.geometry.wheel_v_index, J)[0]

    def kinetic_energy(self, q: np.ndarray, eta: np.ndarray) -> float:
        """½ ηᵀ M̄ η = ½ vᵀ M v [J]."""
        return float(pin.computeKineticEnergy(self.model, self.data, q, self.velocity(q, eta)))
