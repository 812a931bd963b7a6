"""The registry of base kinds: a name, the class implementing :class:`mmpc.base.MobileBase`, and a factory.

A new base kind is one module with its class and one line ``register_base_kind("name", Class)``; its
constructor takes the robot then keyword parameters, which :func:`make_base` passes through unchanged.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from mmpc.base.diff_drive import DiffDriveModel
from mmpc.base.omni import OmniBase
from mmpc.base.protocol import MobileBase
from mmpc.errors import ParameterError
from mmpc.robot import Robot

__all__ = ["BASE_KINDS", "make_base", "register_base_kind"]

#: Base kind name -> the class (a callable ``cls(robot, **params)`` returning a :class:`MobileBase`).
BASE_KINDS: dict[str, Callable[..., MobileBase]] = {"diff_drive": DiffDriveModel, "omni": OmniBase}


def register_base_kind(name: str, cls: Callable[..., MobileBase]) -> None:
    """Register the base kind ``name`` (a new name, a non-empty identifier-like string) built by ``cls``.

    Raises:
        ParameterError: the name is empty or already registered.
    """
    if not isinstance(name, str) or not name:
        raise ParameterError(f"base kind name {name!r} must be a non-empty string")
    if name in BASE_KINDS:
        known = getattr(BASE_KINDS[name], "__qualname__", BASE_KINDS[name])
        raise ParameterError(f"base kind {name!r} is already registered ({known})")
    BASE_KINDS[name] = cls


def make_base(kind: str, robot: Robot, **params: Any) -> MobileBase:
    """The base of kind ``kind`` for ``robot``: ``BASE_KINDS[kind](robot, **params)``.

    Args:
        kind: a key of :data:`BASE_KINDS` (``"diff_drive"``, ``"omni"``).
        robot: the robot, loaded with ``root_joint="planar"``.
        **params: the kind's constructor parameters (``wheel_radius``, ``right_wheel``, ``left_wheel`` for
            ``"diff_drive"``; ``wheel_radius``, ``wheel_joints``, ``roller_angle`` for ``"omni"``).

    Raises:
        ParameterError: an unknown kind (the message names the known ones), or the kind's own errors.
    """
    cls = BASE_KINDS.get(kind)
    if cls is None:
        raise ParameterError(f"unknown base kind {kind!r}: known kinds are {', '.join(sorted(BASE_KINDS))}")
    return cls(robot, **params)
