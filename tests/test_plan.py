"""mmpc.plan: standoff geometry, the thesis's section 4.6 numbers, inverse geometry, references, two phases."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mmpc.errors import ParameterError, PlanningError
from mmpc.plan import (
    THESIS_WRIST_GOAL,
    DlsArmIK,
    JointSetpoint,
    PathLimits,
    Reference,
    RuckigLine,
    RuckigProfile,
    StraightLine,
    SwitchCondition,
    dls_ik,
    plan_two_phase,
    standoff_point,
    standoff_point_as_printed,
    target_in_arm_frame,
    thesis_arm_fk,
    thesis_arm_ik,
)
from mmpc.robot import load_robot

URDF = Path(__file__).resolve().parents[1] / "urdf"
L1, L2, L3 = 0.5, 1.0, 1.0
A_THESIS, N_THESIS, R_THESIS = (1.0, 1.0), (30.0, 50.0, 1.75), (L2 + L3) / 2
M_PRINTED = np.array([29.1349, 49.4907])  # eq. 4.16
Q_DESIRED_PRINTED = np.array([0.5321, 0.0, 1.5669])  # section 4.6, theta_1d..theta_3d
Q_INIT_THESIS = np.array([0.0, -np.pi / 3, np.pi / 7, 3 * np.pi / 4, np.pi / 8, np.pi / 5])


@pytest.fixture(scope="module")
def arm6():
    return load_robot(URDF / "arm_6dof.urdf", load_visuals=False)


@pytest.fixture(scope="module")
def mmr():
    return load_robot(URDF / "mmr_6dof.urdf", "planar", load_visuals=False)


# --- standoff point -------------------------------------------------------------------------------


def test_standoff_geometry_random():
    rng = np.random.default_rng(0)
    for _ in range(200):
        a = rng.uniform(-20, 20, 2)
        n = np.r_[rng.uniform(-20, 20, 2), rng.uniform(0, 2)]
        r = rng.uniform(0.1, 3.0)
        if np.hypot(*(n[:2] - a)) <= r:
            continue
        so = standoff_point(a, n, r)
        assert np.hypot(*(n[:2] - so.point)) == pytest.approx(r, rel=1e-12)
        u, w = so.point - a, n[:2] - a
        assert abs(u[0] * w[1] - u[1] * w[0]) < 1e-9 * np.dot(w, w)  # collinear A, M, N'
        assert np.dot(u, w) >= 0.0  # M between A and N'
        assert so.distance == pytest.approx(np.hypot(*u), abs=1e-9)
        assert so.alpha == pytest.approx(np.arctan2(w[1], w[0]))


def test_standoff_exactly_at_radius_does_not_move():
    so = standoff_point((0.0, 0.0), (2.0, 0.0, 1.0), 2.0)
    assert so.distance == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(so.point, [0.0, 0.0], atol=1e-12)


def test_standoff_errors():
    with pytest.raises(PlanningError, match=r"A = \(30, 50\).*N' = \(30, 50\)"):
        standoff_point((30.0, 50.0), N_THESIS, 1.0)
    with pytest.raises(PlanningError, match=r"A = \(29.5, 50\).*N' = \(30, 50\).*overshoot"):
        standoff_point((29.5, 50.0), N_THESIS, 1.0)
    with pytest.raises(ParameterError, match="base_start"):
        standoff_point((np.nan, 1.0), N_THESIS, 1.0)
    with pytest.raises(ParameterError, match="target"):
        standoff_point(A_THESIS, (30.0, np.inf, 1.75), 1.0)
    with pytest.raises(ParameterError, match="radius"):
        standoff_point(A_THESIS, N_THESIS, 0.0)
    with pytest.raises(ParameterError, match="radius"):
        standoff_point(A_THESIS, N_THESIS, np.nan)


# --- the thesis's printed numbers (eq. 4.16, 4.18, section 4.6 posture) ----------------------------


def test_correct_construction_differs_from_print():
    so = standoff_point(A_THESIS, N_THESIS, R_THESIS)
    np.testing.assert_allclose(so.point, [29.4907, 49.1394], atol=5e-5)
    assert np.degrees(so.alpha) == pytest.approx(59.38, abs=5e-3)  # "alpha ≈ 60°"
    assert np.abs(so.point - M_PRINTED).max() > 0.3


def test_printed_m_is_swapped_atan2_with_transposed_digits():
    """Eq. 4.14 taken literally (atan2(dx, dy)) gives (29.1394, 49.4907); the print reads 29.1349."""
    lit = standoff_point_as_printed(A_THESIS, N_THESIS, R_THESIS)
    assert round(float(lit.point[1]), 4) == M_PRINTED[1]
    x = f"{lit.point[0]:.4f}"
    assert x == "29.1394"
    assert sorted(x) == sorted("29.1349") and sum(a != b for a, b in zip(x, "29.1349", strict=True)) == 2
    # no R or angle convention of a family of plausible slips reproduces 29.1349 together with 49.4907
    dx, dy = np.array(N_THESIS[:2]) - A_THESIS
    angles = {
        "atan2(dy, dx)": np.arctan2(dy, dx),
        "atan2(dx, dy)": np.arctan2(dx, dy),
        "60 deg": np.pi / 3,
        "30 deg": np.pi / 6,
        "degrees as radians": np.degrees(np.arctan2(dy, dx)),
        "atan2(yN, xN)": np.arctan2(50.0, 30.0),
        "atan2(xN, yN)": np.arctan2(30.0, 50.0),
    }
    matches = []
    for radius in (0.5, 1.0, 1.5, 2.0, np.sqrt(2.0)):
        for label, alpha in angles.items():
            for swap in (False, True):
                c, s = (np.sin(alpha), np.cos(alpha)) if swap else (np.cos(alpha), np.sin(alpha))
                m = np.round([N_THESIS[0] - radius * c, N_THESIS[1] - radius * s], 4)
                if m[1] == M_PRINTED[1]:
                    matches.append((radius, label, swap, m[0]))
                assert not np.array_equal(m, M_PRINTED), (radius, label, swap)
    assert {(r, lab, sw) for r, lab, sw, _ in matches} == {(1.0, "atan2(dx, dy)", False), (1.0, "atan2(dy, dx)", True)}
    assert {x for *_, x in matches} == {29.1394}
    # the literal M is the mirror image of the correct one about the 45° line through N'
    ok = standoff_point(A_THESIS, N_THESIS, R_THESIS).point
    n = np.array(N_THESIS[:2])
    np.testing.assert_allclose((lit.point - n)[::-1], ok - n, atol=1e-12)


def test_printed_posture_comes_from_printed_m_with_heading_zero():
    """θd = [0.5321, 0, 1.5669] is the IK of N from the printed M (29.1349, ...), base heading ignored."""
    rel = np.r_[np.array(N_THESIS[:2]) - M_PRINTED, N_THESIS[2] - 0.25]
    q = thesis_arm_ik(rel, L1, L2, L3, elbow="down")
    np.testing.assert_allclose(q, Q_DESIRED_PRINTED, atol=5e-5)
    # from the untransposed literal M, the posture would have been [0.5343, 0, 1.5708]
    lit = standoff_point_as_printed(A_THESIS, N_THESIS, R_THESIS).point
    q_lit = thesis_arm_ik(np.r_[np.array(N_THESIS[:2]) - lit, 1.5], L1, L2, L3)
    np.testing.assert_allclose(q_lit, [0.5343, 0.0, np.pi / 2], atol=1e-4)
    assert abs(q_lit[2] - Q_DESIRED_PRINTED[2]) > 3e-3


def test_printed_eq_4_22_4_23_fail_where_corrected_form_works():
    def tau_printed(y, z, s1):  # eq. 4.22 as printed, (y / s1)² for the horizontal distance
        with np.errstate(divide="ignore", invalid="ignore"):
            return ((y / s1) ** 2 + (z - L1) ** 2 - (L2**2 + L3**2)) / (2 * L2 * L3)

    assert np.isnan(tau_printed(0.0, 1.5, np.sin(0.0)))  # target in the x-z plane: 0/0
    q = thesis_arm_ik((1.2, 0.0, 1.3), L1, L2, L3)
    np.testing.assert_allclose(thesis_arm_fk(q, L1, L2, L3), [1.2, 0.0, 1.3], atol=1e-12)
    # eq. 4.23 as printed (r and h exchanged, y for r) does not give the printed θ2 = 0 at the printed M
    y, h = N_THESIS[1] - M_PRINTED[1], N_THESIS[2] - L1 - 0.25
    c3, s3 = np.cos(Q_DESIRED_PRINTED[2]), np.sin(Q_DESIRED_PRINTED[2])
    den = (L2 + L3 * c3) ** 2 + (L3 * s3) ** 2
    q2_printed = np.arctan2((y * (L2 + L3 * c3) - h * L2 * s3) / den, (h * (L2 + L3 * c3) + y * L2 * s3) / den)
    assert abs(q2_printed) > 0.3


def test_thesis_line_eq_4_18_ends_at_n_not_m():
    line = StraightLine(A_THESIS, N_THESIS[:2], 60.0)
    np.testing.assert_allclose(line.slope, [0.4833, 0.8167], atol=5e-5)
    np.testing.assert_allclose(line.offset, [1.0, 1.0])
    assert line.slope[1] / line.slope[0] == pytest.approx(1.69, abs=5e-3)  # y = 1.69 x - 0.69
    to_m = StraightLine(A_THESIS, standoff_point(A_THESIS, N_THESIS, R_THESIS).point, 60.0)
    assert np.abs(to_m.slope - [0.4833, 0.8167]).max() > 5e-3


# --- analytic inverse geometry ---------------------------------------------------------------------


def test_thesis_fk_matches_pinocchio(arm6):
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = arm6.random_configuration(rng)
        np.testing.assert_allclose(arm6.ee_position(q), thesis_arm_fk(q[:3], L1, L2, L3), atol=1e-12)


@pytest.mark.parametrize("elbow", ["up", "down"])
def test_thesis_ik_against_pinocchio(arm6, elbow):
    rng = np.random.default_rng(2)
    for _ in range(50):
        q_true = arm6.random_configuration(rng)
        target = arm6.ee_position(q_true)
        q123 = thesis_arm_ik(target, L1, L2, L3, elbow=elbow)
        q = np.r_[q123, rng.uniform(-3, 3, 3)]  # the wrist does not move the wrist centre
        np.testing.assert_allclose(arm6.ee_position(q), target, atol=1e-9)
        assert (q123[2] >= -1e-12) if elbow == "down" else (q123[2] <= 1e-12)


def test_thesis_ik_errors():
    with pytest.raises(PlanningError, match=r"2.5 m from the shoulder.*reach \[0, 2\]"):
        thesis_arm_ik((2.5, 0.0, L1), L1, L2, L3)
    with pytest.raises(PlanningError, match="reach"):
        thesis_arm_ik((0.5, 0.0, L1), L1, 1.0, 0.3)  # inside the inner hole |l2 - l3| = 0.7
    with pytest.raises(ParameterError, match="elbow"):
        thesis_arm_ik((1.0, 0.0, 1.0), L1, L2, L3, elbow="sideways")
    with pytest.raises(ParameterError, match="target_in_arm_frame"):
        thesis_arm_ik((np.nan, 0.0, 1.0), L1, L2, L3)
    with pytest.raises(ParameterError, match="l2"):
        thesis_arm_ik((1.0, 0.0, 1.0), L1, -1.0, L3)


# --- damped least squares --------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["arm_6dof", "ur5", "panda"])
def test_dls_ik_converges(name):
    robot = load_robot(URDF / "arm_6dof.urdf" if name == "arm_6dof" else name, load_visuals=False)
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    rng = np.random.default_rng(3)
    for _ in range(15):
        q_true = robot.random_configuration(rng)
        target = robot.ee_position(q_true)
        q0 = np.clip(q_true + rng.normal(0.0, 0.3, robot.nq), lo, hi)
        res = dls_ik(robot, None, target, q0, tol=1e-8)
        assert res.converged and res.error < 1e-8
        np.testing.assert_allclose(robot.ee_position(res.q), target, atol=1e-8)
        assert np.all(res.q >= lo - 1e-12) and np.all(res.q <= hi + 1e-12)


def test_dls_ik_respects_limits_when_the_target_pulls_outside():
    robot = load_robot("panda", load_visuals=False)
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    q0 = np.array([0, -0.785, 0, -2.356, 0, 1.571, 0.785, 0.02, 0.02])
    res = dls_ik(robot, None, [0.3, 0.2, 0.5], q0)
    assert np.all(res.q >= lo) and np.all(res.q <= hi)
    res = dls_ik(robot, None, [3.0, 0.0, 0.5], q0, max_iter=50, raise_on_failure=False)  # out of reach
    assert not res.converged and np.all(res.q >= lo) and np.all(res.q <= hi)


def test_dls_ik_planar_root_moves_only_the_arm(mmr):
    arm = ["joint1", "joint2", "joint3"]
    q0 = mmr.neutral()
    q0[:3] = (2.0, -1.0, 0.7)
    target = np.array([2.5, -0.2, 1.4])
    res = dls_ik(mmr, "ee", target, q0, joints=arm)
    np.testing.assert_allclose(mmr.ee_position(res.q), target, atol=1e-6)
    moved = np.flatnonzero(np.abs(res.q - q0) > 0)
    idx = [mmr.model.joints[mmr.model.getJointId(j)].idx_q for j in arm]
    assert set(moved) <= set(idx)


def test_dls_ik_errors(arm6):
    q0 = np.array([0.0, 0.3, 0.8, 0.0, 0.0, 0.0])
    with pytest.raises(PlanningError, match=r"residual [0-9.]+ m"):
        dls_ik(arm6, "ee", [5.0, 0.0, 0.5], q0, max_iter=30)
    with pytest.raises(ParameterError, match="elbow_joint"):
        dls_ik(arm6, "ee", [1.0, 0.0, 0.5], q0, joints=["elbow_joint"])
    with pytest.raises(ParameterError, match="target_position"):
        dls_ik(arm6, "ee", [np.nan, 0.0, 0.5], q0)
    with pytest.raises(ParameterError, match="q0"):
        dls_ik(arm6, "ee", [1.0, 0.0, 0.5], q0[:3])


# --- references ------------------------------------------------------------------------------------


def _check_derivatives(ref: Reference, *, rtol_scale: float, dt: float = 1e-4) -> None:
    ts = np.linspace(0.02, 0.98, 97) * ref.duration
    p_plus, v_plus, _ = ref.sample_many(ts + dt)
    p_minus, v_minus, _ = ref.sample_many(ts - dt)
    _, v, a = ref.sample_many(ts)
    np.testing.assert_allclose((p_plus - p_minus) / (2 * dt), v, atol=1e-5 * rtol_scale)
    np.testing.assert_allclose((v_plus - v_minus) / (2 * dt), a, atol=1e-3 * rtol_scale)


def _check_ends_and_continuity(ref: Reference, start, goal) -> None:
    np.testing.assert_allclose(ref.sample(0.0).pos, start, atol=1e-9)
    np.testing.assert_allclose(ref.sample(ref.duration).pos, goal, atol=1e-9)
    for t in (ref.duration + 1e-9, ref.duration + 10.0):
        p, v, a = ref.sample(t)
        np.testing.assert_allclose(p, goal, atol=1e-9)
        assert not v.any() and not a.any()
    p, v, _ = ref.sample(-1.0)
    np.testing.assert_allclose(p, start)
    assert not v.any()
    ts = np.linspace(-0.1, 1.1, 4001) * ref.duration
    pos, vel, _ = ref.sample_many(ts)
    steps = np.linalg.norm(np.diff(pos, axis=0), axis=1)  # no jump: |Δp| <= max |v| Δt
    assert steps.max() <= np.linalg.norm(vel, axis=1).max() * (ts[1] - ts[0]) * (1 + 1e-6) + 1e-12
    for t in ts[::400]:  # scalar and vectorized agree
        s1, sm = ref.sample(t), ref.sample_many([t])
        np.testing.assert_allclose(s1.pos, sm.pos[0], atol=1e-12)
        np.testing.assert_allclose(s1.vel, sm.vel[0], atol=1e-12)


@pytest.mark.parametrize("profile", ["linear", "quintic"])
def test_straight_line(profile):
    start, goal = np.array([1.0, 1.0]), np.array([30.0, 50.0])
    line = StraightLine(start, goal, 60.0, profile)
    assert isinstance(line, Reference) and line.dim == 2 and line.duration == 60.0
    _check_ends_and_continuity(line, start, goal)
    _check_derivatives(line, rtol_scale=1.0)
    if profile == "linear":
        np.testing.assert_allclose(line.sample(17.0).vel, (goal - start) / 60.0)
    else:
        for t in (0.0, 60.0):
            assert not line.sample(t).vel.any() and not line.sample(t).acc.any()


def test_joint_setpoint():
    sp = JointSetpoint(THESIS_WRIST_GOAL)
    for t in (-1.0, 0.0, 3.0):
        p, v, a = sp.sample(t)
        np.testing.assert_allclose(p, THESIS_WRIST_GOAL)
        assert not v.any() and not a.any()
    assert sp.sample_many([0.0, 1.0, 2.0]).pos.shape == (3, 3) and sp.duration == 0.0


def test_ruckig_profile_respects_limits():
    rng = np.random.default_rng(4)
    start, goal = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
    v_max, a_max, j_max = np.array([1.0, 0.5, 2.0]), np.array([2.0, 1.0, 3.0]), np.array([5.0, 4.0, 10.0])
    ref = RuckigProfile(start, goal, v_max, a_max, j_max)
    assert isinstance(ref, Reference) and ref.duration > 0
    _check_ends_and_continuity(ref, start, goal)
    _check_derivatives(ref, rtol_scale=10.0)
    ts = np.linspace(0.0, ref.duration, 5001)
    _, v, a = ref.sample_many(ts)
    assert np.all(np.abs(v) <= v_max + 1e-9) and np.all(np.abs(a) <= a_max + 1e-9)
    jerk = np.diff(a, axis=0) / np.diff(ts)[:, None]
    assert np.all(np.abs(jerk) <= j_max * (1 + 1e-6) + 1e-9)
    slow = RuckigProfile(start, goal, v_max, a_max, j_max, min_duration=2 * ref.duration)
    assert slow.duration == pytest.approx(2 * ref.duration)


def test_ruckig_profile_initial_state():
    ref = RuckigProfile([0.0], [1.0], 2.0, 4.0, 20.0, v0=[0.5], a0=[0.0])
    np.testing.assert_allclose(ref.sample(0.0).vel, [0.5])


def test_ruckig_line_stays_on_the_line():
    start, goal = np.array([1.0, 1.0]), np.array([29.4907, 49.1394])
    ref = RuckigLine(start, goal, v_max=1.0, a_max=0.5, j_max=1.0)
    _check_ends_and_continuity(ref, start, goal)
    _check_derivatives(ref, rtol_scale=10.0)
    ts = np.linspace(0.0, ref.duration, 2001)
    p, v, a = ref.sample_many(ts)
    u = (goal - start) / np.linalg.norm(goal - start)
    off = (p - start) @ np.array([-u[1], u[0]])
    assert np.abs(off).max() < 1e-9
    assert np.linalg.norm(v, axis=1).max() <= 1.0 + 1e-9 and np.linalg.norm(a, axis=1).max() <= 0.5 + 1e-9
    assert ref.duration >= ref.length / 1.0


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"v_max": 0.0}, "v_max"),
        ({"a_max": [1.0, -1.0]}, r"a_max\[1\]"),
        ({"j_max": np.nan}, "j_max"),
        ({"v_max": np.inf}, "v_max"),
    ],
)
def test_ruckig_infeasible_limits(kwargs, name):
    limits = {"v_max": 1.0, "a_max": 1.0, "j_max": 1.0} | kwargs
    with pytest.raises(ParameterError, match=name):
        RuckigProfile([0.0, 0.0], [1.0, 1.0], **limits)
    with pytest.raises(ParameterError, match=name.split("\\")[0]):
        RuckigLine([0.0, 0.0], [1.0, 1.0], *(np.ravel(limits[k])[-1] for k in ("v_max", "a_max", "j_max")))


def test_reference_errors():
    with pytest.raises(ParameterError, match="duration"):
        StraightLine([0.0], [1.0], 0.0)
    with pytest.raises(ParameterError, match="goal"):
        StraightLine([0.0, 0.0], [1.0], 1.0)
    with pytest.raises(ParameterError, match="profile"):
        StraightLine([0.0], [1.0], 1.0, "cubic")
    with pytest.raises(ParameterError, match="finite"):
        StraightLine([0.0], [1.0], 1.0).sample(np.nan)


# --- two-phase plan --------------------------------------------------------------------------------


def _full_q(mmr, pose, q_arm):
    q = mmr.neutral()
    q[:3] = pose
    i1 = mmr.model.joints[mmr.model.getJointId("joint1")].idx_q
    q[i1 : i1 + 6] = q_arm
    return q


def test_plan_two_phase_thesis(mmr):
    plan = plan_two_phase(A_THESIS, N_THESIS, Q_INIT_THESIS, duration=60.0)
    assert [p.name for p in plan.phases] == ["base", "arm"]
    base = plan.phase("base").reference
    np.testing.assert_allclose(base.sample(60.0).pos, plan.standoff.point, atol=1e-12)
    np.testing.assert_allclose(plan.q_arm_goal[:3], [0.0, 0.0, np.pi / 2], atol=1e-9)  # R = 1, N 1 m above
    np.testing.assert_allclose(plan.q_arm_goal[3:], THESIS_WRIST_GOAL)
    # the goal is where the wrist centre of mmr_6dof lands on N, at the nominal pose and at a perturbed one
    for pose in (plan.nominal_base_pose, plan.nominal_base_pose + np.array([0.05, -0.03, 0.1])):
        q_arm = plan.phase("arm").replan(pose).sample(0.0).pos
        np.testing.assert_allclose(mmr.ee_position(_full_q(mmr, pose, q_arm)), N_THESIS, atol=1e-9)
    # the thesis's posture: printed M with the base heading taken as 0
    np.testing.assert_allclose(plan.arm_goal_at([*M_PRINTED, 0.0])[:3], Q_DESIRED_PRINTED, atol=5e-5)


@pytest.mark.parametrize("root", ["planar", "planar_se2"])
def test_plan_two_phase_dls_strategy(root):
    mmr = load_robot(URDF / "mmr_6dof.urdf", root, load_visuals=False)
    arm = [f"joint{i}" for i in range(1, 7)]
    ik = DlsArmIK(mmr, arm, "ee", q_template=mmr.neutral())
    plan = plan_two_phase(A_THESIS, N_THESIS, [0.3, 0.2, 0.8, 0.0, 0.0, 0.0], duration=60.0, arm_ik=ik)
    pose = plan.nominal_base_pose + np.array([0.02, 0.04, -0.2])
    q_arm = plan.arm_goal_at(pose)
    np.testing.assert_allclose(mmr.ee_position(ik.full_configuration(pose, q_arm)), N_THESIS, atol=1e-5)


def test_plan_two_phase_ruckig_and_tracked_point():
    limits = PathLimits(v_max=1.0, a_max=0.5, j_max=1.0)
    plan = plan_two_phase((1.0, 1.0, 0.0), N_THESIS, Q_INIT_THESIS, base_reference="ruckig", limits=limits)
    ref = plan.phase("base").reference
    assert isinstance(ref, RuckigLine)
    np.testing.assert_allclose(ref.sample(ref.duration + 1.0).pos, plan.standoff.point, atol=1e-9)
    c = (0.1, 0.0)
    plan_c = plan_two_phase((1.0, 1.0, 0.0), N_THESIS, Q_INIT_THESIS, duration=60.0, tracked_point=c)
    ref_c = plan_c.phase("base").reference
    a = plan_c.standoff.alpha
    np.testing.assert_allclose(ref_c.sample(0.0).pos, [1.1, 1.0], atol=1e-12)
    np.testing.assert_allclose(ref_c.sample(60.0).pos, plan_c.standoff.point + 0.1 * np.array([np.cos(a), np.sin(a)]))


def test_plan_two_phase_errors():
    with pytest.raises(PlanningError, match="not reachable from the standoff point M"):
        plan_two_phase(A_THESIS, (30.0, 50.0, 4.0), Q_INIT_THESIS, duration=60.0)
    with pytest.raises(PlanningError, match="overshoot"):
        plan_two_phase((29.8, 50.0), N_THESIS, Q_INIT_THESIS, duration=60.0)
    with pytest.raises(ParameterError, match="duration or limits"):
        plan_two_phase(A_THESIS, N_THESIS, Q_INIT_THESIS)
    with pytest.raises(ParameterError, match="needs limits"):
        plan_two_phase(A_THESIS, N_THESIS, Q_INIT_THESIS, base_reference="ruckig")
    with pytest.raises(ParameterError, match="v_max"):
        PathLimits(v_max=-1.0, a_max=1.0, j_max=1.0)
    with pytest.raises(ParameterError, match="position_tol"):
        SwitchCondition(position_tol=0.0)
    with pytest.raises(ParameterError, match="q0_arm"):
        plan_two_phase(A_THESIS, N_THESIS, [0.0, 0.0, 0.0], duration=60.0)
    with pytest.raises(ParameterError, match="planar root"):
        DlsArmIK(load_robot(URDF / "arm_6dof.urdf", load_visuals=False), ["joint1"])


def test_switch_condition_and_arm_frame():
    sw = SwitchCondition(position_tol=0.01, speed_tol=0.02, dwell=0.5)
    assert sw.is_met(0.005, 0.01) and not sw.is_met(0.02, 0.0) and not sw.is_met(0.0, 0.03)
    p = target_in_arm_frame((1.0, 2.0, np.pi / 2), (1.0, 3.0, 1.0), 0.25)
    np.testing.assert_allclose(p, [1.0, 0.0, 0.75], atol=1e-12)
