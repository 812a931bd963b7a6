"""Compose a mobile manipulator from an arm and a base, without writing a URDF.

Two concepts, one module each: :mod:`mmpc.compose.base_urdf` (the built-in base kinds, their parameters and
URDF, any base as a robot with the planar root) and :mod:`mmpc.compose.arm_on_base` (the arm mounted on the
base, the recipe that rebuilds it, the arm's reach). Every name is importable from ``mmpc.compose``.
"""

from mmpc.compose.arm_on_base import (
    ARM_PREFIX,
    DEFAULT_MOUNT_XYZ,
    Composition,
    arm_reach,
    compose_mobile_manipulator,
    reload_composition,
)
from mmpc.compose.base_urdf import (
    BASE_URDF_KINDS,
    DiffDriveBaseParams,
    OmniBaseParams,
    base_robot,
    diff_drive_base_urdf,
    omni_base_urdf,
)

__all__ = [
    "ARM_PREFIX",
    "BASE_URDF_KINDS",
    "DEFAULT_MOUNT_XYZ",
    "Composition",
    "DiffDriveBaseParams",
    "OmniBaseParams",
    "arm_reach",
    "base_robot",
    "compose_mobile_manipulator",
    "diff_drive_base_urdf",
    "omni_base_urdf",
    "reload_composition",
]
