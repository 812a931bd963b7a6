"""Experiment specs: TOML → validated, typed sections.

A spec has the sections ``[robot]``, ``[task]``, ``[controller]``, ``[sim]``, and optionally ``[metrics]``,
``[plant]`` (model mismatch) and ``[base_controller]`` (the base's law in a mobile-manipulator task). The key
names are public interface (docs/specs.md is generated from :data:`SCHEMA`). Every problem is reported as
one :class:`~mmpc.errors.SpecError` line naming the file, the key and the cause. ``--set`` overrides are
TOML literals applied before validation, so an unknown key given with ``--set`` fails like one in the file.
"""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mmpc.app.controllers.keys import MODEL, MODEL_URDF, OFFSET
from mmpc.app.registry import CONTROLLERS, CUSTOM, TASKS, ControllerKind, controller_kind, load_builtin_kinds
from mmpc.app.resources import find_spec
from mmpc.app.scene_config import SceneConfig, check_scene_keys
from mmpc.app.schema import Field, check_value, fields_of, one_of, parse
from mmpc.app.schema import type_name as _type_name
from mmpc.app.sections import MetricsConfig, PlantConfig, RobotConfig, SimConfig
from mmpc.atomic import write_atomically
from mmpc.errors import SpecError
from mmpc.sim import SimSettings

__all__ = [
    "SCHEMA",
    "ControllerSection",
    "KeyInfo",
    "Spec",
    "load_spec",
    "parse_override",
    "schema_markdown",
    "section_keys",
    "validate",
    "vector",
]


@dataclass(frozen=True)
class ControllerSection:
    """``[controller]`` (or ``[base_controller]``): the kind's registration and typed config, and the keys the
    task reads whatever the kind (``offset`` of C, the mobile manipulator's ``model`` and ``model_urdf``)."""

    section: str
    kind: str
    registration: ControllerKind
    config: Any
    offset: tuple[float, ...] | None = None
    model: str = "decoupled"
    model_urdf: str | None = None


@dataclass(frozen=True)
class KeyInfo:
    """A key of a section: its field and the kinds that read it (None: every kind)."""

    field: Field
    kinds: tuple[str, ...] | None = None


#: ``[task] kind`` when the spec omits it
DEFAULT_TASK = "joint"
SECTIONS = ("robot", "task", "controller", "sim", "metrics", "plant", "base_controller", "scene")
REQUIRED_SECTIONS = ("robot", "task", "controller")
_FIXED = {
    "robot": RobotConfig,
    "sim": SimConfig,
    "metrics": MetricsConfig,
    "plant": PlantConfig,
    "scene": SceneConfig,
}


def _kinds_text(names: list[str], default: bool) -> str:
    quoted = [f"`{n}`" + (" (default)" if default and i == 0 else "") for i, n in enumerate(names)]
    return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " or " + quoted[-1]


def _union(entries: list[tuple[str, type]], section: str) -> dict[str, KeyInfo]:
    readers: dict[str, list[str]] = {}
    fields: dict[str, Field] = {}
    for name, cls in entries:
        for k, f in fields_of(cls).items():
            if k in fields and fields[k] != f:
                raise TypeError(f"[{section}] {k}: kinds {readers[k]} and {name!r} declare it differently")
            fields[k] = f
            readers.setdefault(k, []).append(name)
    every = [name for name, _ in entries]
    return {k: KeyInfo(fields[k], None if readers[k] == every else tuple(readers[k])) for k in fields}


def section_keys(section: str) -> dict[str, KeyInfo]:
    """The keys of a section, with the kinds that read them, from the registries."""
    load_builtin_kinds()
    if section in _FIXED:
        return {k: KeyInfo(f) for k, f in fields_of(_FIXED[section]).items()}
    if section == "task":
        # the default first, then by name: the docs do not depend on which module was imported first
        kinds = sorted(TASKS, key=lambda t: (t.name != DEFAULT_TASK, t.name))
        names = [t.name for t in kinds]
        kind = Field((str,), _kinds_text(names, True), check=one_of(*names))
        return {"kind": KeyInfo(kind), **_union([(t.name, t.config) for t in kinds], "task")}
    if section in ("controller", "base_controller"):
        names = [n for n in CONTROLLERS.names() if n != CUSTOM]
        kind = Field((str,), ", ".join(f"`{n}`" for n in names) + ", or `package.module:ClassName`", required=True)
        out = {"kind": KeyInfo(kind), **_union([(c.name, c.config) for c in CONTROLLERS], section)}
        # read by the task whatever the kind
        return {**out, "offset": KeyInfo(OFFSET), "model": KeyInfo(MODEL), "model_urdf": KeyInfo(MODEL_URDF)}
    raise KeyError(section)


class _Schema(Mapping[str, dict[str, Field]]):
    """``SCHEMA[section][key]``: the :class:`Field` of every key, computed from the registries when read."""

    def __getitem__(self, section: str) -> dict[str, Field]:
        if section not in SECTIONS:
            raise KeyError(section)
        return {k: info.field for k, info in section_keys(section).items()}

    def __iter__(self) -> Iterator[str]:
        return iter(SECTIONS)

    def __len__(self) -> int:
        return len(SECTIONS)


SCHEMA: Mapping[str, dict[str, Field]] = _Schema()


@dataclass(frozen=True)
class Spec:
    """A validated spec: the typed sections, the plain tables they came from, and the file.

    ``task`` is the task kind's config dataclass (``task_kind`` names it); ``controller`` and
    ``base_controller`` are :class:`ControllerSection`.
    """

    path: Path
    sections: dict[str, dict[str, Any]]
    robot: RobotConfig
    task_kind: str
    task: Any
    controller: ControllerSection
    sim: SimConfig
    metrics: MetricsConfig
    plant: PlantConfig
    base_controller: ControllerSection | None = None
    scene: SceneConfig = dataclasses.field(default_factory=SceneConfig)
    overridden: frozenset[tuple[str, str]] = frozenset()  # (section, key) given with --set

    def is_overridden(self, section: str, key: str) -> bool:
        """Whether ``--set section.key=...`` gave this key (rather than the file or a default)."""
        return (section, key) in self.overridden

    def section(self, name: str) -> dict[str, Any]:
        """The plain table of a section (as validated; prefer the typed attributes)."""
        return self.sections.get(name, {})

    def where(self, section: str, key: str | None = None) -> str:
        return f"{self.path}: [{section}]" + (f" {key}" if key else "")

    def error(self, section: str, key: str | None, cause: str) -> SpecError:
        return SpecError(f"{self.where(section, key)}: {cause}")

    def resolve(self, relative: str) -> Path:
        """A path in the spec, relative to the spec file's folder."""
        p = Path(relative)
        return p if p.is_absolute() else (self.path.parent / p)

    def settings(self, nu: int | None = None) -> SimSettings:
        """``[sim]`` and ``[task] duration``; with ``nu`` (actuators) a tau_limit vector is length-checked."""
        if isinstance(self.sim.tau_limit, tuple) and nu is not None:
            vector(self, "sim", "tau_limit", nu, self.sim.tau_limit)
        return self.sim.settings(self.task.duration, str(self.path))


def parse_override(text: str) -> tuple[str, str, Any]:
    """``section.key=value`` (value a TOML literal) → (section, key, value)."""
    if "=" not in text:
        raise SpecError(f"--set {text!r}: expected section.key=value")
    dotted, literal = text.split("=", 1)
    parts = dotted.strip().split(".")
    if len(parts) != 2 or not all(parts):
        raise SpecError(f"--set {text!r}: the key must be section.key (e.g. controller.omega0)")
    try:
        value = tomllib.loads(f"v = {literal.strip()}")["v"]
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f'--set {text!r}: the value is not a TOML literal ({exc}); quote strings: "rk4"') from None
    return parts[0], parts[1], value


def _controller_section(path: Path, section: str, table: dict[str, Any]) -> ControllerSection:
    where = f"{path}: [{section}]"
    kind = table["kind"]
    registration = controller_kind(kind, where)
    if registration.name == CUSTOM:
        config: Any = registration.config(target=kind, params=table.get("params"))
    else:
        config = parse(registration.config, table)
    check = getattr(config, "check", None)
    if callable(check):
        check(where)
    offset = table.get("offset")
    return ControllerSection(
        section,
        kind,
        registration,
        config,
        None if offset is None else tuple(offset),
        table.get("model", "decoupled"),
        table.get("model_urdf"),
    )


def _check_value(path: Path, section: str, key: str, field: Field, value: Any) -> Any:
    return check_value(f"{path}: [{section}] {key}", field, value)


def validate(path: Path, data: dict[str, Any]) -> Spec:
    """Check sections, keys, types and domains; return the typed :class:`Spec`."""
    for section in data:
        if section not in SCHEMA:
            raise SpecError(f"{path}: unknown section [{section}] (known: {', '.join(SCHEMA)})")
    for section in REQUIRED_SECTIONS:
        if section not in data:
            raise SpecError(f"{path}: missing section [{section}]")
    sections: dict[str, dict[str, Any]] = {}
    for section, table in data.items():
        if not isinstance(table, dict):
            raise SpecError(f"{path}: [{section}] must be a table, got {type(table).__name__}")
        fields = SCHEMA[section]
        out: dict[str, Any] = {}
        for name, value in table.items():
            if name not in fields:
                raise SpecError(f"{path}: [{section}] unknown key '{name}' (known: {', '.join(fields)})")
            out[name] = _check_value(path, section, name, fields[name], value)
        for name, field in fields.items():
            if field.required and name not in out:
                raise SpecError(f"{path}: [{section}] missing key '{name}' ({field.doc})")
        sections[section] = out
    task_kind = sections["task"].get("kind", DEFAULT_TASK)
    _check_kind_keys(path, "task", sections["task"], task_kind)
    robot = sections["robot"]
    _check_robot_keys(path, robot)
    check_scene_keys(path, sections.get("scene", {}), task_kind)
    controllers = {
        name: _controller_section(path, name, sections[name])
        for name in ("controller", "base_controller")
        if name in sections
    }
    task = TASKS.get(task_kind)
    assert task is not None  # [task] kind is checked against the registry
    return Spec(
        path=path,
        sections=sections,
        robot=parse(RobotConfig, robot),
        task_kind=task_kind,
        task=parse(task.config, sections["task"]),
        controller=controllers["controller"],
        sim=parse(SimConfig, sections.get("sim", {})),
        metrics=parse(MetricsConfig, sections.get("metrics", {})),
        plant=parse(PlantConfig, sections.get("plant", {})),
        base_controller=controllers.get("base_controller"),
        scene=parse(SceneConfig, sections.get("scene", {})),
    )


#: [robot] keys read only when composing (``arm``), and those a composition sets itself
_COMPOSE_ONLY = ("base", "mount_xyz", "mount_rpy", "base_params")
_NOT_WITH_ARM = ("root_joint",)


def _check_robot_keys(path: Path, robot: dict[str, Any]) -> None:
    """Exactly one source (``urdf``, ``name`` or ``arm``); the composition keys only with ``arm``."""
    given = [k for k in ("urdf", "name", "arm") if k in robot]
    if len(given) != 1:
        shown = f" (got {' and '.join(given)})" if given else ""
        raise SpecError(f"{path}: [robot] needs exactly one of 'urdf', 'name' or 'arm'{shown}")
    composing = "arm" in robot
    for name in _COMPOSE_ONLY if not composing else _NOT_WITH_ARM:
        if name in robot:
            why = "applies to a composed robot (with 'arm')" if not composing else "is set by the composition (planar)"
            raise SpecError(f"{path}: [robot] {name} {why}; it would have no effect")
    for name in ("mount_xyz", "mount_rpy"):
        if name in robot and len(robot[name]) != 3:
            raise SpecError(f"{path}: [robot] {name}: has {len(robot[name])} values, expected 3")
    if "wheel_joints" in robot and len(robot["wheel_joints"]) not in (2, 4):
        raise SpecError(
            f"{path}: [robot] wheel_joints: has {len(robot['wheel_joints'])} names, expected 2 [right, left] (a "
            "differential drive) or 4 [front left, front right, rear left, rear right] (an omni base)"
        )
    if robot.get("base") == "omni" and "wheel_joints" in robot and len(robot["wheel_joints"]) != 4:
        raise SpecError(f"{path}: [robot] wheel_joints: base 'omni' has 4 wheels, got {len(robot['wheel_joints'])}")


def _check_kind_keys(path: Path, section: str, table: dict[str, Any], kind: str) -> None:
    """A key that the section's kind does not read is an error, not silently ignored."""
    keys = section_keys(section)
    for name in table:
        kinds = keys[name].kinds
        if kinds is not None and kind not in kinds:
            readers = " and ".join(kinds)
            raise SpecError(f"{path}: [{section}] key '{name}' applies to {readers}, not to kind '{kind}'")


def load_spec(path: str | Path, overrides: list[str] | None = None) -> Spec:
    """Read and validate a spec file, with ``--set`` overrides applied first."""
    path = find_spec(path)  # a file, else a shipped spec by its name (mmpc specs lists them)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: not valid TOML ({exc})") from None
    except UnicodeDecodeError:
        raise SpecError(f"{path}: not a text file") from None
    overridden = set()
    for text in overrides or []:
        section, key, value = parse_override(text)
        if section not in SCHEMA:
            raise SpecError(f"--set {text!r}: unknown section [{section}] (known: {', '.join(SCHEMA)})")
        if key not in SCHEMA[section]:
            raise SpecError(f"--set {text!r}: [{section}] unknown key '{key}' (known: {', '.join(SCHEMA[section])})")
        data.setdefault(section, {})[key] = value
        overridden.add((section, key))
    spec = dataclasses.replace(validate(path, data), overridden=frozenset(overridden))
    for section in ("controller", "base_controller"):
        if not spec.is_overridden(section, "kind"):  # --set controller.kind=... compares laws on one spec
            _check_params(spec, section)
    return spec


def _check_params(spec: Spec, section: str) -> None:
    """A key of another controller kind (``params`` given to a kind that reads none, ``horizon_steps`` to
    ``fl-mpc``, ``gamma`` to ``fl-pd``, ...), written in the file with that kind, would have no effect."""
    c = getattr(spec, section)
    if c is None:
        return
    keys = section_keys(section)
    for name in spec.section(section):
        readers = keys[name].kinds
        if readers is None or c.registration.name in readers:
            continue
        only = " and ".join(f"'{r}'" for r in readers)
        if name == "params":
            raise spec.error(section, "params", f"read by {only} only; kind '{c.kind}' has no parameters table")
        raise spec.error(section, name, f"read by {only} only, not by kind '{c.kind}' (it would have no effect)")


def vector(spec: Spec, section: str, key: str, n: int, value: float | Sequence[float] | None) -> list[float]:
    """The value of a scalar-or-array key (a typed section's field) as a list of ``n`` floats; a missing value
    or a wrong length is a SpecError naming the key."""
    if value is None:
        raise spec.error(section, key, "missing")
    if isinstance(value, int | float):
        return [float(value)] * n
    if len(value) != n:
        raise spec.error(section, key, f"has {len(value)} values, expected {n}")
    return list(value)


def schema_markdown() -> str:
    """The key reference of docs/specs.md, generated from the registries (:func:`section_keys`)."""
    lines = []
    for section in SECTIONS:
        if section == "base_controller":
            lines.append(
                "### [base_controller]\n\nSame keys as `[controller]`: the base's law in a mobile-manipulator task.\n"
            )
            continue
        lines.append(f"### [{section}]\n")
        lines.append("| key | type | required | meaning |")
        lines.append("|---|---|---|---|")
        for name, info in section_keys(section).items():
            f = info.field
            only = "" if info.kinds is None or section == "task" else f" (kinds: {', '.join(info.kinds)})"
            lines.append(f"| `{name}` | {_type_name(f.types)} | {'yes' if f.required else ''} | {f.doc}{only} |")
        lines.append("")
    return "\n".join(lines)


SPECS_DOC_HEADER = """# Experiment specs

An experiment is one TOML file in `controllers/`: `[robot]`, `[task]`, `[controller]`, `[sim]`, optionally
`[metrics]`, `[plant]` (controller/plant mismatch), `[base_controller]` and `[scene]` (ground, obstacles,
collision-aware planning). The key names below are public
interface: scripts depend on them; names may be added, never changed. Any key can be overridden from the
command line with a TOML literal: `mmpc run SPEC --set controller.omega0=4 --set sim.integrator="rk4"`.
Paths are relative to the spec file. A bad key, type, length or value is one line naming the file and the
key, exit code 2.

Gains of `fl-mpc` come from exactly one of `omega0`+`zeta` (eq. 2.41–2.44 / 2.90–2.91), `h`+`rho`
(eq. 2.38 / 2.85), or `kp`+`kd` (identified back to (h, rho) by eq. 4.11). A scalar gain applies to every
controlled output; an array gives one per output.

This reference is generated from the registries of `mmpc.app.registry` (`python -m mmpc.app.spec` rewrites it;
a test checks it).
A [task] key whose description names a task kind (`joint task:`, `base task:`, `mobile manipulator:`) is read by
that kind only; given to another kind it is an error, not ignored. A [controller] key lists the controller kinds
that read it ("custom": `package.module:Class`); written with another kind it is an error too, except when
`--set controller.kind=...` changes the kind (the other kinds then ignore it, so that laws can be compared on one
spec).

"""


def write_specs_doc(argv: list[str] | None = None) -> Path:
    """``python -m mmpc.app.spec [OUT]``: write the reference (default ``docs/specs.md`` of the working folder,
    i.e. run from the repository; an installed package has no docs/ of its own)."""
    import sys

    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0] if args else "docs/specs.md")
    text = (SPECS_DOC_HEADER + schema_markdown()).encode()
    write_atomically(out, lambda fh: fh.write(text), "the spec reference")
    print(f"wrote {out}")
    return out


if __name__ == "__main__":
    write_specs_doc()
