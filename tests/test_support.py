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


def test_the_tip_over_acceleration_of_the_thesis_base_is_the_closed_form() -> None:
    """At rest, accelerating at a moves the ZMP back by a (Σ m_i z_i + 2 I_w / R) / (m g) (the bodies' inertial forces
    at their heights and the wheels' spin, I_w φ̈ = I_w a / R each): the base tips over its axle once that reaches
    the centre of mass's distance ahead of it, less the margin."""
    from mmpc.support import support_acceleration_limit

    base = _base("ddmr.urdf")
    model = base.model
    mass = sum(i.mass for i in model.inertias)
    com = pin.centerOfMass(model, model.createData(), base.robot.neutral())
    heights = 1.0 * 0.175 + 2 * 0.1 * 0.15  # chassis COM, wheel centres (urdf/ddmr.urdf)
    per_a = (heights + 2 * 0.1 / 0.15) / (mass * G)
    for margin in (0.0, 0.02):
        expected = (com[0] - margin) / per_a
        assert support_acceleration_limit(base, base.robot.neutral(), margin) == pytest.approx(expected, rel=1e-9)
    with pytest.raises(Exception, match=r"at rest has a support margin of 0\.08333 m < the required 0\.1 m"):
        support_acceleration_limit(base, base.robot.neutral(), 0.1)


def test_time_scaling_keeps_the_path_and_divides_the_rates() -> None:
    from mmpc.errors import ParameterError
    from mmpc.plan import StraightLine, TimeScaled

    ref = StraightLine(np.zeros(2), np.array([1.0, -2.0]), 2.0, "quintic")
    scaled = TimeScaled(ref, 3.0)
    assert scaled.duration == pytest.approx(6.0)
    for t in (0.3, 2.5, 5.9):
        s, r = scaled.sample(t), ref.sample(t / 3.0)
        assert np.allclose(s.pos, r.pos) and np.allclose(s.vel, r.vel / 3) and np.allclose(s.acc, r.acc / 9)
        h = 1e-5  # the rates are the derivatives of the positions (central differences)
        assert np.allclose((scaled.sample(t + h).pos - scaled.sample(t - h).pos) / (2 * h), s.vel, atol=1e-8)
        assert np.allclose((scaled.sample(t + h).vel - scaled.sample(t - h).vel) / (2 * h), s.acc, atol=1e-6)
    many = scaled.sample_many([0.3, 2.5])
    assert np.allclose(many.acc[1], scaled.sample(2.5).acc)
    with pytest.raises(ParameterError, match=r"time scale k = 0\.5 must be a finite number >= 1"):
        TimeScaled(ref, 0.5)


def test_the_arm_time_scale_is_the_least_that_keeps_the_margin() -> None:
    """The thesis arm swinging from its folded start (thesis_mmr_6dof_safe's q0_arm) over 1 s on the base at rest:
    its ZMP leaves the polygon; slowed by the returned k it keeps the margin, slowed by a little less it does not."""
    from mmpc.errors import ParameterError
    from mmpc.plan import StraightLine, TimeScaled
    from mmpc.support import support_time_scale

    base = _base("mmr_6dof.urdf")
    model = base.model
    arm = np.array([model.idx_qs[model.getJointId(f"joint{i}")] for i in range(1, 7)])
    q = base.robot.neutral()
    start = np.array([0.0, 1.2, -2.6, 2.356, 0.393, 0.628])
    q[arm] = start
    ref = StraightLine(start, np.array([0.4, 0.9, 0.5, 3.14, 0.785, 0.524]), 1.0, "quintic")

    def margin(k: float) -> float:
        r = TimeScaled(ref, k).sample_many(np.linspace(0, k, 201))
        qs = np.tile(q, (201, 1))
        qs[:, arm] = r.pos
        eta, deta = np.zeros((201, base.n_eta)), np.zeros((201, base.n_eta))
        eta[:, 2:], deta[:, 2:] = r.vel, r.acc
        return support_trace(base, np.zeros(201), qs, eta, deta).min_margin

    k, predicted = support_time_scale(base, q, arm, ref, 0.02, samples=201)
    assert margin(1.0) < 0 and k > 1.5
    assert predicted == pytest.approx(margin(k)) and predicted >= 0.02 > margin(0.97 * k)
    with pytest.raises(ParameterError, match=r"path at rest has a support margin of .* no time scaling keeps it"):
        support_time_scale(base, q, arm, ref, 0.5)


def _floor_free(*overrides: str):  # type: ignore[no-untyped-def]
    from mmpc.app.spec import load_spec

    root = pytest.ROOT  # type: ignore[attr-defined]
    return load_spec(f"{root}/tests/data/thesis_mmr_6dof_floor_free.toml", ['plant.engine="pinocchio"', *overrides])


def test_the_support_margin_key_shapes_the_references() -> None:
    """``[task] support_margin``: a_max checked against the start posture's tip-over limit (the spec's 0.2 m/s² is
    below it), the arm phase a time-scaled trajectory; the run's metrics report the margin along the motion (1 s of
    the floor-free thesis task)."""
    from mmpc.app.experiment import run_spec

    result = run_spec(_floor_free("task.support_margin=0.02", "task.duration=1.0"))
    support = result.summary["plan"]["support"]
    assert support["margin"] == 0.02 and support["base_a_max"] == 0.2 < support["base_a_limit"]
    assert support["arm_time_scale"] >= 1.0 and support["predicted_arm_margin"] >= 0.02
    assert support["arm_motion"] == "the straight joint segment, quintic, time-scaled"
    m = result.summary["metrics"]
    assert m["min_support_margin"] > 0.02 and m["t_support_margin_negative"] is None


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        (["task.support_margin=0.02", 'task.reference="line"', "task.travel_time=60.0"], r"\[task\] reference: 'line'"),
        (
            ["task.support_margin=0.02", "task.a_max=5.0"],
            r"\[task\] a_max: 5 m/s² tips the base: .* up to \d\.\d+ m/s²",
        ),
        (["task.support_margin=1.0"], r"\[task\] support_margin: 1 m: the robot at rest has a support margin of"),
        (["task.support_margin=-0.1"], r"\[task\] support_margin"),
        (["task.support_margin=0.02", 'task.mode="whole_body"'], r"\[task\] mode: 'whole_body' with support_margin"),
    ],
)
def test_bad_support_margins_are_one_line_errors(overrides: list[str], match: str) -> None:
    from mmpc.app.experiment import run_spec
    from mmpc.errors import SpecError

    with pytest.raises(SpecError, match=match):
        run_spec(_floor_free(*overrides, "task.duration=0.01"))


def test_a_run_that_asks_the_ground_to_pull_is_warned() -> None:
    """The thesis's line from rest (the floor-free task as a line): the velocity step needs a negative margin at
    once; the summary says when and the run warns."""
    from mmpc.app.experiment import run_spec
    from mmpc.app.notices import run_warnings

    result = run_spec(_floor_free('task.reference="line"', "task.travel_time=60.0", "task.duration=0.2"))
    m = result.summary["metrics"]
    assert m["min_support_margin"] < 0 and m["t_support_margin_negative"] == 0.0
    assert any("needs the ground to pull on the base from t = 0 s" in w for w in run_warnings(result))


def test_a_start_needs_a_over_g_of_friction() -> None:
    """The ground's tangential force is the whole robot's momentum rate m a (the wheels' spin is internal), its
    normal force m g: the least friction coefficient of a start at a is a / g."""
    from mmpc.support import acceleration_friction_needed

    base = _base("mmr_6dof.urdf")
    for a in (0.2, 0.707):
        assert acceleration_friction_needed(base, base.robot.neutral(), a) == pytest.approx(a / G, rel=1e-12)


def test_the_trace_is_the_ground_reaction_of_each_sample() -> None:
    """support_trace's vectorized ZMP and margin (Ṡ eta in closed form) against ground_reaction with the base's
    S_dot, sample by sample, at random states."""
    base = _base("mmr_6dof.urdf")
    model = base.model
    poly = support_polygon(base)
    rng = np.random.default_rng(2)
    states = [_random_state(base, rng) for _ in range(6)]
    q, eta, deta = (np.array([s[i] for s in states]) for i in range(3))
    trace = support_trace(base, np.arange(6.0), q, eta, deta, poly)
    for k in range(6):
        v = base.velocity(q[k], eta[k])
        a = base.selection_matrix(q[k]) @ deta[k] + base.S_dot(q[k], eta[k]) @ eta[k]
        r = ground_reaction(model, model.createData(), q[k], v, a)
        th = q[k, 2]
        rot = np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])
        local = rot @ (r.zmp - q[k, :2])
        assert np.allclose(trace.zmp[k], local, atol=1e-10) and trace.normal_force[k] == pytest.approx(r.force[2])
        assert trace.margin[k] == pytest.approx(poly.margin(local), abs=1e-10)


def test_an_arm_swing_with_a_negative_margin_lifts_a_wheel_on_mujoco() -> None:
    """The thesis arm on its base at rest (wheels unpowered), from thesis_mmr_6dof_safe's folded start to its arm
    goal: as a set point (the thesis's gains on a computed torque) the swing's first instant already has a margin
    of −0.62 m on Pinocchio, and on MuJoCo a wheel leaves the ground; the same segment time-scaled to 6 s keeps a
    positive margin, and on MuJoCo both wheels stay loaded and the base level."""
    pytest.importorskip("mujoco")
    from mmpc.plan import JointSetpoint, StraightLine, TimeScaled
    from mmpc.sim import ContactSettings, MujocoBasePlant

    base = _base("mmr_6dof.urdf")
    robot, model = base.robot, base.model
    arm_q = np.array([model.idx_qs[model.getJointId(f"joint{i}")] for i in range(1, 7)])
    start = np.array([0.0, 1.2, -2.6, 3 * math.pi / 4, math.pi / 8, math.pi / 5])
    goal = np.array([0.0, 0.0, math.pi / 2, math.pi, math.pi / 4, math.pi / 6])
    q0 = robot.neutral()
    q0[arm_q] = start
    arm = robot.locked(["root_x", "root_y", "root_yaw", "wheel_left_joint", "wheel_right_joint"], q0)
    kp, kd = np.array([21.0, 21.0, 25.0, 17.0, 25.0, 25.0]), np.array([9.0, 9.0, 10.0, 7.0, 10.0, 10.0])

    class ArmOnly:
        def __init__(self, ref) -> None:  # type: ignore[no-untyped-def]
            self.ref, self.data = ref, arm.model.createData()

        def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
            return None

        def __call__(self, t: float, q: np.ndarray, w: np.ndarray) -> np.ndarray:
            s = self.ref.sample(t)
            qa, va = q[arm_q], w[2:]
            tau = pin.rnea(arm.model, self.data, qa, va, kp * (s.pos - qa) + kd * (s.vel - va) + s.acc)
            return np.concatenate([np.zeros(2), tau])

    out = {}
    for name, ref, duration in [
        ("set point", JointSetpoint(goal), 1.0),
        ("slowed", TimeScaled(StraightLine(start, goal, 1.0, "quintic"), 6.0), 2.0),  # past its peak acceleration
    ]:
        rec = simulate(base, ArmOnly(ref), q0, np.zeros(base.n_eta), SimSettings(duration=duration))
        margin = support_trace(base, rec.t, rec.q, rec.w, rec.a, every=5).min_margin
        plant = MujocoBasePlant(DiffDriveModel(robot), ContactSettings(), log_every=5)
        simulate(plant, ArmOnly(ref), q0, np.zeros(base.n_eta), SimSettings(duration=duration))
        out[name] = (margin, plant.contact_log().metrics())
    (m_step, c_step), (m_slow, c_slow) = out["set point"], out["slowed"]
    assert m_step < -0.1 and c_step.min_normal_force == 0.0 and c_step.max_tilt > 0.05
    assert m_slow > 0.03 and c_slow.min_normal_force > 3.0 and c_slow.max_tilt < 0.002


def test_the_safe_spec_derives_its_acceleration_limit() -> None:
    """controllers/thesis_mmr_6dof_safe.toml gives no a_max: the tip-over limit of its start posture is used;
    with the scene planned, the arm phase is the checked straight segment, retimed, then time-scaled."""
    from mmpc.app.experiment import run_spec
    from mmpc.app.spec import load_spec

    result = run_spec(load_spec(f"{pytest.ROOT}/controllers/thesis_mmr_6dof_safe.toml", ["task.duration=0.3"]))  # type: ignore[attr-defined]
    support = result.summary["plan"]["support"]
    assert support["base_a_max"] == support["base_a_limit"] == pytest.approx(0.866, abs=1e-3)
    assert support["base_friction_needed"] == pytest.approx(support["base_a_max"] / G, rel=1e-9)
    assert support["arm_motion"] == "the planned arm trajectory, time-scaled" and support["arm_time_scale"] >= 1.0
    assert result.summary["scene"]["plan"]["arm"]["motion"] == "straight segment (free), tracked as a trajectory"
