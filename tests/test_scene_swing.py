"""What the collision-aware planner checks is what the closed loop runs (issue 20): the set point's swing predicted
(:func:`mmpc.scene.arm_swing.pd_step_path`, against the second-order step's closed form and against a run's
recording), the whole-body mode's goal posture checked along the base path and its swing checked before
simulating; and the omni base's SE(2) path, its headings tracked (ur5_omni_obstacles.toml, shortened)."""

from __future__ import annotations

import itertools
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from mmpc.app.build import build_robot
from mmpc.app.cli import main
from mmpc.app.spec import load_spec
from mmpc.app.tasks.mm_bases import mobile_base
from mmpc.app.tasks.mobile_manipulator import build_plan
from mmpc.app.tasks.scene_plan import plan_in_scene
from mmpc.control.laws import PDGains
from mmpc.errors import ParameterError, PlanningError
from mmpc.scene.arm_swing import pd_step_path
from mmpc.scene.base_path import PathReference

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "controllers"
#: The safe thesis task, unshaped (the conftest fixture safe_line: the thesis's line and set-point arm swing,
#: which the spec's support shaping replaces), from near M (8 s of driving), at 2 ms steps.
SHORT = ["task.base_start=[27.0, 45.0]", "task.travel_time=8.0", "task.duration=16.0", "sim.dt=0.002"]
KP = np.array([21.0, 21.0, 25.0, 17.0, 25.0, 25.0])  # thesis_mmr_6dof_safe.toml's arm gains
KD = np.array([9.0, 9.0, 10.0, 7.0, 10.0, 10.0])
SAFE_GAINS = PDGains(KP, KD)


def _step(e0: float, kp: float, kd: float, t: np.ndarray) -> np.ndarray:
    """e(t) of ë + kd ė + kp e = 0, e(0) = e0, ė(0) = 0, in closed form (under- or overdamped)."""
    disc = kd * kd - 4.0 * kp
    if disc < 0.0:
        zw, wd = kd / 2.0, np.sqrt(-disc) / 2.0
        return e0 * np.exp(-zw * t) * (np.cos(wd * t) + zw / wd * np.sin(wd * t))
    r1, r2 = (-kd + np.sqrt(disc)) / 2.0, (-kd - np.sqrt(disc)) / 2.0
    return e0 * (r2 * np.exp(r1 * t) - r1 * np.exp(r2 * t)) / (r2 - r1)


def test_pd_step_path_is_the_second_order_step() -> None:
    start, goal = np.array([0.0, 1.2, -2.6]), np.array([1.0, -0.5, -1.0])
    kp, kd = np.array([21.0, 25.0, 4.0]), np.array([9.0, 8.0, 6.0])  # under-, under-, overdamped
    sw = pd_step_path(start, goal, kp, kd, resolution=0.01)
    for j in range(3):
        np.testing.assert_allclose(
            sw.q[1:-1, j] - goal[j], _step(start[j] - goal[j], kp[j], kd[j], sw.t[1:-1]), atol=1e-9
        )
    assert np.abs(np.diff(sw.q, axis=0)).max() <= 0.01 + 1e-12  # checked at the stated resolution
    np.testing.assert_array_equal(sw.q[0], start)
    np.testing.assert_array_equal(sw.q[-1], goal)
    # not the straight segment: the joints' errors decay at different rates
    frac = (sw.q[len(sw.t) // 4] - start) / (goal - start)
    assert np.ptp(frac) > 0.05
    with pytest.raises(ParameterError, match="kp and kd must be > 0"):
        pd_step_path(start, goal, kp, 0.0 * kd)


def test_set_point_swing_checked_is_the_one_run(capsys: pytest.CaptureFixture[str], safe_line: Path) -> None:
    from mmpc.app.experiment import run_spec

    res = run_spec(load_spec(str(safe_line), SHORT))
    arm = res.summary["scene"]["plan"]["arm"]
    assert arm["motion"].startswith("set point: the closed loop's predicted swing checked")
    rec = res.recording
    k = int(np.searchsorted(rec.t, res.summary["metrics"]["switch_time"] - 1e-9))
    qa, goal = rec.y[:, 2:], rec.y_ref[-1, 2:]
    sw = pd_step_path(qa[k], goal, KP, KD, resolution=1e-3, dt=1e-4)
    pred = np.column_stack([np.interp(rec.t[k:] - rec.t[k], sw.t, sw.q[:, j]) for j in range(6)])
    swing = float(np.abs(goal - qa[k]).max())
    # a 4.2 rad swing followed to 0.011 rad (measured: the decoupled controller ignores the base's reaction, the
    # torque is held over each 2 ms step): well within one check resolution of 0.01 rad plus the interpolation
    assert swing > 3.0 and np.abs(qa[k:] - pred).max() <= 0.015


def _plan(spec_path: Path, sets: list[str], gains: PDGains | None = SAFE_GAINS) -> SimpleNamespace:
    """The collision-aware plan of a spec, without simulating: plan, scene, info, q0, robot, arm_q."""
    spec = load_spec(str(spec_path), sets)
    robot = build_robot(spec, load_visuals=True)
    plant = mobile_base(spec, robot)
    model = robot.model
    arm = [model.names[j] for j in range(4, model.njoints) if model.idx_vs[j] in plant.other_v_index]
    plan, q0 = build_plan(spec, robot, plant, arm)
    offset = list(spec.base_controller.offset) if spec.base_controller.offset else [0.0, 0.0]
    new, scene, info = plan_in_scene(spec, robot, plan, q0, offset, arm, plant.n_drive, gains)
    arm_q = [model.idx_qs[model.getJointId(j)] for j in arm]
    return SimpleNamespace(robot=robot, plan=new, scene=scene, info=info, q0=q0, arm_q=arm_q)


def _goal_ee_at(safe_line: Path, fraction: float) -> np.ndarray:
    """The end effector of the safe task's goal posture with the base a fraction of the way along A -> M."""
    r = _plan(safe_line, SHORT)
    robot, plan, q0, arm_q = r.robot, r.plan, r.q0, r.arm_q
    q = q0.copy()
    a, m = plan.base_start, plan.nominal_base_pose
    q[:2] = a + fraction * (m[:2] - a)
    q[arm_q] = plan.q_arm_goal
    return robot.ee_position(q)


def test_whole_body_goal_posture_is_checked_along_the_base_path(safe_line: Path) -> None:
    # a ball 0.2 m above where the end effector of the arm's goal posture passes halfway along the line: within
    # the margin (0.1 m) of the goal posture there (6 cm), beyond it from the folded transport posture (16 cm)
    ball = _goal_ee_at(safe_line, 0.5) + np.array([0.0, 0.0, 0.2])
    sets = [*SHORT, f"scene.obstacles=[{{shape = 'sphere', size = [0.05], xyz = {ball.tolist()}}}]"]
    assert _plan(safe_line, sets).info["base_path"]["planner"] == "straight line (free)"  # two-phase: folded
    r = _plan(safe_line, [*sets, "task.mode='whole_body'"])
    plan, scene, info, q0, arm_q = r.plan, r.scene, r.info, r.q0, r.arm_q
    assert info["base_path"]["planner"].startswith("OMPL")  # the goal posture would hit the ball on the line
    assert info["arm"]["motion"].startswith("whole body: the goal posture checked along the base path")
    ref = plan.phases[0].reference
    assert isinstance(ref, PathReference)
    # re-checked densely: every planned pose (C's path, the heading of the path's poses) with the goal posture
    c = ref.sample_many(np.linspace(0.0, ref.duration, 400)).pos
    q = q0.copy()
    q[arm_q] = plan.q_arm_goal
    dists = []
    for p0, p1 in itertools.pairwise(c):
        th = float(np.arctan2(*(p1 - p0)[::-1]))
        q[:3] = p0[0] - 0.3 * np.cos(th), p0[1] - 0.3 * np.sin(th), th
        dists.append(scene.min_distance(q, ("obstacle",)))
    assert min(dists) > 0.0


def test_whole_body_swing_is_checked_before_simulating(capsys: pytest.CaptureFixture[str], safe_line: Path) -> None:
    # a small ball 0.2 m above where the end effector's predicted swing is highest (the forearm swings over the
    # top, from folded back to reaching forward), at the base's reference pose of that time: the folded and the
    # goal posture, lower, do not meet it along the line
    r = _plan(safe_line, SHORT)
    robot, plan, q0, arm_q = r.robot, r.plan, r.q0, r.arm_q
    sw = pd_step_path(q0[arm_q], plan.q_arm_goal, KP, KD)
    ref, u = plan.phases[0].reference, np.array([np.cos(q0[2]), np.sin(q0[2])])
    q = q0.copy()
    ees = []
    for t, qa in zip(sw.t, sw.q, strict=True):
        q[:2], q[arm_q] = ref.sample(t).pos - 0.3 * u, qa
        ees.append(robot.ee_position(q))
    ball = ees[int(np.argmax([e[2] for e in ees]))] + [0.0, 0.0, 0.2]
    assert ball[2] > 2.0  # above the folded posture's top (1.7 m) and the goal's (1.75 m)
    sets = [
        *SHORT,
        "task.mode='whole_body'",
        f"scene.obstacles=[{{shape = 'sphere', size = [0.05], xyz = {ball.tolist()}}}]",
    ]
    with pytest.raises(PlanningError, match=r"the whole-body arm swing .* collides"):
        _plan(safe_line, sets)
    capsys.readouterr()
    args = ["run", str(safe_line)] + [a for s in sets for a in ("--set", s)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "whole-body arm swing" in err and "Traceback" not in err
    two_phase = _plan(safe_line, sets[:-2] + sets[-1:]).info  # the arm swings at M, not here
    assert two_phase["base_path"]["planner"] == "straight line (free)"


#: ur5_omni_obstacles.toml, faster (twice the speed limits) at 2 ms steps: the same planned path.
OMNI_FAST = ["task.v_max=1.0", "task.a_max=1.0", "task.j_max=2.0", "task.duration=12.0", "sim.dt=0.002"]


def test_omni_base_drives_its_se2_path_among_obstacles() -> None:
    from mmpc.app.experiment import run_spec

    res = run_spec(load_spec(str(SPECS / "ur5_omni_obstacles.toml"), OMNI_FAST))
    plan, m = res.summary["scene"]["plan"], res.summary["metrics"]
    assert plan["base_path"]["planner"] == "OMPL RRT-Connect, SE(2)"  # the crate blocks the line
    assert plan["base_path"]["heading"] == "interpolated along the path"
    assert plan["arm"]["motion"].startswith("set point: the closed loop's predicted swing checked")
    assert "seconds" not in json.dumps(plan)  # wall-clock times stay out of the JSON (bench/scene.py prints them)
    assert m["collisions"] == 0 and m["done"] and m["ee_final_error"] <= 0.005
    by = m["min_clearance_by_kind"]
    assert by["obstacle"] >= 0.05 and by["ground"] >= 0.05
    # the UR5's own hulls: 1.4 cm apart in every posture (arm_base_link-upper_arm_link, wrist_1-wrist_3)
    assert by["self"] >= 0.01
    # the heading followed the path's headings, which change along it (not held at alpha)
    rec = res.recording
    heading = res.extras["plan"].phases[0].reference.heading_reference()
    ph0 = rec.phase == 0
    th = heading.sample_many(rec.t[ph0]).pos[:, 0]
    assert np.ptp(th) > 0.1
    assert np.abs(np.unwrap(rec.q[ph0, 2]) - th).max() < 0.05


def test_turning_radius_is_refused_for_a_holonomic_base(capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    args = ["run", str(SPECS / "ur5_omni_obstacles.toml"), "--set", "scene.turning_radius=0.5"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "turning_radius" in err and "SE(2)" in err and err.count("\n") == 1


def test_straight_segment_is_tracked_when_the_swing_is_not_predictable(safe_line: Path) -> None:
    # without a PD's gains (another law) the checked straight joint segment is what the arm follows
    r = _plan(safe_line, SHORT, gains=None)
    assert r.info["arm"]["motion"] == "straight segment (free), tracked as a trajectory"
    ref = r.plan.phases[1].reference
    q_start, goal = r.q0[r.arm_q], r.plan.q_arm_goal
    pos = ref.sample_many(np.linspace(0.0, ref.duration, 50)).pos
    u = (pos - q_start) / (goal - q_start)  # on the segment: the same fraction in every joint
    np.testing.assert_allclose(u, u[:, :1] * np.ones((1, 6)), atol=1e-9)
    assert u[0, 0] == pytest.approx(0.0, abs=1e-12) and u[-1, 0] == pytest.approx(1.0, abs=1e-9)


def test_path_heading_against_finite_differences() -> None:
    from mmpc.scene.base_path import PathHeading

    s = np.linspace(0.0, 1.0, 30)
    pts = np.column_stack([3.0 * s, np.sin(3.0 * s)])
    headings = 0.4 + 2.0 * s**2 + np.pi  # crosses +pi: unwrapped
    for ref in (
        PathReference(pts, 5.0, headings=headings),
        PathReference(pts, limits=(1.0, 1.0, 2.0), headings=headings),
    ):
        h = ref.heading_reference()
        assert isinstance(h, PathHeading) and h.dim == 1
        ts = np.linspace(0.2, ref.duration - 0.2, 7)
        eps = 1e-5
        for t in ts:
            a, b, c = (h.sample(t + d) for d in (-eps, 0.0, eps))
            assert b.vel[0] == pytest.approx((c.pos[0] - a.pos[0]) / (2 * eps), rel=1e-5, abs=1e-8)
            assert b.acc[0] == pytest.approx((c.vel[0] - a.vel[0]) / (2 * eps), rel=1e-4, abs=1e-6)
        many = h.sample_many(ts)
        np.testing.assert_allclose(many.pos[:, 0], [h.sample(t).pos[0] for t in ts], atol=1e-12)
        assert h.sample(-1.0).pos[0] == pytest.approx(headings[0]) and h.sample(99.0).pos[0] == pytest.approx(
            headings[-1]
        )
    assert PathReference(pts, 5.0).heading_reference() is None
    with pytest.raises(ParameterError, match="turns in place"):
        PathReference(np.vstack([pts[:2], pts[1:2], pts[2:]]), 5.0, headings=np.r_[0.0, 0.1, 0.5, np.zeros(28)])
