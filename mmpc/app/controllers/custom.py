"""``kind = "package.module:ClassName"``: a researcher's own controller, ``ClassName(**task_arguments, **params)``
with ``[controller.params]``. What the constructor receives, per task kind:

* joint task: ``robot`` (the :class:`~mmpc.robot.Robot`), ``reference`` (the joint reference: ``sample(t)``);
* base task: ``robot``, ``base`` (the controller's :class:`~mmpc.base.MobileBase`, a
  :class:`~mmpc.base.DiffDriveModel`, or an :class:`~mmpc.base.OmniBase` on an omni base), ``reference`` (C's
  reference), ``offset`` (``[controller] offset``, C in the base frame [m], or None). The run starts with C at
  p_start: through the controller's ``io`` (an :class:`~mmpc.control.io_linearization.IOLinearization`) if it has
  one, else through ``offset`` (then required);
* mobile-manipulator task (the whole controller: ``[base_controller]`` is then not read): ``robot``, ``plant``
  (the coupled :class:`~mmpc.base.DiffDriveModel` of the whole robot, or its :class:`~mmpc.base.OmniBase`: its
  ``eta`` is the controller's ``w``; the torques are ``plant.nu`` values, wheels first: two, or four on an omni
  base), ``plan`` (:class:`~mmpc.plan.two_phase.Plan`: base reference, standoff, nominal arm goal), ``q0`` (the
  initial configuration), ``arm_joints`` (the names of the controlled non-wheel joints, eta[n_drive:]'s order).

The spec's folder is on the import path while the spec is built, so a module beside the spec imports
without ``PYTHONPATH``. The simulator records ``y``, ``y_ref``, ``a_cmd`` and ``phase`` when the controller
keeps them (:mod:`mmpc.control.protocol`); ``--plots`` draws what it provides and notes what it skips."""

# ruff: noqa: RUF009  (schema.key() returns a dataclasses.field carrying the spec key)
from __future__ import annotations

import importlib
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mmpc.app.controllers import keys as k
from mmpc.app.registry import CONTROLLERS, CUSTOM, BuiltController, ControllerKind, LawReport
from mmpc.app.schema import key
from mmpc.errors import MmpcError, SpecError

__all__ = ["CustomConfig", "build_custom", "build_custom_base", "import_controller", "spec_folder_on_path"]


@dataclass(frozen=True)
class CustomConfig:
    """The class to import (``[controller] kind``) and the keyword arguments of its constructor."""

    target: str = ""
    params: Any = key(k.PARAMS)


@contextmanager
def spec_folder_on_path(folder: Path | None) -> Iterator[None]:
    """``folder`` (a spec's) first on ``sys.path`` inside the block, removed after."""
    entry = None if folder is None else str(Path(folder).resolve())
    added = entry is not None and entry not in sys.path
    if added:
        sys.path.insert(0, str(entry))
    try:
        yield
    finally:
        if added and entry in sys.path:
            sys.path.remove(str(entry))


def import_controller(
    target: str, params: dict[str, Any], where: str, folder: Path | None = None, **kwargs: Any
) -> Any:
    """``ClassName(**kwargs, **params)`` of ``target = "package.module:ClassName"``; errors name ``where``;
    ``folder`` (the spec's) is on the import path while it is imported and constructed."""
    with spec_folder_on_path(folder):
        return _construct(target, params, where, **kwargs)


def _construct(target: str, params: dict[str, Any], where: str, **kwargs: Any) -> Any:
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
    """A joint task's custom controller: ``robot``, ``reference``."""
    params = dict(c.params or {})
    folder = task.spec.path.parent
    ctrl = import_controller(
        c.target, params, task.where("controller"), folder, robot=task.robot, reference=task.reference
    )
    return BuiltController(ctrl, LawReport(c.target, None, None, None, None))


def build_custom_base(task: Any, c: CustomConfig) -> BuiltController[Any]:
    """A base task's custom controller: ``robot``, ``base``, ``reference``, ``offset``."""
    params = dict(c.params or {})
    ctrl = import_controller(
        c.target,
        params,
        task.where("controller"),
        task.spec.path.parent,
        robot=task.robot,
        base=task.base,
        reference=task.reference,
        offset=task.offset,
    )
    return BuiltController(ctrl, LawReport(c.target, None, None, None, None))


CONTROLLERS.register(
    ControllerKind(CUSTOM, CustomConfig, "`package.module:ClassName`", joint=build_custom, base=build_custom_base)
)
