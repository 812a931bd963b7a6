"""The application's extension points: one registry per kind of thing a spec names.

* :data:`CONTROLLERS`: ``[controller] kind`` (and ``[base_controller] kind``) — a :class:`ControllerKind`
  carries the kind's frozen config dataclass (its keys, types, docs, defaults, checks: :mod:`mmpc.app.schema`)
  and its builders: ``joint`` (a :class:`~mmpc.app.tasks.joint.JointTask` and the config → a
  :class:`BuiltController`), ``base`` (a :class:`~mmpc.app.tasks.base.BaseTask` and the config), ``law``
  (the config and the number of outputs → the outer double-integrator law, for the laws that have one);
* :data:`TASKS`: ``[task] kind`` — a :class:`TaskKind` carries its config dataclass and its runner;
* :data:`REFERENCES`: ``[task] reference`` — a :class:`ReferenceKind` carries one builder per task kind.

Validation (:mod:`mmpc.app.spec`), dispatch, docs/specs.md and the error messages all read these registries.
A new kind is one module and one line::

    CONTROLLERS.register(ControllerKind("my-law", MyConfig, "my law", joint=build_my_law))

The built-in kinds register when :func:`load_builtin_kinds` imports :mod:`mmpc.app.kinds`.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, Generic, Protocol, TypeVar

from mmpc.control.io_linearization import IOLinearization
from mmpc.control.laws import PDLaw
from mmpc.control.protocol import Controller
from mmpc.errors import SpecError

__all__ = [
    "CONTROLLERS",
    "CUSTOM",
    "REFERENCES",
    "TASKS",
    "BaseController",
    "BuiltController",
    "ControllerKind",
    "LawReport",
    "ReferenceKind",
    "Registry",
    "TaskKind",
    "controller_kind",
    "law_of",
    "load_builtin_kinds",
]


@dataclass(frozen=True)
class LawReport:
    """What ``mmpc run --json`` reports of a controller: one entry per controlled output."""

    kind: str
    kp: list[float] | None
    kd: list[float] | None
    h: list[float | None] | None
    rho: list[float | None] | None

    def as_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "kp": self.kp, "kd": self.kd, "h": self.h, "rho": self.rho}


class BaseController(Controller, Protocol):
    """A base task's controller: it tracks C through an I/O linearization (``io``: its offset, its base)."""

    @property
    def io(self) -> IOLinearization: ...


C = TypeVar("C")


@dataclass(frozen=True)
class BuiltController(Generic[C]):
    """A controller built from a spec, and the report of its gains."""

    controller: C
    report: LawReport


#: (JointTask, config) -> the controller (any object with ``reset`` and ``__call__``: a researcher's class need not
#: declare the :class:`~mmpc.control.Controller` protocol, so the builder's result stays ``Any``).
Builder = Callable[[Any, Any], BuiltController[Any]]
#: (BaseTask, config) -> the controller
BaseBuilder = Callable[[Any, Any], BuiltController[BaseController]]
#: (config, n outputs, where: "<file>: [section]") -> (the outer law, its report)
LawBuilder = Callable[[Any, int, str], tuple[PDLaw, LawReport]]


@dataclass(frozen=True)
class ControllerKind:
    """A ``[controller] kind``: its name, config dataclass, one-line doc and builders (None: not available)."""

    name: str
    config: type
    doc: str
    joint: Builder | None = None
    base: BaseBuilder | None = None
    law: LawBuilder | None = None


@dataclass(frozen=True)
class TaskKind:
    """A ``[task] kind``: its name, config dataclass, doc and runner ``(spec, progress) -> RunResult``."""

    name: str
    config: type
    doc: str
    run: Callable[[Any, bool], Any]


@dataclass(frozen=True)
class ReferenceKind:
    """A ``[task] reference``: its name, doc, and one builder per task kind that offers it."""

    name: str
    doc: str
    builders: Mapping[str, Callable[..., Any]] = field(default_factory=dict)


class _Named(Protocol):
    @property
    def name(self) -> str: ...


E = TypeVar("E", bound=_Named)


class Registry(Generic[E]):
    """Named entries in registration order."""

    def __init__(self, what: str) -> None:
        self.what = what
        self._entries: dict[str, E] = {}

    def register(self, entry: E, *, replace: bool = False) -> E:
        if entry.name in self._entries and not replace:
            raise ValueError(f"{self.what} {entry.name!r} is already registered")
        self._entries[entry.name] = entry
        return entry

    def unregister(self, name: str) -> None:
        self._entries.pop(name, None)

    def get(self, name: str) -> E | None:
        return self._entries.get(name)

    def names(self) -> tuple[str, ...]:
        return tuple(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[E]:
        return iter(list(self._entries.values()))


CONTROLLERS: Registry[ControllerKind] = Registry("controller kind")
TASKS: Registry[TaskKind] = Registry("task kind")
REFERENCES: Registry[ReferenceKind] = Registry("reference kind")
#: the registration of ``kind = "package.module:ClassName"`` (a researcher's own controller)
CUSTOM = "custom"


def controller_kind(name: str, where: str) -> ControllerKind:
    """The registered kind ``name``, else the custom kind for ``package.module:ClassName``."""
    load_builtin_kinds()
    found = CONTROLLERS.get(name)
    if found is not None and name != CUSTOM:
        return found
    custom = CONTROLLERS.get(CUSTOM)
    if custom is None or ":" not in name:
        raise SpecError(f"{where} kind: '{name}' is not a known kind nor 'package.module:ClassName'")
    return custom


def law_of(name: str, config: Any, n: int, where: str) -> tuple[PDLaw, LawReport]:
    """The outer double-integrator law of a controller kind for ``n`` outputs (``where``: ``"<file>: [section]"``)."""
    kind = controller_kind(name, where)
    if kind.law is None:
        raise SpecError(f"{where} kind: '{name}' has no double-integrator law")
    law, report = kind.law(config, n, where)
    return law, dataclasses.replace(report, kind=name)


_LOADED: list[bool] = []


def load_builtin_kinds() -> None:
    """Import the modules of the built-in kinds (each registers itself on import)."""
    if not _LOADED:
        _LOADED.append(True)
        importlib.import_module("mmpc.app.kinds")
