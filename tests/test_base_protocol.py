"""The MobileBase protocol is sufficient for a second base kind: a holonomic base written here, in the tests.

``HolonomicBase`` is the smallest kind: a planar root with x, y and yaw fully actuated, S = I on the root (and
on the other joints), eta = v, B̄ = I. It runs in :func:`mmpc.sim.simulate` and under :class:`IOTracking`
unchanged. Oracles: Pinocchio's kinetic + potential energy along a passive run (conserved), and the analytic
error of the critically damped outer law, e(t) = e0 (1 + ω t) exp(−ω t), for the linearized output.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from mmpc import Robot, load_robot
from mmpc.base import BASE_KINDS, BaseRates, DiffDriveModel, MobileBase, ReducedDynamics, make_base, register_base_kind
from mmpc.control.base_constrained import BaseConstrainedMPC
from mmpc.control.base_tracking import IOTracking
from mmpc.control.io_linearization import IOLinearization
from mmpc.control.laws import PDLaw
from mmpc.errors import ParameterError
from mmpc.plan.trajectory import JointSetpoint
from mmpc.sim import SimSettings, simulate

URDF = Path(__file__).resolve().parents[1] / "urdf"


class HolonomicBase:
    """A holonomic base: the planar root's x, y, yaw are all actuated, so S = I and eta = v (tau = B̄ tau)."""

    n_drive = 3
    reference_point = (0.0, 0.0)
    has_native_step = False

    def __init__(self, robot: Robot) -> None:
        self.robot, self.model, self.data = robot, robot.model, robot.model.createData()
        self.nv = self.n_eta = self.nw = self.nu = robot.nv
        self.drive_v_index, self.other_v_index = (0, 1, 2), tuple(range(3, robot.nv))

    def heading(self, q: np.ndarray) -> float:
        return float(q[2])

    def planar_pose(self, q: np.ndarray) -> np.ndarray:
        return np.array(q[:3], dtype=float)

    def planar_jacobian(self, q: np.ndarray) -> np.ndarray:
        return np.eye(3, self.nv)

    def planar_drift(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        return np.zeros(3)

    def selection_matrix(self, q: np.ndarray) -> np.ndarray:
        return np.eye(self.nv)

    def S_dot(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        return np.zeros((self.nv, self.nv))

    def velocity(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        return np.array(eta, dtype=float)

    def eta_from_velocity(self, v: np.ndarray) -> np.ndarray:
        return np.array(v, dtype=float)

    tangent = joint_velocity = velocity

    def input_matrix(self, q: np.ndarray) -> np.ndarray:
        return np.eye(self.nv)

    def reduced_dynamics(self, q: np.ndarray, eta: np.ndarray) -> ReducedDynamics:
        M = pin.crba(self.model, self.data, q)
        M = np.triu(M) + np.triu(M, 1).T
        return ReducedDynamics(M, pin.rnea(self.model, self.data, q, eta, np.zeros(self.nv)).copy())

    def inverse_dynamics(self, q: np.ndarray, eta: np.ndarray, deta: np.ndarray) -> np.ndarray:
        return pin.rnea(self.model, self.data, q, eta, deta).copy()

    def kinetic_energy(self, q: np.ndarray, eta: np.ndarray) -> float:
        return float(pin.computeKineticEnergy(self.model, self.data, q, eta))

    def rates(self, q: np.ndarray, eta: np.ndarray, tau: np.ndarray) -> BaseRates:
        return BaseRates(np.array(eta, dtype=float), pin.aba(self.model, self.data, q, eta, tau).copy())

    def native_step(self, q, eta, tau, dt, rk4):
        raise RuntimeError("no native step")


class Zero:
    """A controller giving zero torque."""

    def __init__(self, n: int) -> None:
        self.n = n

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        pass

    def __call__(self, t: float, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        return np.zeros(self.n)


@pytest.fixture(scope="module")
def robot() -> Robot:
    return load_robot(URDF / "mmr_6dof.urdf", root_joint="planar")


def test_both_kinds_implement_the_protocol(robot):
    assert isinstance(HolonomicBase(robot), MobileBase)
    assert isinstance(DiffDriveModel(robot), MobileBase)
    assert not isinstance(Zero(2), MobileBase)


def test_registry_builds_known_kinds_and_names_them_when_unknown(robot, monkeypatch):
    assert isinstance(make_base("diff_drive", robot, wheel_radius=0.15), DiffDriveModel)
    with pytest.raises(ParameterError, match=r"unknown base kind 'tracked': known kinds are diff_drive, omni") as exc:
        make_base("tracked", robot)
    assert "\n" not in str(exc.value)
    monkeypatch.setitem(BASE_KINDS, "holonomic_test", HolonomicBase)
    assert isinstance(make_base("holonomic_test", robot), HolonomicBase)
    with pytest.raises(ParameterError, match="already registered"):
        register_base_kind("diff_drive", HolonomicBase)


def test_passive_holonomic_base_conserves_energy(robot):
    """Zero torque in the simulator: kinetic + potential energy (Pinocchio's) stays constant."""
    base = HolonomicBase(robot)
    rng = np.random.default_rng(3)
    q0 = robot.random_configuration(rng)
    eta0 = rng.normal(0.0, 0.5, base.n_eta)
    rec = simulate(base, Zero(base.nu), q0, eta0, SimSettings(dt=1e-3, duration=1.0))
    model, data = robot.model, robot.model.createData()
    energy = np.array(
        [
            pin.computeKineticEnergy(model, data, q, w) + pin.computePotentialEnergy(model, data, q)
            for q, w in zip(rec.q, rec.w, strict=True)
        ]
    )
    assert np.ptp(rec.q[:, 2]) > 0.05 and np.abs(rec.w[-1] - eta0).max() > 1e-3  # it moved, and not trivially
    assert np.abs(energy - energy[0]).max() < 1e-8 * (1.0 + abs(energy[0]))


def test_io_tracking_drives_the_holonomic_base(robot):
    """ÿ = a_cmd through IOTracking (least-norm drive inputs): the output error is the law's analytic one."""
    base = HolonomicBase(robot)
    io = IOLinearization(base, 0.3, 0.1)
    assert io.decoupling_matrix(pin.neutral(robot.model)).shape == (2, 3)
    omega = 5.0
    goal = np.array([1.0, -0.5])
    ctrl = IOTracking(io, PDLaw.create(omega**2, 2.0 * omega, 2), JointSetpoint(goal))
    q0 = pin.neutral(robot.model)
    q0[2] = 0.4
    dt = 2e-4
    rec = simulate(base, ctrl, q0, np.zeros(base.n_eta), SimSettings(dt=dt, duration=1.5))
    e0 = goal - io.output(q0)
    e = e0 * ((1.0 + omega * rec.t) * np.exp(-omega * rec.t))[:, None]
    np.testing.assert_allclose(goal - rec.y, e, atol=5e-4 * np.abs(e0).max())  # zero-order hold: O(dt)
    assert np.ptp(rec.q[:, 2]) > 1e-3  # the heading took its (least-norm) share of the motion
    arm = np.asarray(base.other_v_index)
    assert np.abs(rec.q[:, arm] - q0[arm]).max() < 0.05  # the arm is held by IOTracking's PD


def test_diff_drive_only_consumers_refuse_another_kind(robot):
    io = IOLinearization(HolonomicBase(robot), 0.3, 0.0)
    with pytest.raises(ParameterError, match="2 drive inputs"):
        BaseConstrainedMPC(io, JointSetpoint([0.0, 0.0]), 81.0, 12.7, 5, 0.02, 150.0)


def test_the_diff_drive_closed_form_equals_the_generic_linearization():
    """The differential drive's closed-form Γ, Γ̇ eta, ydot and Γ⁻¹ (eq. 3.31-3.36) against the generic form from
    the rows of S and Ṡ eta, at random states of the mobile manipulator (an arm on the base)."""
    from mmpc.base.diff_drive_output import DiffDrivePointOutput

    robot = load_robot(URDF / "mmr_6dof.urdf", root_joint="planar", load_visuals=True)
    base = DiffDriveModel(robot)
    io = IOLinearization(base, 0.3, -0.12)
    assert isinstance(base.point_output(0.3, -0.12), DiffDrivePointOutput)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = pin.neutral(base.model)
        q[:3] = rng.uniform(-3.0, 3.0, 3)
        eta = rng.normal(0.0, 2.0, base.n_eta)
        a_cmd = rng.normal(0.0, 1.0, 2)
        np.testing.assert_allclose(io.decoupling_matrix(q), io.generic_gamma(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(io.output_velocity(q, eta), io.generic_velocity(q, eta), rtol=0, atol=1e-12)
        np.testing.assert_allclose(io.decoupling_drift(q, eta), io.generic_drift(q, eta), rtol=0, atol=1e-11)
        np.testing.assert_allclose(
            io.wheel_inputs(q, eta, a_cmd), io.generic_inputs(q, eta, a_cmd), rtol=1e-10, atol=1e-10
        )
        gamma = io.decoupling_matrix(q)
        u = io.wheel_inputs(q, eta, a_cmd)
        np.testing.assert_allclose(gamma @ u + io.decoupling_drift(q, eta), a_cmd, atol=1e-12)
