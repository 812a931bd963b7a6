"""The support (tip-over) metric (mmpc.support) against independent oracles: statics (the ZMP of a robot at rest is
its centre of mass's ground projection), a closed-form rigid block accelerating (ZMP shift h a / g), the same
robot's RNEA with a free-flyer root (the root wrench is the ground reaction), and MuJoCo, where the base stands on
its wheels and caster: a drive whose Pinocchio margin goes negative tips the base there, one with a positive margin
does not."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from mmpc import load_robot
from mmpc.base import DiffDriveModel
from mmpc.errors import RobotLoadError
from mmpc.sim import SimSettings, simulate
from mmpc.support import ground_reaction, support_polygon, support_trace

G = 9.81


@pytest.fixture(autouse=True, scope="module")
def _root(request: pytest.FixtureRequest) -> None:
    pytest.ROOT = str(request.config.rootpath)  # type: ignore[attr-defined]


def _base(urdf: str) -> DiffDriveModel:
    return DiffDriveModel(load_robot(f"{pytest.ROOT}/urdf/{urdf}", "planar", load_visuals=True))  # type: ignore[attr-defined]


def _random_state(base: DiffDriveModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    model = base.model
    q = pin.randomConfiguration(model, np.full(model.nq, -1.5), np.full(model.nq, 1.5))
    q[:2] = rng.uniform(-5, 5, 2)
    return q, rng.normal(size=base.n_eta), rng.normal(size=base.n_eta)


def test_the_polygon_is_the_wheels_and_the_caster() -> None:
    poly = support_polygon(_base("mmr_6dof.urdf"))
    assert poly.names == ("wheel_right_joint", "wheel_left_joint", "chassis_1")
    assert np.allclose(poly.points, [[0, -0.3], [0, 0.3], [0.38, 0]])
    assert poly.margin(np.array([0.05, 0.0])) == pytest.approx(0.05)  # 5 cm ahead of the axle line
    assert poly.margin(np.array([-0.02, 0.0])) == pytest.approx(-0.02)


def test_a_robot_at_rest_has_its_zmp_below_its_centre_of_mass() -> None:
    base = _base("mmr_6dof.urdf")
    model, data = base.model, base.model.createData()
    rng = np.random.default_rng(0)
    for _ in range(10):
        q, _, _ = _random_state(base, rng)
        r = ground_reaction(model, data, q, np.zeros(model.nv), np.zeros(model.nv))
        com = pin.centerOfMass(model, model.createData(), q)
        assert np.allclose(r.zmp, com[:2], atol=1e-12)
        assert r.force == pytest.approx([0, 0, G * sum(i.mass for i in model.inertias)])


def test_a_rigid_block_accelerating_shifts_its_zmp_by_h_a_over_g() -> None:
    """A block of mass m with its centre of mass at (cx, 0, h) on a planar root, accelerating at a along x (and
    along y): the ZMP is at cx − h a / g (closed form: the ground's moment balances the inertial force m a at h)."""
    model = pin.Model()
    j = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "root_x")
    j = model.addJoint(j, pin.JointModelPY(), pin.SE3.Identity(), "root_y")
    j = model.addJoint(j, pin.JointModelRZ(), pin.SE3.Identity(), "root_yaw")
    m, cx, h = 3.0, 0.2, 0.4
    model.appendBodyToJoint(j, pin.Inertia(m, np.array([cx, 0.0, h]), np.diag([0.1, 0.2, 0.3])), pin.SE3.Identity())
    data = model.createData()
    for ax, ay in [(1.0, 0.0), (-2.0, 0.5), (0.0, 3.0)]:
        r = ground_reaction(model, data, np.zeros(3), np.zeros(3), np.array([ax, ay, 0.0]))
        assert r.zmp == pytest.approx([cx - h * ax / G, -h * ay / G], abs=1e-12)
        assert r.force == pytest.approx([m * ax, m * ay, m * G])


def test_the_reaction_is_the_root_wrench_of_a_free_flyer_rnea() -> None:
    """The same robot with a free-flyer root moving as the planar model does: RNEA's root wrench (base frame, at
    the base origin) is the ground reaction, force and moment."""
    base = _base("mmr_6dof.urdf")
    model = base.model
    ff = pin.buildModelFromUrdf(f"{pytest.ROOT}/urdf/mmr_6dof.urdf", pin.JointModelFreeFlyer())  # type: ignore[attr-defined]
    ff_data = ff.createData()
    rng = np.random.default_rng(1)
    for _ in range(5):
        q, eta, deta = _random_state(base, rng)
        v = base.velocity(q, eta)
        a = base.selection_matrix(q) @ deta + base.S_dot(q, eta) @ eta
        r = ground_reaction(model, model.createData(), q, v, a)
        th = q[2]
        R = pin.rpy.rpyToMatrix(0.0, 0.0, th)
        omega = np.array([0.0, 0.0, v[2]])
        v_lin = R.T @ np.array([v[0], v[1], 0.0])
        a_lin = R.T @ np.array([a[0], a[1], 0.0]) - np.cross(omega, v_lin)  # d/dt of the local linear velocity
        q_ff, v_ff, a_ff = np.zeros(ff.nq), np.zeros(ff.nv), np.zeros(ff.nv)
        q_ff[:3] = (q[0], q[1], 0.0)
        q_ff[3:7] = pin.Quaternion(R).coeffs()
        v_ff[:3], v_ff[5] = v_lin, v[2]
        a_ff[:3], a_ff[5] = a_lin, a[2]
        for jp in range(4, model.njoints):  # the other joints by name
            name = model.names[jp]
            jf = ff.getJointId(name)
            jm, jfm = model.joints[jp], ff.joints[jf]
            q_ff[jfm.idx_q : jfm.idx_q + jfm.nq] = q[jm.idx_q : jm.idx_q + jm.nq]
            v_ff[jfm.idx_v], a_ff[jfm.idx_v] = v[jm.idx_v], a[jm.idx_v]
        tau = pin.rnea(ff, ff_data, q_ff, v_ff, a_ff)
        wrench = pin.Force(tau[:3], tau[3:6])  # in the base frame, at its origin
        world = pin.SE3(R, q_ff[:3]).act(wrench)  # in the world frame, about the world origin
        assert np.allclose(world.linear, r.force, atol=1e-9) and np.allclose(world.angular, r.moment, atol=1e-9)


class _Constant:
    """The same torque on both wheels."""

    def __init__(self, tau: float) -> None:
        self.tau = np.full(2, tau)

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        return None

    def __call__(self, t: float, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        return self.tau


def test_a_negative_margin_on_pinocchio_tips_the_base_on_mujoco() -> None:
    """The thesis base driven from rest by equal wheel torques for 0.6 s: the wheels' reaction (their 0.1 kg m²
    rotors) and the chassis's inertial force move the ZMP back to the axle line at a = 0.64 m/s², τ ≈ 0.48 N m per
    wheel. Below it (0.42 N m) Pinocchio's margin stays positive and MuJoCo's base stays level; above (0.56 N m) the
    margin is negative and MuJoCo's base rears up onto its wheels (its caster lifts)."""
    pytest.importorskip("mujoco")
    from mmpc.sim import ContactSettings, MujocoBasePlant

    base = _base("ddmr.urdf")
    q0, w0 = base.robot.neutral(), np.zeros(2)
    out = {}
    for tau in (0.42, 0.56):
        rec = simulate(base, _Constant(tau), q0, w0, SimSettings(duration=0.6))
        trace = support_trace(base, rec.t, rec.q, rec.w, rec.a, every=10)
        plant = MujocoBasePlant(DiffDriveModel(base.robot), ContactSettings(), log_every=10)
        simulate(plant, _Constant(tau), q0, w0, SimSettings(duration=0.6))
        out[tau] = (trace.min_margin, plant.contact_log().metrics().max_tilt)
    (margin_lo, tilt_lo), (margin_hi, tilt_hi) = out[0.42], out[0.56]
    assert margin_lo > 0.005 and tilt_lo < 0.005
    assert margin_hi < -0.005 and tilt_hi > 0.02


def test_a_base_with_no_caster_has_no_polygon(tmp_path) -> None:  # type: ignore[no-untyped-def]
    urdf = pytest.ROOT + "/urdf/ddmr.urdf"  # type: ignore[attr-defined]
    text = (
        open(urdf)
        .read()
        .replace(
            '<visual><origin xyz="0.38 0 0.05"/><geometry><sphere radius="0.05"/>',
            '<visual><origin xyz="0.38 0 0.15"/><geometry><sphere radius="0.05"/>',
        )
    )
    path = tmp_path / "ddmr_no_caster.urdf"
    path.write_text(text)
    with pytest.raises(RobotLoadError, match="span no support polygon"):
        support_polygon(DiffDriveModel(load_robot(str(path), "planar", load_visuals=True)))
    assert math.isfinite(support_polygon(_base("ddmr.urdf")).margin(np.zeros(2)))
