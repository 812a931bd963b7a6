"""Spec-level entry points of the constrained MPC (``[controller] kind = "fl-cmpc"``): the kind itself lives in
:mod:`mmpc.app.controllers.cmpc`; these take a spec and the objects a script already has."""

from __future__ import annotations

from typing import Any

from mmpc.app.controllers.cmpc import ArmParams, BaseParams, build_arm, build_base
from mmpc.app.registry import LawReport
from mmpc.app.schema import fields_of
from mmpc.app.spec import Spec

__all__ = ["BASE_PARAMS", "PARAMS", "build_base_constrained", "build_constrained"]

#: names of ``[controller.params]`` of fl-cmpc (arm, base)
PARAMS = tuple(fields_of(ArmParams))
BASE_PARAMS = tuple(fields_of(BaseParams))


def build_constrained(spec: Spec, robot: Any, reference: Any) -> tuple[Any, LawReport]:
    """fl-cmpc of a joint-task spec on ``robot`` tracking ``reference``."""
    from mmpc.app.tasks.joint import joint_task, with_reference

    built = build_arm(with_reference(joint_task(spec, robot), reference), spec.controller.config)
    return built.controller, built.report


def build_base_constrained(spec: Spec, base: Any, reference: Any) -> tuple[Any, LawReport]:
    """fl-cmpc of a base-task spec on the DiffDriveModel ``base`` tracking ``reference``."""
    from mmpc.app.tasks.base import BaseTask

    built = build_base(BaseTask.for_controller(spec, base, reference), spec.controller.config)
    return built.controller, built.report
