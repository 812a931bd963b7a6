"""The scene's obstacles in the MuJoCo plant: static collision geoms at the scene's pose and size (MuJoCo's distance
to each equals coal's, the scene's own oracle), that an arm physically meets on MuJoCo and passes through on
Pinocchio; ``[scene.obstacles]`` reach the engine through :func:`~mmpc.app.plant_engine.engine_options`."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

mujoco = pytest.importorskip("mujoco")

from mmpc import load_robot  # noqa: E402
from mmpc.app.plant_engine import engine_options  # noqa: E402
from mmpc.app.spec import load_spec  # noqa: E402
from mmpc.control import ComputedTorque, PDLaw  # noqa: E402
from mmpc.plan import JointSetpoint  # noqa: E402
from mmpc.scene import Obstacle  # noqa: E402
from mmpc.sim import ArmPlant, ContactSettings, MujocoArmPlant, SimSettings, balance_inertias, simulate  # noqa: E402
from mmpc.sim.mujoco_plant import mujoco_model, obstacle_geom_name, obstacle_geom_size  # noqa: E402

OBSTACLES = (
    Obstacle("box", (0.4, 0.2, 0.6), (1.0, -0.5, 0.3), (0.3, -0.2, 0.7), name="crate"),
    Obstacle("cylinder", (0.15, 0.8), (-1.0, 0.4, 0.5), (0.9, 0.1, -0.4)),
    Obstacle("sphere", (0.25,), (0.2, 1.2, 0.8)),
)


@pytest.fixture(scope="module")
def arm3():  # type: ignore[no-untyped-def]
    return load_robot(f"{pytest.ROOT}/urdf/arm_3dof.urdf", load_visuals=True)  # type: ignore[attr-defined]


@pytest.fixture(autouse=True, scope="module")
def _root(request: pytest.FixtureRequest) -> None:
    pytest.ROOT = str(request.config.rootpath)  # type: ignore[attr-defined]


def test_half_sizes_follow_mujoco_convention() -> None:
    assert obstacle_geom_size(OBSTACLES[0]) == ("box", [0.2, 0.1, 0.3])
    assert obstacle_geom_size(OBSTACLES[1]) == ("cylinder", [0.15, 0.4, 0.0])
    assert obstacle_geom_size(OBSTACLES[2]) == ("sphere", [0.25, 0.0, 0.0])


def test_obstacle_geoms_are_where_the_scene_puts_them(arm3) -> None:  # type: ignore[no-untyped-def]
    """A probe sphere moved around each obstacle: MuJoCo's mj_geomDistance equals coal's distance between the
    scene's own shapes (Obstacle.shape_object at Obstacle.placement), to 1e-6 m, at 40 random points."""
    spec = mujoco_model(balance_inertias(arm3)[0], ContactSettings(), ground=False, obstacles=OBSTACLES)
    probe_radius = 0.05
    probe = spec.worldbody.add_body(name="probe", mocap=True)
    probe.add_geom(name="probe", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[probe_radius, 0, 0], contype=0)
    m = spec.compile()
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    sphere = coal.Sphere(probe_radius)
    fromto = np.zeros(6)
    compared = 0
    for i, obstacle in enumerate(OBSTACLES):
        gid = m.geom(obstacle_geom_name(i, obstacle)).id
        assert m.geom_bodyid[gid] == 0  # static: on the world body
        assert m.geom_contype[gid] == 0 and m.geom_conaffinity[gid] == 1
        for _ in range(40 if obstacle.shape != "sphere" else 5):
            p = np.asarray(obstacle.xyz) + rng.uniform(-0.8, 0.8, 3)
            req, res = coal.DistanceRequest(), coal.DistanceResult()
            expected = coal.distance(
                obstacle.shape_object(), obstacle.placement(), sphere, pin.SE3(np.eye(3), p), req, res
            )
            if expected <= 0.01:
                continue  # MuJoCo's penetration depth is another quantity; compare separated shapes
            d.mocap_pos[0] = p
            mujoco.mj_kinematics(m, d)
            got = mujoco.mj_geomDistance(m, d, gid, m.geom("probe").id, 10.0, fromto)
            assert got == pytest.approx(expected, abs=1e-6), (obstacle.shape, p)
            compared += 1
    assert compared > 40


def test_an_arm_meets_a_box_on_mujoco_and_passes_through_it_on_pinocchio(arm3) -> None:  # type: ignore[no-untyped-def]
    """The thesis 3-DOF arm, stretched along x at z = 0, turns about z towards q1 = 1.2 rad; a box stands at 45°
    across the links' path. Pinocchio's plant reaches the goal through it; on MuJoCo the links stop against the box's
    face (q1 stays below the angle where the link meets it) with a contact force."""
    box = Obstacle("box", (0.3, 0.3, 0.4), (1.0, 1.0, 0.0), (0.0, 0.0, np.pi / 4))
    goal = np.array([1.2, 0.0, 0.0])
    q0 = np.zeros(3)
    settings = SimSettings(duration=1.5)
    runs = {}
    plants = {
        "pinocchio": ArmPlant(arm3),
        "mujoco": MujocoArmPlant(arm3, ground=False, obstacles=(box,)),
        "mujoco_free": MujocoArmPlant(arm3, ground=False),
    }
    for name, plant in plants.items():
        ctrl = ComputedTorque(arm3, PDLaw.create(25.0, 10.0, 3), JointSetpoint(goal))
        runs[name] = simulate(plant, ctrl, q0, np.zeros(3), settings).q
    assert abs(runs["pinocchio"][-1, 0] - goal[0]) < 0.05
    assert abs(runs["mujoco_free"][-1, 0] - goal[0]) < 0.05  # the engine alone does not stop it
    # closed form: the box's near face is normal to the 45° ray at 1.414 - 0.15 m; its vertical edge nearest the x
    # axis, at radius rho = hypot(1.264, 0.15) and angle 45° - atan(0.15 / 1.264), meets link 2's cylinder (radius
    # 0.03 m, about the ray at q1) when rho sin(angle - q1) = 0.03
    face = np.hypot(1.0, 1.0) - 0.15
    rho = np.hypot(face, 0.15)
    contact = np.pi / 4 - np.arctan2(0.15, face) - np.arcsin(0.03 / rho)
    stopped = runs["mujoco"][-1, 0]
    assert abs(stopped - contact) < 0.003  # MuJoCo's soft contact: a penetration below 4 mm at the edge
    assert plants["mujoco"].obstacle_contact_steps > 100 and plants["mujoco"].contact_steps == 0  # no ground here
    m, d = plants["mujoco"].mj_model, plants["mujoco"].mj_data
    f6 = np.zeros(6)
    normal = 0.0
    for i in range(d.ncon):
        mujoco.mj_contactForce(m, d, i, f6)
        normal += f6[0]
    assert normal > 1.0  # the arm's PD pushes it against the box at the end


def test_scene_obstacles_reach_the_engine_options(tmp_path) -> None:  # type: ignore[no-untyped-def]
    root = pytest.ROOT  # type: ignore[attr-defined]
    text = f'[robot]\nurdf = "{root}/urdf/arm_3dof.urdf"\n[task]\nq0 = [0.0, 0.0, 0.0]\nq_goal = [0.1, 0.1, 0.1]\n'
    text += 'duration = 0.1\n[controller]\nkind = "fl-mpc"\ncost = "velocity"\nomega0 = 5.0\nzeta = 0.8\n'
    text += '[plant]\nengine = "mujoco"\n[[scene.obstacles]]\nshape = "cylinder"\nsize = [0.1, 0.5]\n'
    text += "xyz = [1.0, 2.0, 0.25]\n"
    path = tmp_path / "s.toml"
    path.write_text(text)
    options = engine_options(load_spec(path))
    assert options.obstacles == (Obstacle("cylinder", (0.1, 0.5), (1.0, 2.0, 0.25), name="obstacle_0"),)
    assert obstacle_geom_name(0, options.obstacles[0]) == "obstacle_0"
    assert obstacle_geom_name(1, OBSTACLES[0]) == "obstacle_1_crate"


def test_a_base_driving_into_a_wall_stops_at_it() -> None:
    """The thesis base driven forward (0.5 N m on each wheel, 2 s): without the obstacle it rolls 1.35 m; with a wall
    0.45 m ahead of its chassis (coal's distance at the start) it stops against it: coal's distance between the
    scene's shapes at the MuJoCo end pose is 0 to the soft contact's millimetre."""
    from mmpc.base import DiffDriveModel
    from mmpc.scene import CollisionScene
    from mmpc.sim import MujocoBasePlant

    robot = load_robot(f"{pytest.ROOT}/urdf/ddmr.urdf", "planar", load_visuals=True)  # type: ignore[attr-defined]
    wall = Obstacle("box", (0.2, 2.0, 0.5), (1.0, 0.0, 0.25))
    scene = CollisionScene(robot, [wall], ground=False, self_collision=False)
    start = scene.min_distance(robot.neutral())
    assert start > 0.3
    ends = {}
    for obstacles in ((), (wall,)):
        plant = MujocoBasePlant(DiffDriveModel(robot), ContactSettings(), obstacles=obstacles)
        q, w = robot.neutral(), np.zeros(2)
        for _ in range(2000):
            q, w, _ = plant.native_step(q, w, np.full(2, 0.5), 1e-3, True)
        ends[len(obstacles)] = q
    assert ends[0][0] > start + 0.5  # free, it would have passed the wall's face
    assert abs(scene.min_distance(ends[1])) < 2e-3
    assert abs(ends[1][1]) < 1e-6 and abs(ends[1][2]) < 1e-6  # pushed straight
