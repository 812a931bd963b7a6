"""The world a robot moves in: collision geometry, ground and obstacles (coal through Pinocchio), the clearance
of a run, and collision-free base paths (OMPL) and arm motions (OMPL RRT-Connect, retimed by TOPP-RA).

Nothing here imports the application (``mmpc.app``).
"""

from mmpc.scene.clearance import ClearanceReport, Contact, clearance_of
from mmpc.scene.collision import CONTACT_TOL, KINDS, Closest, CollisionScene, read_srdf
from mmpc.scene.geometry import (
    GROUND_NAME,
    SHAPES,
    Obstacle,
    RobotGeometry,
    as_obstacle,
    ground_object,
    has_collision_tags,
    obstacle_objects,
    robot_geometry,
)

__all__ = [
    "CONTACT_TOL",
    "GROUND_NAME",
    "KINDS",
    "SHAPES",
    "ClearanceReport",
    "Closest",
    "CollisionScene",
    "Contact",
    "Obstacle",
    "RobotGeometry",
    "as_obstacle",
    "clearance_of",
    "ground_object",
    "has_collision_tags",
    "obstacle_objects",
    "read_srdf",
    "robot_geometry",
]
