"""From a validated :class:`~mmpc.app.spec.Spec` to the objects every task kind shares: the robot, the plant's
robot (``[plant]`` mismatch), the settings, the run's metadata, and the outer law of a controller section.

Controllers come from the controller registry (:mod:`mmpc.app.registry`, kinds in :mod:`mmpc.app.controllers`).
"""

from __future__ import annotations

import platform
from typing import Any

import numpy as np
import pinocchio as pin

from mmpc import __version__
from mmpc.app.spec import Spec, vector
from mmpc.robot import Robot, load_robot
from mmpc.sim import SimSettings

__all__ = ["build_plant_robot", "build_robot", "build_settings", "metadata", "versions"]


def build_robot(spec: Spec, *, load_visuals: bool = False) -> Robot:
    """The robot of ``[robot]`` (a URDF path is relative to the spec file)."""
    r = spec.robot
    # an absolute path: recordings name the robot they were made with, to be rendered from anywhere
    source = str(spec.resolve(r.urdf).resolve()) if r.urdf is not None else str(r.name)
    return load_robot(source, r.root_joint, r.ee_frame, load_visuals=load_visuals, gravity=r.gravity)


def build_plant_robot(spec: Spec, robot: Robot) -> Robot:
    """The plant's robot: the controller's, or a perturbed copy when ``[plant]`` asks for mismatch."""
    p = spec.plant
    out = robot
    if p.inertia_scale is not None:
        scale = p.inertia_scale
        out = out.with_scaled_inertias(
            np.asarray(vector(spec, "plant", "inertia_scale", robot.model.njoints - 1, list(scale)))
            if isinstance(scale, tuple)
            else scale
        )
    if p.payload > 0:
        out = out.with_payload(p.payload)
    return out


def build_settings(spec: Spec, nu: int | None = None) -> SimSettings:
    """``[sim]`` as :class:`SimSettings`; with ``nu`` (number of actuators) a tau_limit vector is length-checked."""
    return spec.settings(nu)


def versions() -> dict[str, str]:
    return {
        "mmpc": __version__,
        "pinocchio": pin.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


def metadata(spec: Spec, robot: Robot) -> dict[str, Any]:
    """What a recording says about its run: the robot, the spec, the versions."""
    return {
        "robot": {
            "source": robot.source.source,
            "root_joint": robot.source.root_joint,
            "nq": robot.nq,
            "nv": robot.nv,
            "name": robot.name,
            "ee_frame": robot.source.ee_frame,
        },
        "spec": {"path": str(spec.path), "sections": spec.sections},
        "versions": versions(),
    }
