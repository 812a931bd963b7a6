"""The robot in a world: collision geometry, ground and obstacles, a base path around them (OMPL), and the
clearance of a trajectory.

    python examples/10_scene.py
"""

from pathlib import Path

import numpy as np

from mmpc import load_robot
from mmpc.scene import CollisionScene, Obstacle, clearance_of
from mmpc.scene.base_path import plan_base_path, segment_is_free

ROOT = Path(__file__).resolve().parents[1]
robot = load_robot(ROOT / "urdf" / "mmr_6dof.urdf", "planar")  # no <collision> tags: its visuals are used
crate = Obstacle("box", (1.0, 3.0, 1.0), (4.0, 0.0, 0.5))
scene = CollisionScene(robot, [crate])  # + the ground, + self-collision (non-adjacent links)
print(scene.note)
print("checked pairs:", scene.counts())

q = robot.neutral()
q[3:9] = [0.0, 1.2, -2.6, 2.356, 0.393, 0.628]  # the arm folded above the base
print(f"clearance at the start: {scene.min_distance(q):.3f} m")


def free(x: float, y: float, th: float) -> bool:
    """The robot at (x, y, th), arm folded, 0.2 m from the obstacles."""
    qq = q.copy()
    qq[:3] = x, y, th
    return scene.clears(qq, {"obstacle": 0.2})


start, goal = np.array([0.0, 0.0, 0.0]), np.array([8.0, 0.0, 0.0])
print("straight line free:", segment_is_free(free, start[:2], goal[:2], 0.05))
path = plan_base_path(free, start, goal, (-4.0, 12.0, -5.0, 5.0), seed=0, time_limit=1.0)
print(f"planned base path: {path.length:.2f} m, {len(path.poses)} poses, {path.seconds:.2f} s")

# the clearance along the path (the robot driving it in 10 s)
t = np.linspace(0.0, 10.0, len(path.poses))
qs = np.tile(q, (len(t), 1))
qs[:, :3] = path.poses
report = clearance_of(scene, t, qs, rate=20.0)
by_kind = report.metrics()["min_clearance_by_kind"]
print(f"min clearance to the obstacle along the path: {by_kind['obstacle']:.3f} m, contacts: {len(report.contacts)}")
assert by_kind["obstacle"] >= 0.19 and not report.contacts
