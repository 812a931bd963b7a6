"""``kind = "package.module:ClassName"``: a researcher's own controller, constructed as
``ClassName(robot=robot, reference=reference, **params)`` with ``[controller.params]`` (a joint task)."""

# ruff: noqa: RUF009  (schema.key() returns a dataclasses.field carrying the spec key)
from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

from mmpc.app.controllers import keys as k
from mmpc.app.registry import CONTROLLERS, CUSTOM, BuiltController, ControllerKind, LawReport
from mmpc.app.schema import key
from mmpc.errors import MmpcError, SpecError

__all__ = ["CustomConfig", "build_custom", "import_controller"]


@dataclass(frozen=True)
class CustomConfig:
    """The class to import (``[controller] kind``) and the keyword arguments of its constructor."""

    target: str = ""
    params: Any = key(k.PARAMS)


def import_controller(target: str, params: dict[str, Any], where: str, **kwargs: Any) -> Any:
    """``ClassName(**kwargs, **params)`` of ``target = "package.module:ClassName"``; errors name ``where``."""
    module_name, _, class_name = target.partition(":")
    if not module_name or not class_name:
        raise SpecError(f"{where} kind: '{target}' is not a known kind nor 'package.module:ClassName'")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise SpecError(f"{where} kind: cannot import '{module_name}': {exc}") from None
    cls = getattr(module, class_name, None)
    if cls is None:
        raise SpecError(f"{where} kind: module '{module_name}' has no '{class_name}'")
    try:
        ctrl = cls(**kwargs, **params)
    except TypeError as exc:
        raise SpecError(f"{where} params: {class_name}(...) rejected the parameters: {exc}") from None
    except MmpcError:
        raise
    except Exception as exc:  # a researcher's constructor may raise anything: one line, naming the class
        raise SpecError(f"{where} kind: {class_name}(...) failed: {type(exc).__name__}: {exc}") from None
    for method in ("reset", "__call__"):
        if not callable(getattr(ctrl, method, None)):
            raise SpecError(f"{where} kind: {target} has no {method}() (see mmpc.control.Controller)")
    return ctrl


def build_custom(task: Any, c: CustomConfig) -> BuiltController[Any]:
    params = dict(c.params or {})
    ctrl = import_controller(c.target, params, task.where("controller"), robot=task.robot, reference=task.reference)
    return BuiltController(ctrl, LawReport(c.target, None, None, None, None))


CONTROLLERS.register(ControllerKind(CUSTOM, CustomConfig, "`package.module:ClassName`", joint=build_custom))
