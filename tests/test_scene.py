"""The scene (issue 20): signed distances against closed forms, the checked pairs, a run's clearance, the base
path planner (re-checked densely, reproducible from its seed), the [scene] spec keys and their errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mmpc.app.cli import main
from mmpc.app.spec import load_spec
from mmpc.errors import ParameterError, SpecError
from mmpc.robot import load_robot
from mmpc.scene import CollisionScene, Obstacle, clearance_of
from mmpc.scene.base_path import PathReference, plan_base_path, segment_is_free, tracked_point_path

ROOT = Path(__file__).resolve().parents[1]
MMR = ROOT / "urdf" / "mmr_6dof.urdf"
SAFE = str(ROOT / "controllers" / "thesis_mmr_6dof_safe.toml")

#: A body on prismatic x, y, z joints carrying a sphere of radius 0.3 and a box 0.4 x 0.6 x 0.2 (two links
#: fixed together), declared with <collision> tags.
XYZ_URDF = """<robot name="probe">
  <link name="world_link"/>
  <link name="lx"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="ly"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="body">
    <inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><sphere radius="0.3"/></geometry></collision>
    <collision><origin xyz="5 0 0"/><geometry><box size="0.4 0.6 0.2"/></geometry></collision>
  </link>
  <joint name="jx" type="prismatic"><parent link="world_link"/><child link="lx"/><axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="1" velocity="1"/></joint>
  <joint name="jy" type="prismatic"><parent link="lx"/><child link="ly"/><axis xyz="0 1 0"/>
    <limit lower="-100" upper="100" effort="1" velocity="1"/></joint>
  <joint name="jz" type="prismatic"><parent link="ly"/><child link="body"/><axis xyz="0 0 1"/>
    <limit lower="-100" upper="100" effort="1" velocity="1"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def probe(tmp_path_factory: pytest.TempPathFactory):
    path = tmp_path_factory.mktemp("probe") / "probe.urdf"
    path.write_text(XYZ_URDF)
    return load_robot(path, load_visuals=False, ee_frame="body")


@pytest.fixture(scope="module")
def mmr():
    return load_robot(MMR, "planar")


def test_sphere_plane_distance_is_the_closed_form(probe) -> None:
    scene = CollisionScene(probe, ground=True, self_collision=False)
    assert scene.source == "collision" and scene.note is None
    for z in (2.0, 0.31, 0.1, -0.2):  # above, just above, penetrating, centre below the plane
        q = np.array([0.0, 0.0, z])
        d = scene.distances(q)
        sphere = [
            k
            for k, cp in enumerate(scene.geom_model.collisionPairs)
            if scene.geom_model.geometryObjects[cp.first].name.endswith("_0")
        ]
        # the box's lowest face is 0.1 below the body: its distance is z - 0.1
        assert d[sphere[0]] == pytest.approx(z - 0.3, abs=1e-9)
        assert scene.min_distance(q) == pytest.approx(min(z - 0.3, z - 0.1), abs=1e-9)


def test_box_box_distance_is_the_closed_form(probe) -> None:
    # the obstacle: a box 1 x 2 x 0.5 at (8, 3, 0), turned by 0; the robot's box 0.4 x 0.6 x 0.2 at (5 + x, y, z)
    ob = Obstacle("box", (1.0, 2.0, 0.5), (8.0, 3.0, 0.0))
    scene = CollisionScene(probe, [ob], ground=False, self_collision=False)
    for x, y in ((0.0, 0.0), (1.0, 3.0), (2.0, 1.5), (2.4, 3.0)):
        gx = abs(5.0 + x - 8.0) - (0.2 + 0.5)
        gy = abs(y - 3.0) - (0.3 + 1.0)
        if gx > 0 and gy > 0:
            expect = float(np.hypot(gx, gy))  # corner to corner
        elif gx <= 0 and gy <= 0:
            expect = max(gx, gy)  # penetration: the smaller overlap
        else:
            expect = max(gx, gy)
        got = scene.distances(np.array([x, y, 0.0]), ("obstacle",))
        box_pair = min(got)  # the sphere (at x, y) is farther than 2 m
        assert box_pair == pytest.approx(expect, abs=1e-6), (x, y)


def test_rotated_obstacle_and_cylinder_sphere(probe) -> None:
    # a cylinder of radius 0.5 along z at (0, 4, 0); the robot's sphere (r 0.3) at (0, y, 0): d = 4 - y - 0.8
    scene = CollisionScene(
        probe, [Obstacle("cylinder", (0.5, 3.0), (0.0, 4.0, 0.0))], ground=False, self_collision=False
    )
    for y in (0.0, 2.0, 3.0):
        assert scene.distances(np.array([0.0, y, 0.0]), ("obstacle",)).min() == pytest.approx(4 - y - 0.8, abs=1e-6)
    # a sphere obstacle r = 1 at (0, 0, 3): d = 3 - z - 1.3 for the robot's sphere at (0, 0, z)
    scene = CollisionScene(probe, [Obstacle("sphere", (1.0,), (0.0, 0.0, 3.0))], ground=False, self_collision=False)
    assert scene.distances(np.array([0.0, 0.0, 0.5]), ("obstacle",)).min() == pytest.approx(1.2, abs=1e-6)
    # a box turned by 90 degrees about z swaps its x and y sizes
    turned = Obstacle("box", (1.0, 3.0, 1.0), (0.0, 5.0, 0.0), (0.0, 0.0, np.pi / 2))
    scene = CollisionScene(probe, [turned], ground=False, self_collision=False)
    assert scene.distances(np.array([0.0, 0.0, 0.0]), ("obstacle",)).min() == pytest.approx(5 - 0.5 - 0.3, abs=1e-6)


def test_bad_obstacles_are_errors() -> None:
    with pytest.raises(ParameterError, match="shape 'cone'"):
        Obstacle("cone", (1.0,), (0.0, 0.0, 0.0))
    with pytest.raises(ParameterError, match="size"):
        Obstacle("box", (1.0, 2.0), (0.0, 0.0, 0.0))
    with pytest.raises(ParameterError, match="> 0"):
        Obstacle("sphere", (0.0,), (0.0, 0.0, 0.0))


def test_thesis_robot_pairs_fallback_and_rolling_contacts(mmr) -> None:
    scene = CollisionScene(mmr)
    assert scene.source == "visual" and "no <collision> tag" in str(scene.note)
    # the wheels and the chassis (its caster touches the floor) ride on the ground: not checked against it
    assert {n.rsplit("_", 1)[0] for n in scene.rolling} == {"chassis", "wheel_left", "wheel_right"}
    model, objs = mmr.model, scene.geom_model.geometryObjects
    for cp, kind in zip(scene.geom_model.collisionPairs, scene.pair_kind, strict=True):
        a, b = objs[cp.first], objs[cp.second]
        if kind == "self":  # never the same body nor adjacent bodies
            assert a.parentJoint != b.parentJoint
            assert model.parents[a.parentJoint] != b.parentJoint and model.parents[b.parentJoint] != a.parentJoint
    # the thesis's start posture puts the wrist under the floor
    q = mmr.neutral()
    q[3:9] = [0.0, -np.pi / 3, np.pi / 7, 3 * np.pi / 4, np.pi / 8, np.pi / 5]
    c = scene.closest(q)
    assert c is not None and c.kind == "ground" and c.distance < -0.5


def test_clearance_of_a_trajectory_finds_the_contact_interval(probe) -> None:
    scene = CollisionScene(probe, ground=True, self_collision=False)
    t = np.linspace(0.0, 10.0, 10001)
    z = 2.0 - 0.3 * t  # the sphere's bottom (z - 0.3) and the box's (z - 0.1) cross the floor
    q = np.column_stack([np.zeros_like(t), np.zeros_like(t), z])
    rep = clearance_of(scene, t, q, rate=100.0)
    assert rep.min_clearance == pytest.approx(-1.3, abs=1e-9)  # at t = 10: z = -1, the sphere: z - 0.3
    assert rep.t_minimum == pytest.approx(10.0)
    (contact,) = rep.contacts
    # the sphere's bottom (below the box's) reaches the floor at z = 0.3: t = 17/3, to 10 ms (the rate)
    assert contact.t_start == pytest.approx(17.0 / 3.0, abs=0.011)
    assert contact.t_end == pytest.approx(10.0)
    assert rep.metrics()["collisions"] == 1
    assert rep.warning() is not None and "collision" in rep.warning()  # type: ignore[operator]
    # computed at the rate: 1000 samples + the last, not 10001
    assert rep.t.size == 1001


def test_planned_base_path_is_collision_free_densely_and_reproducible(mmr) -> None:
    obstacles = [Obstacle("box", (1.0, 3.0, 1.0), (4.0, 0.0, 0.5)), Obstacle("cylinder", (0.4, 1.0), (7.0, 1.5, 0.5))]
    scene = CollisionScene(mmr, obstacles)
    q0 = mmr.neutral()
    q0[3:9] = [0.0, 1.2, -2.6, 2.356, 0.393, 0.628]
    margin = 0.2

    def free(x: float, y: float, th: float) -> bool:
        q = q0.copy()
        q[:3] = x, y, th
        return scene.min_distance(q, ("obstacle",)) >= margin

    start, goal = np.array([0.0, 0.0, 0.0]), np.array([9.0, 0.0, 0.0])
    assert not segment_is_free(free, start[:2], goal[:2], 0.05)  # the box blocks the straight line
    bounds = (-4.0, 13.0, -5.0, 5.0)
    a = plan_base_path(free, start, goal, bounds, seed=3, resolution=0.05, time_limit=1.0)
    b = plan_base_path(free, start, goal, bounds, seed=3, resolution=0.05, time_limit=1.0)
    np.testing.assert_array_equal(a.poses, b.poses)  # the seed makes it reproducible
    assert np.allclose(a.poses[0], start) and np.allclose(a.poses[-1], goal)
    # re-checked 10 times more densely than planned: never below the margin minus what 5 mm can lose
    dense = np.vstack([np.linspace(p, r, 11)[:-1] for p, r in zip(a.poses[:-1], a.poses[1:], strict=True)])
    worst = min(scene.min_distance(np.concatenate([p, q0[3:]]), ("obstacle",)) for p in dense)
    assert worst >= margin - 0.02
    # a Dubins path: the heading follows the direction of travel (forward only)
    d = np.diff(a.poses[:, :2], axis=0)
    fwd = d[:, 0] * np.cos(a.poses[:-1, 2]) + d[:, 1] * np.sin(a.poses[:-1, 2])
    assert np.all(fwd > -1e-9)


def test_path_reference_derivatives_are_consistent() -> None:
    s = np.linspace(0.0, np.pi, 200)
    pts = np.column_stack([np.cos(s) * 3.0, np.sin(s) * 3.0])
    for ref in (PathReference(pts, duration=5.0), PathReference(pts, limits=(1.0, 1.0, 2.0))):
        ts = np.linspace(0.05, ref.duration - 0.05, 50)
        h = 1e-5
        p0, p1, p2 = (ref.sample_many(ts + k * h) for k in (-1, 0, 1))
        np.testing.assert_allclose((p2.pos - p0.pos) / (2 * h), p1.vel, atol=1e-5)
        np.testing.assert_allclose((p2.vel - p0.vel) / (2 * h), p1.acc, atol=2e-3)
        assert np.allclose(ref.sample(ref.duration + 1).pos, pts[-1])
    # the tracked point of a pose
    poses = np.array([[1.0, 2.0, np.pi / 2]])
    np.testing.assert_allclose(tracked_point_path(poses, (0.3, 0.0)), [[1.0, 2.3]])


# --- the spec ------------------------------------------------------------------------------------------


def test_scene_keys_are_validated(tmp_path: Path) -> None:
    with pytest.raises(SpecError, match=r"\[scene\] unknown key 'floor'"):
        load_spec(SAFE, ["scene.floor=true"])
    with pytest.raises(SpecError, match="obstacle 0: unknown key 'colour'"):
        load_spec(SAFE, ['scene.obstacles=[{shape = "box", size = [1, 1, 1], xyz = [0, 0, 0], colour = 1}]'])
    with pytest.raises(SpecError, match=r"obstacle 0: size of a cylinder \[radius, length\]"):
        load_spec(SAFE, ['scene.obstacles=[{shape = "cylinder", size = [1], xyz = [0, 0, 0]}]'])
    with pytest.raises(SpecError, match="expected boolean"):
        load_spec(SAFE, ["scene.plan=1"])
    with pytest.raises(SpecError, match=r"\[scene\] margin applies with plan = true"):
        load_spec(SAFE, ["scene.plan=false", "scene.margin=0.2"])
    with pytest.raises(SpecError, match="plan applies to a mobile_manipulator task, not to kind 'joint'"):
        load_spec(str(ROOT / "controllers" / "ur5_mpc.toml"), ["scene.plan=true"])
    spec = load_spec(SAFE, ['scene.obstacles=[{shape = "sphere", size = [0.5], xyz = [5, 5, 0.5]}]'])
    assert spec.scene.plan is True and spec.scene.obstacles[0]["shape"] == "sphere"


def _cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    capsys.readouterr()
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_start_in_collision_and_enclosed_target_are_one_line_errors(capsys: pytest.CaptureFixture[str]) -> None:
    thesis_start = "task.q0_arm=[0.0, -1.0471975511965976, 0.4487989505128276, 2.356194490192345, 0.39, 0.63]"
    code, _, err = _cli(capsys, "run", SAFE, "--set", thesis_start)
    assert code == 2 and err.count("\n") == 1
    assert "start configuration is in collision" in err and "ground" in err
    # a ring of boxes around N: no standoff
    ring = ", ".join(
        f'{{shape = "box", size = [0.5, 0.5, 3.0], xyz = [{30 + 0.9 * np.cos(a):.3f}, '
        f"{50 + 0.9 * np.sin(a):.3f}, 1.5]}}"
        for a in np.linspace(0, 2 * np.pi, 16, endpoint=False)
    )
    code, _, err = _cli(capsys, "run", SAFE, "--set", f"scene.obstacles=[{ring}]")
    assert code == 2 and err.count("\n") == 1 and "no collision-free standoff" in err, err


def test_clears_agrees_with_the_distances(mmr) -> None:
    scene = CollisionScene(
        mmr, [Obstacle("box", (1.0, 1.0, 1.0), (1.5, 0.0, 0.5)), Obstacle("sphere", (0.3,), (0.5, 0.8, 1.2))]
    )
    rng = np.random.default_rng(0)
    for _ in range(300):
        q = mmr.random_configuration(rng)
        q[:2] = rng.uniform(-1.0, 3.0), rng.uniform(-1.0, 1.0)
        d = {k: scene.min_distance(q, (k,)) for k in ("obstacle", "ground", "self")}
        for m in (0.0, 0.1, 0.3):
            margins = {"obstacle": m, "ground": m, "self": 0.0}
            near = any(abs(d[k] - margins[k]) < 1e-4 for k in margins)  # within GJK's tolerance of the margin
            if not near:
                assert scene.clears(q, margins) == all(d[k] >= margins[k] for k in margins)


#: The thesis arm at the standoff point, its start (transport) posture and its goal at N = (30, 50, 1.75).
ARM_START = np.array([0.0, 1.2, -2.6, 2.356194490192345, 0.39269908169872414, 0.6283185307179586])
LAMP = Obstacle("sphere", (0.15,), (30.165, 50.278, 1.357))  # between the start and the goal of the arm


def _arm_problem(mmr):
    from mmpc.plan.two_phase import plan_two_phase

    plan = plan_two_phase([1.0, 1.0], [30.0, 50.0, 1.75], ARM_START, duration=60.0, tracked_point=(0.3, 0.0))
    q = mmr.neutral()
    q[:3] = plan.nominal_base_pose
    scene = CollisionScene(mmr, [LAMP])

    def full(qa: np.ndarray) -> np.ndarray:
        x = q.copy()
        x[3:9] = qa
        return x

    margins = {"obstacle": 0.05, "ground": 0.05, "self": 0.0}
    return scene, full, (lambda qa: scene.clears(full(qa), margins)), plan.q_arm_goal, q


def test_planned_arm_motion_is_collision_free_densely_and_reproducible(mmr) -> None:
    from mmpc.plan import retime_waypoints
    from mmpc.scene.arm_path import ChainReference, plan_arm_path
    from mmpc.scene.arm_path import segment_is_free as arm_free

    scene, full, free, goal, q = _arm_problem(mmr)
    assert free(ARM_START) and free(goal) and not arm_free(free, ARM_START, goal, 0.01)  # the lamp blocks it
    lo, hi = mmr.model.lowerPositionLimit[3:9], mmr.model.upperPositionLimit[3:9]
    a = plan_arm_path(free, ARM_START, goal, lo, hi, resolution=0.01, seed=1)
    b = plan_arm_path(free, ARM_START, goal, lo, hi, resolution=0.01, seed=1)
    assert not a.direct
    np.testing.assert_array_equal(a.waypoints, b.waypoints)
    np.testing.assert_allclose(a.waypoints[[0, -1]], [ARM_START, goal])
    # every kept segment re-checked 10 times more densely than planned
    for p, r in zip(a.waypoints[:-1], a.waypoints[1:], strict=True):
        n = int(np.ceil(np.abs(r - p).max() / 0.001)) + 1
        assert (
            min(scene.min_distance(full(p + s * (r - p)), ("obstacle",)) for s in np.linspace(0, 1, n)) >= 0.05 - 0.003
        )
    # retimed segment by segment (as the scene task does): the reference stays on the segments (rest at each
    # waypoint), within the torque limits
    arm = mmr.locked(["root_x", "root_y", "root_yaw", "wheel_left_joint", "wheel_right_joint"], q)
    wp = a.waypoints
    parts = [
        retime_waypoints(arm, wp[k : k + 2], tau_max=arm.effort_limit, v_max=1.0, margin=0.9, gridpoints=50)
        for k in range(len(wp) - 1)
    ]
    ref = ChainReference(parts)
    for p, r, part in zip(wp[:-1], wp[1:], parts, strict=True):  # each part on its segment, at rest at its ends
        smp = part.sample_many(np.linspace(0.0, part.duration, 50))
        u = (smp.pos - p) @ (r - p) / ((r - p) @ (r - p))
        np.testing.assert_allclose(smp.pos, p + u[:, None] * (r - p), atol=1e-9)
        np.testing.assert_allclose(smp.vel[[0, -1]], 0.0, atol=1e-9)
    ts = np.linspace(0.0, ref.duration, 400)
    smp = ref.sample_many(ts)
    assert np.all(np.abs(smp.vel) <= 0.9 * 1.0 + 1e-6)
    tau = np.array([arm.inverse_dynamics(p, v, acc) for p, v, acc in zip(smp.pos, smp.vel, smp.acc, strict=True)])
    assert np.all(np.abs(tau) <= 0.9 * 100.0 * 1.02)  # TOPP-RA's interpolation scheme: to ~1 % between grid points
    assert min(scene.min_distance(full(p), ("obstacle",)) for p in smp.pos) >= 0.05 - 0.003
    np.testing.assert_allclose(ref.sample(ref.duration + 1.0).pos, goal)


def test_path_reference_scalar_sample_equals_the_vectorized_one() -> None:
    s = np.linspace(0.0, 2.0, 50)
    pts = np.column_stack([s, np.sin(s)])
    for ref in (PathReference(pts, duration=3.0), PathReference(pts, limits=(1.0, 2.0, 5.0))):
        ts = np.linspace(0.0, ref.duration, 37)
        many = ref.sample_many(ts)
        for k, t in enumerate(ts):
            one = ref.sample(float(t))
            np.testing.assert_allclose(one.pos, many.pos[k], atol=1e-12)
            np.testing.assert_allclose(one.vel, many.vel[k], atol=1e-9)
            np.testing.assert_allclose(one.acc, many.acc[k], atol=1e-9)


@pytest.mark.parametrize("space", ["reeds_shepp", "se2"])
def test_other_spaces_plan_valid_paths(mmr, space: str) -> None:
    scene = CollisionScene(mmr, [Obstacle("box", (1.0, 3.0, 1.0), (4.0, 0.0, 0.5))])
    q0 = mmr.neutral()
    q0[3:9] = [0.0, 1.2, -2.6, 2.356, 0.393, 0.628]

    def free(x: float, y: float, th: float) -> bool:
        q = q0.copy()
        q[:3] = x, y, th
        return scene.clears(q, {"obstacle": 0.2})

    p = plan_base_path(free, [0.0, 0.0, 0.0], [8.0, 0.0, np.pi / 2], (-4.0, 12.0, -5.0, 5.0), space=space, seed=2)  # type: ignore[arg-type]
    assert p.space == space and all(free(*pose) for pose in p.poses)
    np.testing.assert_allclose(p.poses[-1], [8.0, 0.0, np.pi / 2], atol=1e-9)


def test_srdf_disables_pairs(mmr, tmp_path: Path) -> None:
    srdf = tmp_path / "mmr.srdf"
    srdf.write_text('<robot name="mmr_6dof"><disable_collisions link1="wrist4" link2="wrist6" reason="Never"/></robot>')
    plain, pruned = CollisionScene(mmr), CollisionScene(mmr, srdf=srdf)
    assert pruned.srdf_removed == 1 and pruned.counts()["self"] == plain.counts()["self"] - 1
    q = mmr.neutral()
    q[3:9] = [0.0, 1.2, -2.6, 2.356, 0.393, 0.628]
    c = pruned.closest(q)
    assert c is not None and set(c.links) != {"wrist4", "wrist6"}  # the 6 cm wrist pair is gone
    with pytest.raises(Exception, match="no such file"):
        CollisionScene(mmr, srdf=tmp_path / "missing.srdf")


def test_walled_in_start_is_a_one_line_error(capsys: pytest.CaptureFixture[str]) -> None:
    # a ring of boxes 3 m around A = (1, 1): no base path to M; said before simulating, within planning_time
    ring = ", ".join(
        f'{{shape = "box", size = [1.2, 1.2, 1.0], xyz = [{1 + 3 * np.cos(a):.3f}, {1 + 3 * np.sin(a):.3f}, 0.5]}}'
        for a in np.linspace(0, 2 * np.pi, 20, endpoint=False)
    )
    code, _, err = _cli(capsys, "run", SAFE, "--set", f"scene.obstacles=[{ring}]", "--set", "scene.planning_time=0.3")
    assert code == 2 and err.count("\n") == 1 and "no collision-free base path" in err, err


def test_composed_robot_carries_the_arm_collision_geometry() -> None:
    import pinocchio as pin

    from mmpc.compose import compose_mobile_manipulator
    from mmpc.scene import robot_geometry

    composed = compose_mobile_manipulator("ur5", "diff_drive", [0.1, 0.0, 0.35], [0.0, 0.0, 0.3])
    geom = robot_geometry(composed)
    assert geom.source == "mixed" and "diff_drive" in str(geom.note)  # the built-in base: visuals
    arm = load_robot("ur5", load_visuals=False)
    arm_geom = robot_geometry(arm)
    assert arm_geom.source == "collision"
    # the same configuration: base at (1, 2, 0.5), the arm's joints at q_arm
    rng = np.random.default_rng(0)
    q_arm = rng.uniform(-2.0, 2.0, arm.nq)
    q = composed.neutral()
    q[:3] = 1.0, 2.0, 0.5
    for k, name in enumerate(arm.joint_names):
        q[composed.model.idx_qs[composed.model.getJointId(name)]] = q_arm[k]
    gd = pin.GeometryData(geom.model)
    pin.updateGeometryPlacements(composed.model, composed.data, geom.model, gd, q)
    arm_gd = pin.GeometryData(arm_geom.model)
    arm_data = arm.model.createData()
    pin.updateGeometryPlacements(arm.model, arm_data, arm_geom.model, arm_gd, q_arm)
    # the arm's root in the world: the base frame at (1, 2, 0.5) times the mount
    base = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, 0.5), np.array([1.0, 2.0, 0.0]))
    mount = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, 0.3), np.array([0.1, 0.0, 0.35]))
    names = [o.name for o in geom.model.geometryObjects]
    for i, obj in enumerate(arm_geom.model.geometryObjects):
        j = names.index(obj.name) if obj.name in names else names.index("arm_" + obj.name)
        expect = base * mount * arm_gd.oMg[i]
        np.testing.assert_allclose(gd.oMg[j].homogeneous, expect.homogeneous, atol=1e-9)


def test_a_bad_srdf_is_refused_before_the_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The clearance reads [scene] srdf after the simulation: a missing or broken file must stop the run first."""
    from mmpc.app.experiment import run_spec
    from mmpc.app.registry import TASKS, load_builtin_kinds
    from mmpc.app.spec import load_spec
    from mmpc.errors import SpecError

    (tmp_path / "broken.srdf").write_text("<robot><disable")
    load_builtin_kinds()
    kind = TASKS.get("joint")
    assert kind is not None

    def fail(*args: object) -> None:
        raise AssertionError("simulated before the SRDF was checked")

    import dataclasses

    monkeypatch.setattr("mmpc.app.experiment.TASKS", {"joint": dataclasses.replace(kind, run=fail)})
    spec = ROOT / "controllers" / "thesis_2dof_mpc.toml"
    for name, cause in (("broken.srdf", "not valid XML"), ("missing.srdf", "no such file")):
        with pytest.raises(SpecError, match=cause):
            run_spec(load_spec(spec, [f"scene.srdf='{tmp_path / name}'"]))
