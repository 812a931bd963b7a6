"""Differential-drive base (thesis ch. 3): constraints, S(q), reduced dynamics, I/O linearization.

Oracles: the thesis's closed forms (eq. 3.12, 3.17, 3.18, 3.20, 3.33) as corrected in docs/errata.md,
Pinocchio's own contact-point velocities, finite differences along ``pin.integrate`` and energy.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from mmpc import Robot, load_robot
from mmpc.base import DiffDriveModel
from mmpc.control.io_linearization import IOLinearization
from mmpc.errors import ParameterError, RobotLoadError, SingularityError
from mmpc.sim.integrators import rk4_step

URDF = Path(__file__).resolve().parents[1] / "urdf"
TIAGO_WHEEL_RADIUS = 0.0985  # [m] PMB2 base (its wheels are meshes, so R must be given)


@pytest.fixture(scope="module")
def ddmr():
    return DiffDriveModel(load_robot(URDF / "ddmr.urdf", root_joint="planar"))


@pytest.fixture(scope="module")
def mmr():
    return DiffDriveModel(load_robot(URDF / "mmr_6dof.urdf", root_joint="planar"))


@pytest.fixture(scope="module")
def tiago():
    robot = load_robot("tiago_no_hand", root_joint="planar", load_visuals=False)
    return DiffDriveModel(robot, wheel_radius=TIAGO_WHEEL_RADIUS)


@pytest.fixture(scope="module")
def offset_axle():
    """ddmr.urdf with the axle moved to A = (0.05, 0.02) in the base frame and the left wheel axis along -y."""
    robot = load_robot(URDF / "ddmr.urdf", root_joint="planar", load_visuals=False)
    model = robot.model.copy()
    for name, flip in (("wheel_right_joint", False), ("wheel_left_joint", True)):
        jid = model.getJointId(name)
        placement = model.jointPlacements[jid].copy()
        placement.translation = placement.translation + np.array([0.05, 0.02, 0.0])
        if flip:  # turned by pi about z: same centre, axis -y, so a positive angle rolls backwards
            placement.rotation = pin.utils.rotate("z", np.pi) @ placement.rotation
        model.jointPlacements[jid] = placement
    return DiffDriveModel(Robot(model, None, robot.source), wheel_radius=0.15)


@pytest.fixture(params=["ddmr", "mmr", "tiago", "offset_axle"])
def base(request):
    return request.getfixturevalue(request.param)


def random_state(base: DiffDriveModel, rng: np.random.Generator, scale: float = 2.0):
    q = base.robot.random_configuration(rng)
    q[:2] = rng.uniform(-2.0, 2.0, 2)  # keep x, y [m] moderate: finite differences of y(q) lose digits at 1e3
    eta = rng.normal(0.0, scale, base.n_eta)
    return q, eta


# --- thesis oracle (ddmr.urdf), in the thesis's order q = [x_a, y_a, theta, phi_R, phi_L] -----------------
def thesis_parameters(base: DiffDriveModel) -> dict[str, float]:
    """m_c, I_c, m_w, I_w, I_m (eq. 3.15), d, R, L read from the model (d: A to the chassis centre of mass)."""
    model = base.model
    chassis = model.inertias[3]  # body of the root yaw joint
    wheel = model.inertias[model.getJointId("wheel_right_joint")]  # axle along its y
    return {
        "m_c": chassis.mass,
        "I_c": chassis.inertia[2, 2],
        "d": chassis.lever[0] - base.geometry.axle_midpoint[0],
        "m_w": wheel.mass,
        "I_w": wheel.inertia[1, 1],
        "I_m": wheel.inertia[2, 2],
        "R": base.geometry.wheel_radius,
        "L": base.geometry.half_track,
    }


def thesis_M(th: float, p: dict[str, float], coupling: str = "m_c") -> np.ndarray:
    """Eq. 3.17 with I, m_T of eq. 3.20; ``coupling="m_T"`` is the printed (wrong) off-diagonal mass."""
    m_T = p["m_c"] + 2 * p["m_w"]
    inertia = p["I_c"] + p["m_c"] * p["d"] ** 2 + 2 * p["m_w"] * p["L"] ** 2 + 2 * p["I_m"]
    k = (m_T if coupling == "m_T" else p["m_c"]) * p["d"]
    s, c = np.sin(th), np.cos(th)
    return np.array(
        [
            [m_T, 0, -k * s, 0, 0],
            [0, m_T, k * c, 0, 0],
            [-k * s, k * c, inertia, 0, 0],
            [0, 0, 0, p["I_w"], 0],
            [0, 0, 0, 0, p["I_w"]],
        ]
    )


def thesis_V(th: float, qd: np.ndarray, p: dict[str, float], coupling: str = "m_c") -> np.ndarray:
    """The 5-vector that eq. 3.18 should be: V = C(q, qdot) qdot = -k thetadot² (cos, sin, 0, 0, 0), k = m_c d."""
    k = (p["m_c"] + 2 * p["m_w"] if coupling == "m_T" else p["m_c"]) * p["d"]
    return -k * qd[2] ** 2 * np.array([np.cos(th), np.sin(th), 0.0, 0.0, 0.0])


def thesis_S_axle(th: float, p: dict[str, float]) -> np.ndarray:
    """S for the axle-midpoint coordinates of eq. 3.9: eq. 3.12 stacked on the identity (what eq. 3.23 must be)."""
    R, L = p["R"], p["L"]
    c, s = np.cos(th), np.sin(th)
    return np.array([[R / 2 * c, R / 2 * c], [R / 2 * s, R / 2 * s], [R / (2 * L), -R / (2 * L)], [1, 0], [0, 1]])


def thesis_S_printed(th: float, p: dict[str, float]) -> np.ndarray:
    """Eq. 3.23 as printed (it holds for the coordinates of C, not of A)."""
    R, L, d = p["R"], p["L"], p["d"]
    c, s = np.cos(th), np.sin(th)
    k = R / (2 * L)
    return np.array(
        [
            [k * (L * c - d * s), k * (L * c + d * s)],
            [k * (L * s + d * c), k * (L * s - d * c)],
            [k, -k],
            [1, 0],
            [0, 1],
        ]
    )


def perm_thesis(base: DiffDriveModel) -> list[int]:
    """v index of each thesis coordinate [x, y, theta, phi_R, phi_L]."""
    return [0, 1, 2, *base.wheel_v_index]


# --- geometry and validation -------------------------------------------------------------------------------
def test_geometry_and_ordering(ddmr, mmr, tiago):
    g = ddmr.geometry
    assert (g.wheel_radius, g.half_track, g.axle_midpoint, g.wheel_signs) == (0.15, 0.3, (0.0, 0.0), (1.0, 1.0))
    assert g.wheel_v_index == (4, 3)  # Pinocchio: v = [x, y, theta, phi_L, phi_R]; eta = [phi_R, phi_L]
    assert mmr.geometry.wheel_v_index == (10, 9) and mmr.geometry.other_v_index == tuple(range(3, 9))
    assert tiago.n_eta == 12 and tiago.geometry.half_track == pytest.approx(0.2022)
    assert thesis_parameters(ddmr)["d"] == pytest.approx(0.1)
    rng = np.random.default_rng(0)
    for base in (ddmr, mmr, tiago):
        q, eta = random_state(base, rng)
        np.testing.assert_array_equal(base.eta_from_velocity(base.velocity(q, eta)), eta)
        fwd, yaw_rate = base.unicycle_velocity(eta)
        np.testing.assert_allclose(base.wheel_rates(fwd, yaw_rate), eta[:2], rtol=1e-14)
        assert base.heading(q) == q[2] and base.nw == base.nu == base.n_eta
        np.testing.assert_array_equal(base.tangent(q, eta), base.joint_velocity(q, eta))
        np.testing.assert_array_equal(base.axle_midpoint(q), q[:2])


def test_offset_axle_and_flipped_wheel(offset_axle):
    g = offset_axle.geometry
    assert g.axle_midpoint == pytest.approx((0.05, 0.02)) and g.wheel_signs == (1.0, -1.0)
    assert g.half_track == pytest.approx(0.3)
    rng = np.random.default_rng(11)
    q, eta = random_state(offset_axle, rng)
    fwd = offset_axle.unicycle_velocity(eta).forward
    assert fwd == pytest.approx(0.15 * (eta[0] - eta[1]) / 2, rel=1e-12)
    c, s = np.cos(q[2]), np.sin(q[2])
    np.testing.assert_allclose(
        offset_axle.axle_midpoint(q), q[:2] + np.array([0.05 * c - 0.02 * s, 0.05 * s + 0.02 * c])
    )
    np.testing.assert_allclose(
        IOLinearization(offset_axle, 0.2).output(q), q[:2] + np.array([0.25 * c - 0.02 * s, 0.25 * s + 0.02 * c])
    )
    _, _, energy, worst = simulate_passive(offset_axle, q, eta, seconds=0.5)
    assert worst < 1e-9 and np.ptp(energy) < 1e-9 * offset_axle.kinetic_energy(q, eta)


def test_wheel_radius_from_visual_or_required():
    robot = load_robot(URDF / "ddmr.urdf", root_joint="planar", load_visuals=False)
    with pytest.raises(ParameterError, match="wheel_radius"):
        DiffDriveModel(robot)
    assert DiffDriveModel(robot, wheel_radius=0.2).geometry.wheel_radius == 0.2
    with pytest.raises(ParameterError, match="positive"):
        DiffDriveModel(robot, wheel_radius=-0.1)


def test_structure_errors():
    with pytest.raises(RobotLoadError, match="root_joint='planar'"):
        DiffDriveModel(load_robot(URDF / "ddmr.urdf"), wheel_radius=0.15)
    robot = load_robot(URDF / "ddmr.urdf", root_joint="planar")
    with pytest.raises(RobotLoadError, match="no wheel joint 'rear_wheel'"):
        DiffDriveModel(robot, right_wheel="rear_wheel")
    with pytest.raises(RobotLoadError, match="left wheel at larger y"):
        DiffDriveModel(robot, right_wheel="wheel_left_joint", left_wheel="wheel_right_joint")


# --- kinematics ---------------------------------------------------------------------------------------------
def test_S_spans_null_space_of_lambda(base):
    rng = np.random.default_rng(1)
    R = base.geometry.wheel_radius
    model, data = base.model, base.model.createData()
    for _ in range(20):
        q, eta = random_state(base, rng)
        S, lam = base.selection_matrix(q), base.constraint_matrix(q)
        assert S.shape == (base.nv, base.n_eta) and lam.shape == (3, base.nv)
        np.testing.assert_allclose(lam @ S, 0.0, atol=1e-15)
        assert np.linalg.matrix_rank(S) == base.n_eta == base.nv - np.linalg.matrix_rank(lam)
        # Independent check: Pinocchio's velocity of each wheel's ground contact point is zero.
        v = S @ eta
        pin.forwardKinematics(model, data, q, v)
        for name in ("wheel_right_joint", "wheel_left_joint"):
            vel = pin.getVelocity(model, data, model.getJointId(name), pin.LOCAL_WORLD_ALIGNED)
            contact = vel.linear + np.cross(vel.angular, [0.0, 0.0, -R])
            np.testing.assert_allclose(contact, 0.0, atol=1e-13)
        assert abs(base.lateral_slip_velocity(q, v)) < 1e-15
        assert np.allclose(base.rolling_residuals(q, v), 0.0, atol=1e-15)
        # A lateral push of the base is slip, spinning one wheel in place is not rolling.
        lateral = np.r_[-np.sin(q[2]), np.cos(q[2]), np.zeros(base.nv - 2)]
        assert base.lateral_slip_velocity(q, lateral) == pytest.approx(1.0, abs=1e-15)
        spin = np.zeros(base.nv)
        spin[base.wheel_v_index[0]] = 1.0
        sign_r = base.geometry.wheel_signs[0]
        assert base.rolling_residuals(q, spin) == pytest.approx((-sign_r * R, 0.0), abs=1e-15)


def test_thesis_S_and_lambda(ddmr):
    """Eq. 3.8 holds; eq. 3.23 as printed violates its first row by R d / 2L (it is S for C, not A)."""
    p = thesis_parameters(ddmr)
    perm = perm_thesis(ddmr)
    for th in np.linspace(-3, 3, 7):
        q = pin.neutral(ddmr.model)
        q[2] = th
        lam = ddmr.constraint_matrix(q)[:, perm]
        s, c = np.sin(th), np.cos(th)
        R, L = p["R"], p["L"]
        np.testing.assert_allclose(lam, [[-s, c, 0, 0, 0], [c, s, L, -R, 0], [c, s, -L, 0, -R]], atol=1e-15)
        np.testing.assert_allclose(ddmr.selection_matrix(q)[perm], thesis_S_axle(th, p), atol=1e-15)
        bad = lam @ thesis_S_printed(th, p)
        np.testing.assert_allclose(bad[0], R * p["d"] / (2 * L) * np.array([1, -1]), atol=1e-15)
        np.testing.assert_allclose(bad[1:], 0.0, atol=1e-15)


def test_S_dot_by_finite_differences(base):
    rng = np.random.default_rng(2)
    eps = 1e-6
    for _ in range(5):
        q, eta = random_state(base, rng)
        v = base.velocity(q, eta)
        fd = (
            base.selection_matrix(pin.integrate(base.model, q, eps * v))
            - base.selection_matrix(pin.integrate(base.model, q, -eps * v))
        ) / (2 * eps)
        np.testing.assert_allclose(base.S_dot(q, eta), fd, atol=1e-8)


# --- dynamics -----------------------------------------------------------------------------------------------
def test_mass_matrix_and_bias_match_corrected_thesis(ddmr):
    """Pinocchio's M and C qdot equal eq. 3.17/3.18 once the coupling mass is m_c (not m_T) and V is a vector."""
    p = thesis_parameters(ddmr)
    perm = perm_thesis(ddmr)
    robot = ddmr.robot
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = robot.random_configuration(rng)
        qd = rng.normal(0, 2, 5)  # any velocity, admissible or not
        v = np.empty(5)
        v[perm] = qd
        M = robot.mass_matrix(q)[np.ix_(perm, perm)]
        np.testing.assert_allclose(M, thesis_M(q[2], p), atol=1e-12)
        assert np.abs(M - thesis_M(q[2], p, coupling="m_T")).max() > 0.01
        np.testing.assert_allclose(robot.nonlinear_effects(q, v)[perm], thesis_V(q[2], qd, p), atol=1e-12)


def test_reduced_dynamics_match_thesis_closed_form(ddmr):
    p = thesis_parameters(ddmr)
    R, L, d, m_c = p["R"], p["L"], p["d"], p["m_c"]
    m_T = m_c + 2 * p["m_w"]
    inertia = p["I_c"] + m_c * d**2 + 2 * p["m_w"] * L**2 + 2 * p["I_m"]
    k = R**2 / (4 * L**2)
    M_bar_closed = np.array(
        [
            [k * (m_T * L**2 + inertia) + p["I_w"], k * (m_T * L**2 - inertia)],
            [0, k * (m_T * L**2 + inertia) + p["I_w"]],
        ]
    )
    M_bar_closed[1, 0] = M_bar_closed[0, 1]
    robot = ddmr.robot
    rng = np.random.default_rng(4)
    for _ in range(20):
        q, eta = random_state(ddmr, rng)
        th = q[2]
        S = thesis_S_axle(th, p)
        qd = S @ eta
        S_dot = qd[2] * R / 2 * np.array([[-np.sin(th)] * 2, [np.cos(th)] * 2, [0, 0], [0, 0], [0, 0]])
        M_bar, V_bar = ddmr.reduced_dynamics(q, eta)
        # eq. 3.25 reduced from the corrected eq. 3.17/3.18 ...
        M = thesis_M(th, p)
        np.testing.assert_allclose(M_bar, S.T @ M @ S, atol=1e-12)
        np.testing.assert_allclose(V_bar, S.T @ (M @ S_dot @ eta + thesis_V(th, qd, p)), atol=1e-12)
        # ... in closed form: M̄ is constant, V̄ = (R² m_c d thetadot / 2L) [eta_L, -eta_R] (energy-neutral) ...
        np.testing.assert_allclose(M_bar, M_bar_closed, atol=1e-12)
        np.testing.assert_allclose(V_bar, R**2 * m_c * d * qd[2] / (2 * L) * np.array([eta[1], -eta[0]]), atol=1e-12)
        # ... and the printed coupling m_T d gives a different V̄.
        V_printed = S.T @ (thesis_M(th, p, "m_T") @ S_dot @ eta + thesis_V(th, qd, p, "m_T"))
        assert np.abs(V_printed - V_bar).max() > 1e-3 * np.abs(V_bar).max()
        # Same as the textbook S^T (M Ṡ eta + nle(q, S eta)) with Robot's CRBA / nonLinearEffects.
        Sp, v = ddmr.selection_matrix(q), ddmr.velocity(q, eta)
        ref = Sp.T @ (robot.mass_matrix(q) @ ddmr.S_dot(q, eta) @ eta + robot.nonlinear_effects(q, v))
        np.testing.assert_allclose(V_bar, ref, atol=1e-12)


def test_mmr_reduced_model_symmetric_positive_definite(mmr):
    robot = mmr.robot
    rng = np.random.default_rng(5)
    for _ in range(20):
        q, eta = random_state(mmr, rng)
        M_bar, V_bar = mmr.reduced_dynamics(q, eta)
        assert M_bar.shape == (8, 8) and V_bar.shape == (8,)
        np.testing.assert_allclose(M_bar, M_bar.T, atol=1e-14)
        assert np.linalg.eigvalsh(M_bar).min() > 1e-6
        S, v = mmr.selection_matrix(q), mmr.velocity(q, eta)
        ref = S.T @ (robot.mass_matrix(q) @ mmr.S_dot(q, eta) @ eta + robot.nonlinear_effects(q, v))
        np.testing.assert_allclose(V_bar, ref, atol=1e-11)
        # rates agree with the full constrained dynamics: M a + nle = tau_full + Λᵀ λ, Λ a + Λ̇ v = 0.
        tau = rng.normal(0, 5, mmr.n_eta)
        dq, deta = mmr.rates(q, eta, tau)
        np.testing.assert_allclose(dq, v, atol=0)
        np.testing.assert_allclose(M_bar @ deta + V_bar, tau, atol=1e-10)


def simulate_passive(base: DiffDriveModel, q, eta, seconds: float, dt: float = 1e-3):
    tau = np.zeros(base.n_eta)
    robot = base.robot
    energy, worst_residual = [], 0.0
    for _ in range(round(seconds / dt)):
        q, eta = rk4_step(q, eta, dt, lambda q, e: base.rates(q, e, tau), robot.integrate)
        v = base.velocity(q, eta)
        worst_residual = max(
            worst_residual,
            abs(base.lateral_slip_velocity(q, v)),
            *map(abs, base.rolling_residuals(q, v)),
        )
        energy.append(base.kinetic_energy(q, eta) + robot.potential_energy(q))
    return q, eta, np.array(energy), worst_residual


def test_passive_ddmr_keeps_constraints_and_energy(ddmr):
    rng = np.random.default_rng(6)
    q0 = ddmr.robot.random_configuration(rng)
    eta0 = rng.uniform(-5.0, 5.0, 2)
    t0 = ddmr.kinetic_energy(q0, eta0)
    e0 = t0 + ddmr.robot.potential_energy(q0)  # constant potential: the base stays on the ground
    q, eta, energy, worst = simulate_passive(ddmr, q0, eta0, seconds=5.0)
    assert worst < 1e-9
    assert np.abs(energy - e0).max() / t0 < 1e-6
    # The base did move (translation [m] + rotation [rad]), and the gyroscopic V̄ changed the wheel rates.
    assert np.linalg.norm(q[:2] - q0[:2]) + abs(q[2] - q0[2]) > 0.1 and abs(eta - eta0).max() > 1e-3


def test_passive_mmr_conserves_energy(mmr):
    rng = np.random.default_rng(7)
    q0 = mmr.robot.random_configuration(rng)
    eta0 = np.r_[rng.uniform(-3, 3, 2), rng.normal(0, 0.5, 6)]
    _, _, energy, worst = simulate_passive(mmr, q0, eta0, seconds=2.0)
    e0 = mmr.kinetic_energy(q0, eta0) + mmr.robot.potential_energy(q0)
    assert worst < 1e-9
    assert np.abs(energy - e0).max() / max(abs(e0), mmr.kinetic_energy(q0, eta0)) < 1e-6


# --- input-output linearization ------------------------------------------------------------------------------
def thesis_gamma_printed(th: float, p: dict[str, float], x_ca: float, y_ca: float) -> np.ndarray:
    """Eq. 3.33 as printed, x_c^a measured from the centre of mass (its d + x_c^a is the offset from A)."""
    R, L, dx = p["R"], p["L"], p["d"] + x_ca
    cs = np.array([np.cos(th), np.sin(th)])
    rows = np.array([[L - y_ca, -dx], [L + y_ca, dx], [L - y_ca, dx], [L + y_ca, -dx]]) @ cs
    return R / (2 * L) * rows.reshape(2, 2)


def test_gamma_is_output_jacobian_times_S_and_errata(ddmr, mmr):
    p = thesis_parameters(ddmr)
    rng = np.random.default_rng(8)
    for base in (ddmr, mmr):
        io = IOLinearization(base, x_ca=0.4, y_ca=-0.1)
        for _ in range(10):
            q, eta = random_state(base, rng)
            gamma = io.decoupling_matrix(q)
            # ydot along v = S eta by central differences of y(q) on the manifold.
            v, eps = base.velocity(q, eta), 1e-6
            fd = (
                io.output(pin.integrate(base.model, q, eps * v)) - io.output(pin.integrate(base.model, q, -eps * v))
            ) / (2 * eps)
            np.testing.assert_allclose(io.output_velocity(q, eta), fd, atol=1e-8)
            np.testing.assert_allclose(gamma @ eta[:2], fd, atol=1e-8)
            R, L = p["R"], p["L"]
            assert np.linalg.det(gamma) == pytest.approx(-(R**2) * io.x_ca / (2 * L), rel=1e-12)
    # Thesis eq. 3.33: row 1 is right (offset from C = x_c^a - d), row 2 has cos and sin swapped.
    io = IOLinearization(ddmr, x_ca=0.4, y_ca=-0.1)
    for th in (0.3, 1.1, -2.0):
        q = pin.neutral(ddmr.model)
        q[2] = th
        printed = thesis_gamma_printed(th, p, io.x_ca - p["d"], io.y_ca)
        swapped = thesis_gamma_printed(np.pi / 2 - th, p, io.x_ca - p["d"], io.y_ca)
        gamma = io.decoupling_matrix(q)
        np.testing.assert_allclose(gamma[0], printed[0], atol=1e-15)
        np.testing.assert_allclose(gamma[1], swapped[1], atol=1e-15)
        assert np.abs(gamma[1] - printed[1]).max() > 1e-3


def test_singular_gamma_raises_at_construction(ddmr):
    with pytest.raises(SingularityError, match=r"\(x_c\^a, y_c\^a\) = \(0, 0.2\) m puts C on the wheel axis") as exc:
        IOLinearization(ddmr, x_ca=0.0, y_ca=0.2)
    assert "\n" not in str(exc.value)
    with pytest.raises(ParameterError, match="finite"):
        IOLinearization(ddmr, x_ca=float("nan"))


def test_wheel_torques_equal_Mbar_u_plus_Vbar(ddmr, mmr):
    rng = np.random.default_rng(9)
    for base in (ddmr, mmr):
        io = IOLinearization(base, x_ca=0.25, y_ca=0.05)
        for _ in range(10):
            q, eta = random_state(base, rng)
            a_cmd = rng.normal(0, 1, 2)
            joint_acc = rng.normal(0, 1, base.n_eta - 2)
            tau = io.wheel_torques(q, eta, a_cmd, joint_acc)
            M_bar, V_bar = base.reduced_dynamics(q, eta)
            gamma = io.decoupling_matrix(q)
            u = np.r_[np.linalg.solve(gamma, a_cmd - io.decoupling_drift(q, eta)), joint_acc]
            np.testing.assert_allclose(tau, M_bar @ u + V_bar, atol=1e-10)
            deta = base.rates(q, eta, tau).deta
            np.testing.assert_allclose(io.decoupling_drift(q, eta) + gamma @ deta[:2], a_cmd, atol=1e-10)
            np.testing.assert_allclose(deta[2:], joint_acc, atol=1e-10)


@pytest.mark.parametrize("name", ["ddmr", "mmr"])
def test_io_linearized_loop_output_acceleration(name, request):
    """Closed loop tau = wheel_torques(q, eta, a_cmd) inside the RK4 stages: ÿ = a_cmd along the run."""
    base = request.getfixturevalue(name)
    io = IOLinearization(base, x_ca=0.3, y_ca=0.1)
    rng = np.random.default_rng(10)
    q, eta = random_state(base, rng, scale=1.0)
    a_cmd = np.array([0.4, -0.3])
    dt = 1e-3

    def closed_loop(q, eta):
        return base.rates(q, eta, io.wheel_torques(q, eta, a_cmd))

    ys = [io.output(q)]
    for _ in range(300):
        q, eta = rk4_step(q, eta, dt, closed_loop, base.robot.integrate)
        ys.append(io.output(q))
    ys = np.array(ys)
    acc = (ys[2:] - 2 * ys[1:-1] + ys[:-2]) / dt**2
    np.testing.assert_allclose(acc, np.broadcast_to(a_cmd, acc.shape), atol=1e-6)


def test_protocol_members_are_the_rows_of_S_and_S_dot(base):
    """The MobileBase members the consumers use: pose rows of S and of Ṡ eta, B̄ = I, the drive/other split."""
    from mmpc.base import MobileBase

    assert isinstance(base, MobileBase) and base.n_drive == 2
    assert base.drive_v_index == base.wheel_v_index and base.reference_point == base.geometry.axle_midpoint
    assert sorted((0, 1, 2, *base.drive_v_index, *base.other_v_index)) == list(range(base.nv))
    rng = np.random.default_rng(12)
    for _ in range(5):
        q, eta = random_state(base, rng)
        S = base.selection_matrix(q)
        np.testing.assert_array_equal(base.planar_jacobian(q), S[:3])
        np.testing.assert_allclose(base.planar_drift(q, eta), (base.S_dot(q, eta) @ eta)[:3], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(base.planar_pose(q), [q[0], q[1], base.heading(q)])
        np.testing.assert_array_equal(base.input_matrix(q), np.eye(base.n_eta))
        np.testing.assert_array_equal(base.eta_from_velocity(base.velocity(q, eta))[2:], eta[2:])
