"""Robot loading and dynamics terms, checked against independent oracles."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mmpc import load_robot
from mmpc.errors import MmpcError, RobotLoadError
from mmpc.sim.integrators import rk4_step

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "urdf"

ROBOTS = [
    (str(URDF / "planar_2dof.urdf"), None),
    (str(URDF / "arm_3dof.urdf"), None),
    (str(URDF / "arm_6dof.urdf"), None),
    (str(URDF / "ddmr.urdf"), "planar"),
    (str(URDF / "mmr_6dof.urdf"), "planar"),
    ("ur5", None),
    ("panda", None),
    ("tiago_no_hand", None),
    ("tiago_no_hand", "planar"),
]


@pytest.fixture(scope="module", params=ROBOTS, ids=lambda p: f"{Path(p[0]).stem}-{p[1]}")
def robot(request):
    source, root = request.param
    return load_robot(source, root_joint=root, load_visuals=False)


def thesis_2dof(q, v, M1=1.0, M2=1.0, L1=1.0, L2=1.0, g=9.81):
    """Thesis eq. 2.27 with its two typos corrected (docs/errata.md): M, C v, G."""
    s1, s2, s12, c2 = np.sin(q[0]), np.sin(q[1]), np.sin(q[0] + q[1]), np.cos(q[1])
    D1 = (M1 + M2) * L1**2 + M2 * L2**2 + 2 * M2 * L1 * L2 * c2
    D2 = M2 * L2**2 + M2 * L1 * L2 * c2
    M = np.array([[D1, D2], [D2, M2 * L2**2]])
    Cv = np.array(
        [
            -M2 * L1 * L2 * (2 * v[0] * v[1] + v[1] ** 2) * s2,
            M2 * L1 * L2 * v[0] ** 2 * s2,
        ]
    )
    G = np.array([-(M1 + M2) * g * L1 * s1 - M2 * g * L2 * s12, -M2 * g * L2 * s12])
    return M, Cv, G


def test_planar_2dof_matches_thesis_closed_form():
    r = load_robot(URDF / "planar_2dof.urdf")
    rng = np.random.default_rng(0)
    g = float(np.linalg.norm(r.model.gravity.linear))
    for _ in range(200):
        q = rng.uniform(-np.pi, np.pi, 2)
        v = rng.normal(0, 3, 2)
        M, Cv, G = thesis_2dof(q, v, g=g)
        np.testing.assert_allclose(r.mass_matrix(q), M, atol=1e-10)
        np.testing.assert_allclose(r.coriolis_matrix(q, v) @ v, Cv, atol=1e-10)
        np.testing.assert_allclose(r.gravity(q), G, atol=1e-10)


def test_planar_2dof_forward_geometry_is_eq_2_3():
    r = load_robot(URDF / "planar_2dof.urdf")
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 2)
        p = r.ee_position(q)
        np.testing.assert_allclose(p[0], np.sin(q[0]) + np.sin(q[0] + q[1]), atol=1e-12)
        np.testing.assert_allclose(p[2], np.cos(q[0]) + np.cos(q[0] + q[1]), atol=1e-12)


def test_arm_3dof_forward_geometry_is_eq_2_54():
    r = load_robot(URDF / "arm_3dof.urdf")
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 3)
        rho = np.cos(q[1]) + np.cos(q[1] + q[2])
        expected = [rho * np.cos(q[0]), rho * np.sin(q[0]), np.sin(q[1]) + np.sin(q[1] + q[2])]
        np.testing.assert_allclose(r.ee_position(q), expected, atol=1e-12)


def test_arm_6dof_forward_geometry_is_eq_4_1():
    r = load_robot(URDF / "arm_6dof.urdf")
    rng = np.random.default_rng(3)
    l1, l2, l3 = 0.5, 1.0, 1.0
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 6)
        rho = l2 * np.cos(q[1]) + l3 * np.cos(q[1] + q[2])
        z = l1 + l2 * np.sin(q[1]) + l3 * np.sin(q[1] + q[2])
        np.testing.assert_allclose(r.ee_position(q), [rho * np.cos(q[0]), rho * np.sin(q[0]), z], atol=1e-12)


def test_arm_6dof_mass_matrix_matches_thesis_at_rest_wrist_structure():
    """Thesis d11, d22, d23, d33 (section 4.3.3) are right for the arm joints when the wrist inertia is
    left out; the URDF wrist (0.1 kg m² about each axis) adds its own, orientation-dependent terms."""
    r = load_robot(URDF / "arm_6dof.urdf")
    m1, m2, m3, l1, l2, l3 = 2.0, 0.5, 0.3, 0.5, 1.0, 1.0
    rng = np.random.default_rng(4)
    for _ in range(50):
        q = rng.uniform(-np.pi, np.pi, 6)
        c2, c23 = np.cos(q[1]), np.cos(q[1] + q[2])
        s2, s23 = np.sin(q[1]), np.sin(q[1] + q[2])
        d11 = 2 * m3 * l2 * l3 * c2 * c23 + m2 * l2**2 * c2**2 + m3 * l2**2 * c2**2 + m3 * l3**2 * c23**2 + m1 * l1**2
        d22 = m3 * l3**2 + m3 * l2**2 + m2 * l2**2 + 2 * m3 * l2 * l3 * (c2 * c23 + s2 * s23)
        d23 = m3 * l2 * l3 * (s2 * s23 + c2 * c23) + m3 * l3**2
        d33 = m3 * l3**2
        # the wrist's own contribution, computed by Pinocchio on a copy with the wrist made inertia-free
        bare = r.copy()
        for j in (4, 5, 6):
            bare.model.inertias[j].setZero()
        bare.data = bare.model.createData()
        Mb = bare.mass_matrix(q)
        np.testing.assert_allclose(
            [Mb[0, 0], Mb[1, 1], Mb[1, 2], Mb[2, 2]], [d11, d22, d23, d33], atol=1e-12, err_msg=str(q)
        )


def test_rnea_equals_M_a_plus_C_v_plus_g(robot):
    rng = np.random.default_rng(10)
    for _ in range(10):
        q = robot.random_configuration(rng)
        v = rng.normal(0, 1, robot.nv)
        a = rng.normal(0, 1, robot.nv)
        tau = robot.inverse_dynamics(q, v, a)
        expected = robot.mass_matrix(q) @ a + robot.coriolis_matrix(q, v) @ v + robot.gravity(q)
        np.testing.assert_allclose(tau, expected, atol=1e-9 * max(1.0, np.abs(tau).max()))
        np.testing.assert_allclose(
            robot.nonlinear_effects(q, v), robot.coriolis_matrix(q, v) @ v + robot.gravity(q), atol=1e-9
        )


def test_aba_inverts_rnea(robot):
    rng = np.random.default_rng(11)
    for _ in range(10):
        q = robot.random_configuration(rng)
        v = rng.normal(0, 1, robot.nv)
        a = rng.normal(0, 1, robot.nv)
        tau = robot.inverse_dynamics(q, v, a)
        np.testing.assert_allclose(robot.forward_dynamics(q, v, tau), a, atol=1e-8)


def test_mass_matrix_symmetric_positive_definite(robot):
    rng = np.random.default_rng(12)
    q = robot.random_configuration(rng)
    M = robot.mass_matrix(q)
    np.testing.assert_array_equal(M, M.T)
    assert np.linalg.eigvalsh(M).min() > 0


def test_Mdot_minus_2C_is_skew(robot):
    """Passivity: Ṁ − 2C is skew-symmetric; Ṁ by central differences along pin.integrate."""
    rng = np.random.default_rng(13)
    for _ in range(5):
        q = robot.random_configuration(rng)
        v = rng.normal(0, 1, robot.nv)
        eps = 1e-6
        Mdot = (robot.mass_matrix(robot.integrate(q, eps * v)) - robot.mass_matrix(robot.integrate(q, -eps * v))) / (
            2 * eps
        )
        N = Mdot - 2 * robot.coriolis_matrix(q, v)
        scale = max(1.0, np.abs(Mdot).max())
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-6 * scale)


def test_gravity_is_gradient_of_potential(robot):
    rng = np.random.default_rng(14)
    q = robot.random_configuration(rng)
    eps = 1e-6
    grad = np.empty(robot.nv)
    for i in range(robot.nv):
        e = np.zeros(robot.nv)
        e[i] = eps
        grad[i] = (robot.potential_energy(robot.integrate(q, e)) - robot.potential_energy(robot.integrate(q, -e))) / (
            2 * eps
        )
    np.testing.assert_allclose(robot.gravity(q), grad, atol=1e-6)


@pytest.mark.parametrize("name", ["planar_2dof", "arm_6dof"])
def test_passive_simulation_conserves_energy(name):
    """τ = 0, RK4 at dt = 0.5 ms for 5 s: relative drift of total energy < 1e-6."""
    r = load_robot(URDF / f"{name}.urdf", load_visuals=False)
    rng = np.random.default_rng(20)
    q = rng.uniform(-1, 1, r.nq)
    v = rng.normal(0, 0.5, r.nv)
    zero = np.zeros(r.nv)

    def f(q, v):
        return v, r.forward_dynamics(q, v, zero)

    def energy(q, v):
        return r.kinetic_energy(q, v) + r.potential_energy(q)

    e0 = energy(q, v)
    scale = abs(e0) + r.kinetic_energy(q, v) + 1.0
    dt = 5e-4
    worst = 0.0
    for _ in range(int(5.0 / dt)):
        q, v = rk4_step(q, v, dt, f, r.integrate)
        worst = max(worst, abs(energy(q, v) - e0))
    assert worst / scale < 1e-6


def test_planar_root_coordinates_are_thesis_coordinates():
    r = load_robot(URDF / "ddmr.urdf", root_joint="planar")
    assert r.joint_names[:3] == ["root_x", "root_y", "root_yaw"]
    assert (r.nq, r.nv) == (7, 5)
    q = r.neutral()
    q[:3] = [2.0, -1.0, 0.7]
    placement = r.frame_placement(q, "base_link")
    np.testing.assert_allclose(placement.translation, [2.0, -1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(placement.rotation[:2, 0], [np.cos(0.7), np.sin(0.7)], atol=1e-12)


def test_tiago_planar_root_nq_differs_from_nv():
    r = load_robot("tiago_no_hand", root_joint="planar", load_visuals=False)
    assert r.nq == r.nv + 2  # two continuous wheels
    rng = np.random.default_rng(5)
    q = r.random_configuration(rng)
    assert np.all(np.isfinite(q))
    dv = rng.normal(0, 0.1, r.nv)
    np.testing.assert_allclose(r.difference(q, r.integrate(q, dv)), dv, atol=1e-10)


def test_ee_jacobian_matches_finite_differences():
    r = load_robot(URDF / "arm_6dof.urdf", load_visuals=False)
    rng = np.random.default_rng(6)
    q = rng.uniform(-np.pi, np.pi, 6)
    J = r.ee_jacobian(q)
    eps = 1e-6
    for i in range(6):
        e = np.zeros(6)
        e[i] = eps
        fd = (r.ee_position(q + e) - r.ee_position(q - e)) / (2 * eps)
        np.testing.assert_allclose(J[:, i], fd, atol=1e-7)


# --- bad robot descriptions --------------------------------------------------------------------------

GOOD = """<?xml version="1.0"?>
<robot name="r">
  <link name="a"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>
  {visual}</link>
  <link name="b"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j" type="revolute"><parent link="{parent}"/><child link="b"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""


def _write(tmp_path, text, name="r.urdf"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        (GOOD.format(visual="", parent="a").replace("</joint>", ""), "malformed XML"),
        (GOOD.format(visual="", parent="nowhere"), "parent link 'nowhere', which does not exist"),
        (
            GOOD.format(visual='<visual><geometry><mesh filename="missing.stl"/></geometry></visual>', parent="a"),
            "mesh 'missing.stl' not found",
        ),
        ('<?xml version="1.0"?><sdf version="1.6"><model name="x"/></sdf>', "not a URDF file"),
    ],
    ids=["malformed", "missing-link", "missing-mesh", "not-urdf"],
)
def test_bad_urdf_raises_typed_error_with_reason(tmp_path, text, reason):
    path = _write(tmp_path, text)
    with pytest.raises(RobotLoadError) as info:
        load_robot(path)
    message = str(info.value)
    assert reason in message
    assert str(path) in message
    assert "\n" not in message


def test_good_urdf_loads(tmp_path):
    r = load_robot(_write(tmp_path, GOOD.format(visual="", parent="a")))
    assert r.nv == 1


def test_unknown_robot_name():
    with pytest.raises(RobotLoadError, match="unknown robot 'not_a_robot'"):
        load_robot("not_a_robot")


def test_missing_file():
    with pytest.raises(RobotLoadError, match="no such file"):
        load_robot("/nonexistent/robot.urdf")


def test_unknown_root_joint():
    with pytest.raises(RobotLoadError, match="root_joint 'hovercraft'"):
        load_robot(URDF / "ddmr.urdf", root_joint="hovercraft")


def test_errors_share_one_base_class():
    assert issubclass(RobotLoadError, MmpcError)


def test_payload_adds_a_point_mass_at_the_end_effector():
    r = load_robot(URDF / "planar_2dof.urdf", load_visuals=False)
    heavy = r.with_payload(0.5)
    q = np.array([0.3, -0.4])
    M, _, G = thesis_2dof(q, np.zeros(2), M2=1.5, g=float(np.linalg.norm(r.model.gravity.linear)))
    np.testing.assert_allclose(heavy.mass_matrix(q), M, atol=1e-12)
    np.testing.assert_allclose(heavy.gravity(q), G, atol=1e-12)
    np.testing.assert_allclose(r.mass_matrix(q), thesis_2dof(q, np.zeros(2))[0], atol=1e-12)  # original intact


def test_scaled_inertias_scale_mass_matrix_and_gravity():
    r = load_robot(URDF / "arm_6dof.urdf", load_visuals=False)
    s = r.with_scaled_inertias(1.2)
    q = np.random.default_rng(3).uniform(-1, 1, 6)
    np.testing.assert_allclose(s.mass_matrix(q), 1.2 * r.mass_matrix(q), atol=1e-12)
    np.testing.assert_allclose(s.gravity(q), 1.2 * r.gravity(q), atol=1e-12)


def test_a_changed_robot_rebuilds_from_its_source():
    """A worker rebuilds the robot from its RobotSource: payload, inertia scale and locked joints included, in
    order (a source that named only the URDF would give the worker the nominal robot)."""
    import pickle

    from mmpc.robot import reload_robot

    r = load_robot(URDF / "arm_6dof.urdf", load_visuals=False)
    q_ref = np.random.default_rng(5).uniform(-1.0, 1.0, 6)
    names = [r.model.names[1], r.model.names[4]]
    changed = r.with_scaled_inertias(np.linspace(0.8, 1.3, 6)).with_payload(0.7).locked(names, q_ref)
    assert [c[0] for c in changed.source.changes] == ["inertia_scale", "payload", "lock"]
    assert r.source.changes == ()  # the original is untouched
    again = reload_robot(pickle.loads(pickle.dumps(changed.source)))
    assert again.nq == changed.nq == 4 and list(again.model.names) == list(changed.model.names)
    rng = np.random.default_rng(6)
    for _ in range(5):
        q, v, a = (rng.uniform(-1.0, 1.0, 4) for _ in range(3))
        np.testing.assert_array_equal(again.inverse_dynamics(q, v, a), changed.inverse_dynamics(q, v, a))
    assert hash(changed.source) == hash(pickle.loads(pickle.dumps(changed.source)))  # a cache key
