"""Free-path minimum-time references (mmpc/plan/min_time.py) against closed forms, finite differences and an
independent plant."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from mmpc.errors import ParameterError, PlanningError
from mmpc.plan import MinTimeReference, check_on_plant, min_time_reference
from mmpc.plan.min_time import casadi_rnea
from mmpc.plan.time_optimal import minimum_time
from mmpc.robot import load_robot

ROOT = Path(__file__).resolve().parents[1]

# one revolute joint about the vertical (gravity does no work): a point mass of 2 kg at 0.5 m, I = 0.5 kg m²
TURNTABLE = """<robot name="turntable">
  <link name="base"/>
  <joint name="j" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-10" upper="10" effort="5" velocity="{v}"/></joint>
  <link name="arm"><inertial><origin xyz="0.5 0 0"/><mass value="2"/>
    <inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>"""


def turntable(tmp_path: Path, v: float = 100.0):
    path = tmp_path / "turntable.urdf"
    path.write_text(TURNTABLE.format(v=v))
    return load_robot(str(path), load_visuals=False)


def test_bang_bang_closed_form(tmp_path: Path) -> None:
    """I q̈ = τ, |τ| ≤ τ_max, rest to rest over d: T = 2 sqrt(d I / τ_max) (switch at the half, on a knot)."""
    robot = turntable(tmp_path)
    d, inertia, tau = 2.0, 0.5, 5.0
    ref = min_time_reference(robot, [0.0], [d], tau, intervals=10)
    assert ref.duration == pytest.approx(2.0 * math.sqrt(d * inertia / tau), rel=1e-6)
    _, _, a = ref.knots
    assert np.allclose(np.abs(a), tau / inertia, rtol=1e-5)  # bang-bang at the limit
    # at 100 % of the limit the plant rides the limit; the switch (at T/2 = 0.894 s) falls between two 1 ms samples
    # and the check's feedforward (the mean acceleration over each step) follows it: the sample's acceleration
    # held over that step left a 4.5 mm lag the saturated plant could not make up
    assert ref.check is not None and ref.check.saturated > 0.3 and ref.check.final_error < 1e-4
    slack = min_time_reference(robot, [0.0], [d], tau, intervals=10, margin=0.9)
    assert slack.duration == pytest.approx(ref.duration / math.sqrt(0.9), rel=1e-6)
    assert slack.check is not None and slack.check.final_error < 1e-4 and slack.check.saturated == 0.0


def test_speed_limit_closed_form(tmp_path: Path) -> None:
    """With |q̇| ≤ v: bang-coast-bang, T = d / v + v I / τ_max; the grid can only lengthen it."""
    robot = turntable(tmp_path, v=1.5)
    d, inertia, tau, v = 2.0, 0.5, 5.0, 1.5
    exact = d / v + v * inertia / tau
    ref = min_time_reference(robot, [0.0], [d], tau, intervals=24)
    assert exact - 1e-9 <= ref.duration <= 1.02 * exact
    assert np.max(np.abs(ref.sample_many(np.linspace(0, ref.duration, 500)).vel)) <= v + 1e-7


def test_reference_is_exactly_piecewise_quadratic() -> None:
    """Velocity = d/dt position, acceleration = d/dt velocity (finite differences), knots matched, rests outside."""
    rng = np.random.default_rng(0)
    a = rng.normal(size=(8, 2))
    h, q, v = 0.05, [np.zeros(2)], [np.array([0.3, -0.1])]
    for k in range(8):
        q.append(q[-1] + h * v[-1] + 0.5 * h * h * a[k])
        v.append(v[-1] + h * a[k])
    ref = MinTimeReference(8 * h, np.array(q), np.array(v), a)
    ts = np.linspace(0.013, 0.387, 41) + 1.1e-3  # off the knots (a jumps there)
    e = 1e-6
    s, sp, sm = ref.sample_many(ts), ref.sample_many(ts + e), ref.sample_many(ts - e)
    assert np.allclose((sp.pos - sm.pos) / (2 * e), s.vel, atol=1e-7)
    assert np.allclose((sp.vel - sm.vel) / (2 * e), s.acc, atol=1e-6)
    assert np.allclose(ref.sample_many(h * np.arange(9)).pos, np.array(q), atol=1e-14)
    assert np.allclose(ref.sample(1.0).pos, q[-1]) and not ref.sample(1.0).vel.any()


def test_casadi_jacobian_matches_finite_differences() -> None:
    """The transcription's torque Jacobian (computeRNEADerivatives through casadi) against central differences."""
    import casadi as ca

    robot = load_robot(str(ROOT / "urdf/arm_3dof.urdf"), load_visuals=False)
    model, data, n, K = robot.model, robot.model.createData(), robot.nv, 3
    f, keep = casadi_rnea(model, K)
    Q, V, A = (ca.MX.sym(s, n, K) for s in "QVA")
    jac = ca.Function("j", [Q, V, A], [ca.jacobian(f(Q, V, A), ca.vertcat(ca.vec(Q), ca.vec(V), ca.vec(A)))])
    rng = np.random.default_rng(1)
    x = [rng.normal(size=(n, K)) for _ in range(3)]
    J = np.asarray(jac(*x))

    def tau(z: np.ndarray) -> np.ndarray:
        qs, vs, as_ = (z[i * n * K : (i + 1) * n * K].reshape(n, K, order="F") for i in range(3))
        return np.concatenate([pin.rnea(model, data, qs[:, k], vs[:, k], as_[:, k]) for k in range(K)])

    z0 = np.concatenate([m.ravel(order="F") for m in x])
    e = 1e-6
    fd = np.column_stack([(tau(z0 + e * u) - tau(z0 - e * u)) / (2 * e) for u in np.eye(z0.size)])
    assert np.abs(J - fd).max() < 1e-6
    assert np.allclose(np.asarray(f(*x)).ravel(order="F"), tau(z0))
    del keep


def test_thesis_move_free_path_beats_the_straight_path() -> None:
    """2-DOF thesis move, |τ| ≤ 100 N m, |v| ≤ 20: faster than TOPP-RA on the segment, every limit held on a fine
    grid (RNEA recomputed here), and the plant check ran at 1 ms."""
    robot = load_robot(str(ROOT / "urdf/planar_2dof.urdf"), load_visuals=False)
    q0 = np.array([np.pi / 2, -np.pi / 2])
    ref = min_time_reference(robot, q0, -q0, 100.0, intervals=20)
    straight = minimum_time(robot, q0, -q0, 100.0, v_max=20.0, gridpoints=200)
    assert ref.duration < straight  # N = 20 is coarse (0.57 s); N = 60: 0.476 s (bench/near_limit.py)
    s = ref.sample_many(np.random.default_rng(2).uniform(0.0, ref.duration, 997))
    data = robot.model.createData()
    tau = np.array([pin.rnea(robot.model, data, p, v, a) for p, v, a in zip(s.pos, s.vel, s.acc, strict=True)])
    assert np.abs(tau).max() <= 100.0 + 1e-2  # exact on the check's grid (32 points per interval), O(step²) between
    assert np.abs(s.vel).max() <= 20.0 + 1e-6
    assert ref.check is not None and ref.check.dt == 1e-3 and ref.check.tracking_error < 1e-2


def test_plant_check_catches_an_infeasible_reference(tmp_path: Path) -> None:
    """A motion twice as fast as the limits allow: the saturated plant falls behind."""
    robot = turntable(tmp_path)
    ref = min_time_reference(robot, [0.0], [2.0], 5.0, intervals=10)
    q, v, a = ref.knots
    fast = MinTimeReference(ref.duration / 2, q, 2 * v, 4 * a)
    err, _, _, sat = check_on_plant(robot, fast, 5.0)
    assert err > 0.1 and sat > 0.9
    with pytest.raises(PlanningError, match="cannot follow"):
        min_time_reference(robot, [0.0], [2.0], 5.0, intervals=10, tolerance=1e-12)


def test_bad_input(tmp_path: Path) -> None:
    robot = turntable(tmp_path)
    with pytest.raises(ParameterError, match="margin"):
        min_time_reference(robot, [0.0], [1.0], 5.0, margin=1.5)
    with pytest.raises(ParameterError, match="check_dt"):
        min_time_reference(robot, [0.0], [1.0], 5.0, check_dt=0.01)
    with pytest.raises(ParameterError, match="position limits"):
        min_time_reference(robot, [0.0], [11.0], 5.0)


# --- retiming of waypoints (TOPP-RA) and sampled references ---------------------------------------------------
def test_retime_acceleration_and_speed_closed_forms(tmp_path: Path) -> None:
    """|q̈| ≤ a: T = 2 sqrt(d / a); with |q̇| ≤ v as well (v² < a d): T = d / v + v / a (TOPP-RA's grid: 0.5 %)."""
    from mmpc.plan import retime_waypoints

    robot = turntable(tmp_path)
    ref = retime_waypoints(robot, [[0.0], [0.5], [2.0]], a_max=3.0)
    assert ref.duration == pytest.approx(2.0 * math.sqrt(2.0 / 3.0), rel=5e-3)
    ref = retime_waypoints(robot, [[0.0], [2.0]], a_max=3.0, v_max=1.0)
    assert ref.duration == pytest.approx(2.0 / 1.0 + 1.0 / 3.0, rel=5e-3)
    s = ref.sample_many(np.linspace(0.0, ref.duration, 301))
    assert np.abs(s.vel).max() <= 1.0 + 1e-6 and np.abs(s.acc).max() <= 3.0 + 1e-6
    assert ref.check is None  # no torque limit: nothing for the plant to saturate


def test_retime_torque_equals_the_straight_path_bound() -> None:
    """Two waypoints: the same motion as TOPP-RA on the segment (mmpc.plan.time_optimal), a second code path."""
    from mmpc.plan import retime_waypoints

    robot = load_robot(str(ROOT / "urdf/planar_2dof.urdf"), load_visuals=False)
    q0 = np.array([np.pi / 2, -np.pi / 2])
    ref = retime_waypoints(robot, [q0, -q0], tau_max=100.0, margin=0.95)
    bound = minimum_time(robot, q0, -q0, 95.0, gridpoints=400)
    assert ref.duration == pytest.approx(bound, rel=2e-3)
    assert ref.check is not None and ref.check.tau_excess <= 1e-3 and ref.check.final_error < 1e-3
    # at 100 % of the limits the saturated plant follows to 7e-4 rad (the feedback has no room): a tighter tolerance
    with pytest.raises(PlanningError, match="use margin < 1"):
        retime_waypoints(robot, [q0, -q0], tau_max=100.0, tolerance=1e-4)


def test_sampled_reference_matches_what_it_is_given(tmp_path: Path) -> None:
    """Quintic through (t, q, v, a): every given value at every sample; a .csv and a .npz of the same read alike."""
    from mmpc.plan import SampledReference, load_samples

    t = np.linspace(0.0, 1.0, 11)
    q = np.column_stack([np.sin(t), t**3])
    v = np.column_stack([np.cos(t), 3 * t**2])
    a = np.column_stack([-np.sin(t), 6 * t])
    ref = SampledReference(t, q, v, a)
    s = ref.sample_many(t)
    assert np.allclose(s.pos, q, atol=1e-12) and np.allclose(s.vel, v, atol=1e-10) and np.allclose(s.acc, a, atol=1e-8)
    mid = ref.sample(0.55)
    assert np.allclose(mid.pos, [np.sin(0.55), 0.55**3], atol=1e-8)  # quintic Hermite: O(h⁶)
    csv = tmp_path / "s.csv"
    np.savetxt(csv, np.column_stack([t, q, v, a]), delimiter=",", header="t,q1,q2,v1,v2,a1,a2", comments="")
    np.savez(tmp_path / "s.npz", t=t, q=q, v=v, a=a)
    for path in (csv, tmp_path / "s.npz"):
        assert np.allclose(load_samples(path, 2).sample(0.55).acc, mid.acc, atol=1e-12)
    csv.write_text("0,1,2,3\n1,2,3,4\n")
    with pytest.raises(ParameterError, match="expected t and 2, 4 or 6 values"):
        load_samples(csv, 2)
    csv.write_text("0,1,2\n1,2,3,4\n")
    with pytest.raises(ParameterError, match="same number of values"):
        load_samples(csv, 2)


# --- the symbolic RNEA (exact Hessian) --------------------------------------------------------------------------
@pytest.mark.parametrize("source", ["urdf/planar_2dof.urdf", "urdf/arm_3dof.urdf", "urdf/arm_6dof.urdf", "panda"])
def test_symbolic_rnea_matches_pinocchio(source: str) -> None:
    """casadi's RNEA = pin.rnea; its Jacobian = computeRNEADerivatives; its Hessian (of a random projection of τ)
    = central differences of computeRNEADerivatives: three values against Pinocchio's own algorithms."""
    import casadi as ca

    from mmpc.plan.symbolic_rnea import symbolic_rnea

    robot = load_robot(source if source == "panda" else str(ROOT / source), load_visuals=False)
    model, data, n = robot.model, robot.model.createData(), robot.nv
    f = symbolic_rnea(model)
    x = ca.SX.sym("x", 3 * n)
    w = np.random.default_rng(3).normal(size=n)
    tau = f(x[:n], x[n : 2 * n], x[2 * n :])
    jac = ca.Function("j", [x], [ca.jacobian(tau, x)])
    hess = ca.Function("h", [x], [ca.hessian(ca.dot(ca.DM(w), tau), x)[0]])
    rng = np.random.default_rng(4)
    for _ in range(3):
        q, v, a = rng.uniform(-2.0, 2.0, (3, n))
        assert np.allclose(np.asarray(f(q, v, a)).ravel(), pin.rnea(model, data, q, v, a), atol=1e-10)
        J = np.asarray(jac(np.concatenate([q, v, a])))
        dq, dv, da = (np.array(m) for m in pin.computeRNEADerivatives(model, data, q, v, a))
        da[np.tril_indices(n, -1)] = da.T[np.tril_indices(n, -1)]
        assert np.allclose(J, np.hstack([dq, dv, da]), atol=1e-9)

        def grad(z: np.ndarray) -> np.ndarray:
            dq, dv, da = (np.array(m) for m in pin.computeRNEADerivatives(model, data, z[:n], z[n : 2 * n], z[2 * n :]))
            da[np.tril_indices(n, -1)] = da.T[np.tril_indices(n, -1)]
            return w @ np.hstack([dq, dv, da])

        z, e = np.concatenate([q, v, a]), 1e-6
        fd = np.column_stack([(grad(z + e * u) - grad(z - e * u)) / (2 * e) for u in np.eye(3 * n)])
        assert np.abs(np.asarray(hess(z)) - fd).max() < 1e-5 * max(1.0, np.abs(fd).max())


def test_symbolic_rnea_rejects_other_joints() -> None:
    from mmpc.plan.symbolic_rnea import symbolic_rnea

    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    with pytest.raises(ParameterError, match=r"'ball'.*nq=4"):
        symbolic_rnea(model)
    model = pin.Model()
    model.addJoint(0, pin.JointModelHZ(0.1), pin.SE3.Identity(), "screw")
    with pytest.raises(ParameterError, match=r"'screw'.*neither revolute nor prismatic"):
        symbolic_rnea(model)


def test_symbolic_and_callback_transcriptions_agree() -> None:
    """The same transcription solved with the exact Hessian (symbolic RNEA) and with the limited-memory one
    (pin.rnea through a callback): the same minimum time."""
    robot = load_robot(str(ROOT / "urdf/planar_2dof.urdf"), load_visuals=False)
    q0 = np.array([np.pi / 2, -np.pi / 2])
    exact = min_time_reference(robot, q0, -q0, 100.0, intervals=10)
    lbfgs = min_time_reference(robot, q0, -q0, 100.0, intervals=10, dynamics="callback")
    assert exact.duration == pytest.approx(lbfgs.duration, rel=1e-5)
    with pytest.raises(ParameterError, match="dynamics"):
        min_time_reference(robot, q0, -q0, 100.0, dynamics="finite_differences")


def test_thesis_6dof_free_path_beats_the_straight_path() -> None:
    """The 6-DOF arm's section 4.6 move under its URDF limits (100 N m, 10 rad/s), a coarse transcription (16
    intervals; 60: 0.2447 s in ~5 s of CPU, bench/near_limit.py arms): faster than TOPP-RA on the segment, every
    limit held on a grid recomputed here, the plant check passed."""
    robot = load_robot(str(ROOT / "urdf/arm_6dof.urdf"), load_visuals=False)
    q0 = np.array([0.0, -np.pi / 3, 0.4487989505128276, 3 * np.pi / 4, np.pi / 8, np.pi / 5])
    qg = np.array([0.5321, 0.0, 1.5669, np.pi, np.pi / 4, np.pi / 6])
    ref = min_time_reference(robot, q0, qg, 100.0, intervals=16, margin=0.95)
    straight = minimum_time(robot, q0, qg, 95.0, v_max=9.5, gridpoints=200)
    assert ref.duration < 0.95 * straight
    s = ref.sample_many(np.random.default_rng(5).uniform(0.0, ref.duration, 499))
    data = robot.model.createData()
    tau = np.array([pin.rnea(robot.model, data, p, v, a) for p, v, a in zip(s.pos, s.vel, s.acc, strict=True)])
    assert np.abs(tau).max() <= 95.0 + 1e-2 and np.abs(s.vel).max() <= 9.5 + 1e-6
    assert ref.check is not None and ref.check.tracking_error < 1e-2 and ref.check.final_error < 1e-2
