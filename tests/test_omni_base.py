"""The omnidirectional (mecanum) base, mmpc.base.OmniBase, against oracles independent of its formulas.

* the textbook mecanum inverse kinematics, phidot = (u ∓ w ∓ (l_x + l_y) r) / R (closed form);
* the roller constraints evaluated from Pinocchio's own kinematics (the hub's velocity at the contact point from
  the wheel body's spatial velocity, projected on the roller axis), along simulated runs: zero to 1e-12;
* the constrained Lagrangian of the full model (wheels as joints), M vdot + h = B tau + Λᵀ λ, Λ vdot = −Λ̇ v,
  solved as a KKT system with Pinocchio's M and h and Λ from Pinocchio's Jacobians: vdot = S etadot + Ṡ eta;
* energy: conserved with zero torque, and E(T) − E(0) = ∫ tauᵀ (B̄ᵀ eta) dt with torques.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from mmpc.base import BASE_KINDS, MobileBase, OmniBase, make_base
from mmpc.compose import base_robot, compose_mobile_manipulator
from mmpc.errors import ParameterError, RobotLoadError
from mmpc.sim import SimSettings, simulate

R = 0.1
LX = LY = 0.25
WHEELS = ("front_left", "front_right", "rear_left", "rear_right")


class Torque:
    """A controller with a torque that varies with time (sinusoids, one per actuator)."""

    def __init__(self, amp: np.ndarray, freq: np.ndarray) -> None:
        self.amp, self.freq = amp, freq

    def reset(self, t0, q, w):
        pass

    def __call__(self, t, q, w):
        return self.amp * np.sin(self.freq * t + 0.3)


@pytest.fixture(scope="module")
def bare() -> OmniBase:
    return OmniBase(base_robot("omni", load_visuals=True))


@pytest.fixture(scope="module")
def mm() -> OmniBase:
    robot = compose_mobile_manipulator("ur5", "omni", load_visuals=False)
    return OmniBase(robot, wheel_radius=R)


def roller_slip(base: OmniBase, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Slip speed along each roller axis from Pinocchio's kinematics: v_contact = v_centre + ω × (−R e_z)."""
    model, data = base.model, model_data(base)
    pin.forwardKinematics(model, data, q, v)
    th = q[2]
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    out = []
    for name, sig in zip(WHEELS, (-1, 1, 1, -1), strict=True):
        jid = model.getJointId(f"wheel_{name}_joint")
        vel = pin.getVelocity(model, data, jid, pin.LOCAL_WORLD_ALIGNED)
        contact = vel.linear + np.cross(vel.angular, [0.0, 0.0, -R])
        axis = rot @ np.array([sig * math.sin(math.pi / 4), math.cos(math.pi / 4)])
        out.append(float(contact[:2] @ axis))
    return np.array(out)


_DATA: dict[int, pin.Data] = {}


def model_data(base: OmniBase) -> pin.Data:
    return _DATA.setdefault(id(base.model), base.model.createData())


def constraint_jacobian(base: OmniBase, q: np.ndarray) -> np.ndarray:
    """Λ(q) from Pinocchio's joint Jacobians (the slip speeds of :func:`roller_slip` per unit v)."""
    model, data = base.model, model_data(base)
    pin.computeJointJacobians(model, data, q)
    th = q[2]
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    rows = []
    r = np.array([0.0, 0.0, -R])
    skew = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    for name, sig in zip(WHEELS, (-1, 1, 1, -1), strict=True):
        jid = model.getJointId(f"wheel_{name}_joint")
        J = pin.getJointJacobian(model, data, jid, pin.LOCAL_WORLD_ALIGNED)
        Jc = J[:3] - skew @ J[3:]  # ω × r = −r × ω
        axis = rot @ np.array([sig * math.sin(math.pi / 4), math.cos(math.pi / 4)])
        rows.append(axis @ Jc[:2])
    return np.array(rows)


def test_registered_and_a_mobile_base(bare):
    assert BASE_KINDS["omni"] is OmniBase
    assert isinstance(bare, MobileBase)
    assert isinstance(make_base("omni", bare.robot), OmniBase)
    assert (bare.n_drive, bare.n_eta, bare.nu, bare.nv) == (3, 3, 4, 7)


def test_wheel_rates_are_the_textbook_mecanum_kinematics(bare):
    rng = np.random.default_rng(0)
    q = bare.robot.random_configuration(rng)
    u, w, r = rng.normal(size=3)
    v = bare.velocity(q, np.array([u, w, r]))
    k = (LX + LY) * r
    textbook = np.array([u - w - k, u + w + k, u + w - k, u - w + k]) / R  # FL, FR, RL, RR
    np.testing.assert_allclose(v[list(bare.wheel_v_index)], textbook, rtol=1e-14, atol=1e-14)
    c, s = math.cos(q[2]), math.sin(q[2])
    np.testing.assert_allclose(v[:3], [c * u - s * w, s * u + c * w, r], atol=1e-15)
    np.testing.assert_allclose(bare.eta_from_velocity(v), [u, w, r], atol=1e-13)


@pytest.mark.parametrize("native", [True, False])
def test_roller_constraints_hold_along_a_run(mm, native, monkeypatch):
    """Random state, torques varying in time: Pinocchio's contact slip along each roller axis stays below 1e-12."""
    if not native:
        monkeypatch.setattr(mm, "_step", None)
        monkeypatch.setattr(mm, "_native", None)
    elif not mm.has_native_step:
        pytest.skip("the native kernel is not built")
    rng = np.random.default_rng(1)
    q0 = mm.robot.random_configuration(rng)
    eta0 = rng.normal(0.0, 0.5, mm.n_eta)
    ctrl = Torque(rng.normal(0.0, 3.0, mm.nu), rng.uniform(1.0, 6.0, mm.nu))
    rec = simulate(mm, ctrl, q0, eta0, SimSettings(dt=1e-3, duration=0.4))
    assert np.ptp(rec.q[:, 0]) > 1e-3 and np.ptp(rec.q[:, 2]) > 1e-3  # it moved
    worst = max(np.abs(roller_slip(mm, q, mm.velocity(q, w))).max() for q, w in zip(rec.q, rec.w, strict=True))
    assert worst < 1e-12
    np.testing.assert_allclose(constraint_jacobian(mm, rec.q[-1]), mm.constraint_matrix(rec.q[-1]), atol=1e-14)


def test_reduced_dynamics_equal_the_constrained_lagrangian(mm):
    """etadot from M̄, V̄, B̄ against the KKT solution of the full model with the four roller constraints."""
    model, data = mm.model, mm.model.createData()
    rng = np.random.default_rng(2)
    B = np.zeros((mm.nv, mm.nu))
    B[list(mm.actuated_v_index), np.arange(mm.nu)] = 1.0
    for _ in range(5):
        q = mm.robot.random_configuration(rng)
        eta = rng.normal(size=mm.n_eta)
        tau = rng.normal(0.0, 5.0, mm.nu)
        v = mm.velocity(q, eta)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.rnea(model, data, q, v, np.zeros(mm.nv))
        lam = constraint_jacobian(mm, q)
        eps = 1e-6
        dlam = (
            constraint_jacobian(mm, pin.integrate(model, q, eps * v))
            - constraint_jacobian(mm, pin.integrate(model, q, -eps * v))
        ) / (2 * eps)
        kkt = np.block([[M, lam.T], [lam, np.zeros((4, 4))]])
        sol = np.linalg.solve(kkt, np.concatenate([B @ tau - h, -dlam @ v]))
        vdot = sol[: mm.nv]
        deta = mm.rates(q, eta, tau).deta
        np.testing.assert_allclose(mm.selection_matrix(q) @ deta + mm.S_dot(q, eta) @ eta, vdot, rtol=0, atol=1e-6)
        np.testing.assert_allclose(lam @ mm.selection_matrix(q), 0.0, atol=1e-12)  # S spans the null space of Λ
        red = mm.reduced_dynamics(q, eta)
        np.testing.assert_allclose(
            mm.input_matrix(q) @ mm.inverse_dynamics(q, eta, deta), red.M_bar @ deta + red.V_bar, atol=1e-9
        )


def test_energy_conserved_passive_and_balanced_driven(mm):
    model, data = mm.model, mm.model.createData()

    def energy(rec):
        return np.array(
            [
                pin.computeKineticEnergy(model, data, q, mm.velocity(q, w)) + pin.computePotentialEnergy(model, data, q)
                for q, w in zip(rec.q, rec.w, strict=True)
            ]
        )

    rng = np.random.default_rng(4)
    q0 = mm.robot.random_configuration(rng)
    eta0 = rng.normal(0.0, 0.5, mm.n_eta)
    passive = simulate(mm, Torque(np.zeros(mm.nu), np.ones(mm.nu)), q0, eta0, SimSettings(dt=5e-4, duration=0.5))
    e = energy(passive)
    assert np.abs(e - e[0]).max() < 1e-7 * (1.0 + abs(e[0]))
    ctrl = Torque(rng.normal(0.0, 5.0, mm.nu), rng.uniform(1.0, 6.0, mm.nu))
    driven = simulate(mm, ctrl, q0, eta0, SimSettings(dt=5e-4, duration=0.5))
    e = energy(driven)
    B_bar = mm.input_matrix(q0)
    power = np.array([ctrl(t, q, w) @ (B_bar.T @ w) for t, q, w in zip(driven.t, driven.q, driven.w, strict=True)])
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(driven.t))])
    assert abs(e[-1] - e[0]) > 1.0  # the torques did work
    np.testing.assert_allclose(e - e[0], work, atol=2e-3 * np.abs(work).max())


def test_wheel_wrench_is_the_least_norm_distribution(bare):
    """(F_x, F_y, M_z) from the four torques: a pure forward force is four equal torques F R / 4."""
    q = pin.neutral(bare.model)
    tau = bare.inverse_dynamics(q, np.zeros(3), np.array([1.0, 0.0, 0.0]))
    mass = sum(bare.model.inertias[i].mass for i in range(1, bare.model.njoints))
    # wheel spin inertia adds to the forward inertia: I_axle / R² per wheel
    i_axle = 1.5 * R * R / 2
    np.testing.assert_allclose(tau, (mass + 4 * i_axle / R**2) * R / 4, rtol=1e-12)
    np.testing.assert_allclose(bare.wheel_wrench(tau)[1:], 0.0, atol=1e-12)


def test_bad_geometry_is_an_error(bare):
    with pytest.raises(ParameterError, match="four distinct wheel joint names"):
        OmniBase(bare.robot, wheel_joints=("wheel_front_left_joint",) * 4)
    with pytest.raises(RobotLoadError, match="no wheel joint 'nope'"):
        OmniBase(bare.robot, wheel_joints=("nope", "wheel_front_right_joint", "wheel_rear_left_joint", "x"))
    with pytest.raises(ParameterError, match="roller_angle"):
        OmniBase(bare.robot, roller_angle=0.0)
    with pytest.raises(RobotLoadError, match="unknown parameter"):
        base_robot("omni", {"wheel_diameter": 0.2})
    assert OmniBase(base_robot("omni", {"wheel_radius": 0.07})).geometry.wheel_radius == 0.07


def test_native_step_equals_the_python_rk4_step(mm, monkeypatch):
    """The kernel's mmpc_base_step with the generalised force B̄ tau equals the Python RK4 on rates()."""
    if not mm.has_native_step:
        pytest.skip("the native kernel is not built")
    from mmpc.sim.integrators import rk4_step_rate

    rng = np.random.default_rng(5)
    q, eta, tau = mm.robot.random_configuration(rng), rng.normal(size=mm.n_eta), rng.normal(0.0, 5.0, mm.nu)
    qn, en, deta = mm.native_step(q, eta, tau, 1e-3, True)
    monkeypatch.setattr(mm, "_native", None)
    np.testing.assert_allclose(deta, mm.rates(q, eta, tau).deta, rtol=1e-12, atol=1e-12)
    q_py, e_py, _ = rk4_step_rate(
        q, eta, 1e-3, lambda qq, ww: tuple(mm.rates(qq, ww, tau)), lambda qq, dv: pin.integrate(mm.model, qq, dv)
    )
    np.testing.assert_allclose(qn, q_py, atol=1e-13)
    np.testing.assert_allclose(en, e_py, atol=1e-12)


def test_omni_base_urdf_path_equals_the_kind_and_reloads(tmp_path):
    """The built-in kind with base_params, its URDF given as a base path (four wheel_joints in a spec), and the
    composition reloaded from its source: the same dynamics."""
    from mmpc.app.spec import load_spec
    from mmpc.app.tasks.mm_bases import base_kind, mobile_base
    from mmpc.compose import OmniBaseParams, omni_base_urdf
    from mmpc.robot import reload_robot

    (tmp_path / "omni.urdf").write_text(omni_base_urdf(OmniBaseParams(chassis_mass=12.0, wheel_radius=0.08)))
    by_kind = compose_mobile_manipulator(
        "panda", "omni", base_params={"chassis_mass": 12.0, "wheel_radius": 0.08}, load_visuals=False
    )
    by_path = compose_mobile_manipulator("panda", tmp_path / "omni.urdf")
    again = reload_robot(by_kind.source)
    q = by_kind.random_configuration(np.random.default_rng(0))
    for other in (by_path, again):
        np.testing.assert_allclose(other.mass_matrix(q), by_kind.mass_matrix(q), atol=1e-12)
    assert OmniBase(by_path).geometry.wheel_radius == 0.08  # read from the wheels' cylinder visuals
    names = '["wheel_front_left_joint", "wheel_front_right_joint", "wheel_rear_left_joint", "wheel_rear_right_joint"]'
    (tmp_path / "spec.toml").write_text(
        f'[robot]\narm = "panda"\nbase = "omni.urdf"\nwheel_joints = {names}\n\n[task]\nkind = "base"\n'
        'p_start = [0.0, 0.0]\np_goal = [1.0, 0.0]\nreference = "step"\nduration = 1.0\n\n'
        '[controller]\nkind = "fl-pd"\nkp = 4.0\nkd = 4.0\n'
    )
    spec = load_spec(tmp_path / "spec.toml")
    assert base_kind(spec) == "omni" and isinstance(mobile_base(spec, by_path), OmniBase)
