"""Plant engines: which simulator integrates the robot, one registry entry per engine.

``"pinocchio"`` (the default) is mmpc's own plant: :class:`~mmpc.sim.ArmPlant` for a fixed-base robot, the base
model itself (:class:`~mmpc.base.DiffDriveModel`, the rolling constraints exact) for a mobile base.
``"mujoco"`` is the independent engine of :mod:`mmpc.sim.mujoco`: the same robot generated as a MuJoCo
model, the base standing on its wheels with friction. ``"pinocchio_balanced"`` is mmpc's plant with the inertias
MuJoCo runs (the thesis's idealized links made rigid bodies): the difference it has from ``"pinocchio"`` is the
model's change, the one ``"mujoco"`` has from it the engine's. A new engine is one :class:`PlantEngine` and one
:func:`register_plant_engine` call.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from mmpc.errors import ParameterError
from mmpc.robot import Robot
from mmpc.sim.mujoco import ContactSettings, MujocoArmPlant, MujocoBasePlant, balance_inertias
from mmpc.sim.plant import ArmPlant, Plant

if TYPE_CHECKING:
    from mmpc.base import DiffDriveModel, MobileBase
    from mmpc.scene import Obstacle

__all__ = ["PLANT_ENGINES", "EngineOptions", "PlantEngine", "plant_engine", "register_plant_engine"]


@dataclass(frozen=True)
class EngineOptions:
    """What an engine may read beyond the robot: the contact model, whether there is a ground plane (arms), and the
    scene's obstacles (MuJoCo makes them collision geoms; Pinocchio's plant has no contact: they are the
    controllers' and the clearance's there)."""

    contact: ContactSettings = field(default_factory=ContactSettings)
    ground: bool = True
    obstacles: tuple[Obstacle, ...] = ()


@dataclass(frozen=True)
class PlantEngine:
    """One engine: a name, a line of doc, and its plant builders (fixed-base robot; mobile base)."""

    name: str
    doc: str
    arm: Callable[[Robot, EngineOptions], Plant]
    base: Callable[[MobileBase, EngineOptions], Any]
    #: Reads the contact model (friction, contact settings); the others would be silently ignored there.
    reads_contact: bool = False


_ENGINES: dict[str, PlantEngine] = {}
#: Every plant engine, by name.
PLANT_ENGINES: Mapping[str, PlantEngine] = MappingProxyType(_ENGINES)


def register_plant_engine(engine: PlantEngine) -> None:
    """Add ``engine`` (its name must be new)."""
    if engine.name in _ENGINES:
        raise ParameterError(f"plant engine '{engine.name}' is already registered")
    _ENGINES[engine.name] = engine


def plant_engine(name: str) -> PlantEngine:
    """The engine called ``name``; ParameterError naming the known ones otherwise."""
    found = _ENGINES.get(name) if isinstance(name, str) else None
    if found is None:
        raise ParameterError(f"plant.engine = {name!r} is not one of {', '.join(map(repr, _ENGINES))}")
    return found


register_plant_engine(
    PlantEngine(
        "pinocchio",
        "mmpc's own plant: ABA (arms), the reduced dynamics with exact rolling constraints (bases)",
        arm=lambda robot, _options: ArmPlant(robot),
        base=lambda base, _options: base,
    )
)
register_plant_engine(
    PlantEngine(
        "mujoco",
        "MuJoCo, the same robot generated as an MjModel: the base on its wheels with friction and soft contact",
        arm=lambda robot, options: MujocoArmPlant(robot, options.contact, options.ground, options.obstacles),
        base=lambda base, options: MujocoBasePlant(
            _differential(base, "mujoco"), options.contact, obstacles=options.obstacles
        ),
        reads_contact=True,
    )
)


def _differential(base: Any, engine: str) -> DiffDriveModel:
    """``base`` if it is a differential drive (the only base these engines model: two driving wheels that roll on
    the ground), else a ParameterError naming the kind: an omni base's free rollers are not modelled."""
    from mmpc.base import DiffDriveModel

    if not isinstance(base, DiffDriveModel):
        kind = getattr(base, "kind", type(base).__name__)
        raise ParameterError(
            f"plant.engine = {engine!r} models a differential drive's two rolling wheels, not a {kind!r} base "
            "(its mecanum rollers are not modelled); use engine = 'pinocchio'"
        )
    return base


def _balanced_base(mobile: MobileBase, _options: EngineOptions) -> Any:
    from mmpc.base import DiffDriveModel

    base = _differential(mobile, "pinocchio_balanced")
    robot, _ = balance_inertias(base.robot, merged=(1, 2))
    names = base.robot.model.names
    joint_of_v = {base.robot.model.idx_vs[j]: j for j in range(1, base.robot.model.njoints)}
    right, left = (names[joint_of_v[v]] for v in base.drive_v_index)
    return DiffDriveModel(robot, base.geometry.wheel_radius, right_wheel=right, left_wheel=left)


register_plant_engine(
    PlantEngine(
        "pinocchio_balanced",
        "mmpc's own plant with the inertias the MuJoCo plant runs (balance_inertias): separates the model's change "
        "from the engine's",
        arm=lambda robot, _options: ArmPlant(balance_inertias(robot)[0]),
        base=_balanced_base,
    )
)
