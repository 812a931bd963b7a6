"""``[scene]``: the world of a run (ground, obstacles, self-collision) and whether the planners avoid it.

Every run computes its clearance (:mod:`mmpc.scene.clearance`); ``plan = true`` turns on the collision-aware
planners of a mobile-manipulator task (:mod:`mmpc.app.tasks.scene_plan`).
"""

# ruff: noqa: RUF009  (schema.key() returns a dataclasses.field carrying the spec key)
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mmpc.app.schema import NUM, VEC, Field, key, nonneg, positive
from mmpc.errors import SpecError
from mmpc.scene.clearance import DEFAULT_RATE
from mmpc.scene.geometry import SHAPES

__all__ = ["OBSTACLE_KEYS", "PLAN_KEYS", "SceneConfig", "check_obstacles", "check_scene_keys"]

#: The keys of one ``[[scene.obstacles]]`` table, and whether each is required.
OBSTACLE_KEYS = {"shape": True, "size": True, "xyz": True, "rpy": False, "name": False}


def _numbers(value: Any, n: int) -> str | None:
    if not isinstance(value, list) or len(value) != n:
        return f"must be an array of {n} numbers (got {value!r})"
    for x in value:
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
            return f"must be an array of {n} finite numbers (got {value!r})"
    return None


def check_obstacles(value: Any) -> str | None:
    """The cause when an obstacle table is malformed (unknown key, missing key, bad shape, size, xyz, rpy)."""
    for i, table in enumerate(value):
        at = f"obstacle {i}"
        for name in table:
            if name not in OBSTACLE_KEYS:
                return f"{at}: unknown key '{name}' (known: {', '.join(OBSTACLE_KEYS)})"
        for name, required in OBSTACLE_KEYS.items():
            if required and name not in table:
                return f"{at}: missing key '{name}'"
        shape = table["shape"]
        if shape not in SHAPES:
            return f"{at}: shape must be one of {', '.join(map(repr, SHAPES))} (got {shape!r})"
        cause = _numbers(table["size"], SHAPES[shape])
        if cause is None and any(x <= 0 for x in table["size"]):
            cause = f"must be > 0 (got {table['size']!r})"
        if cause:
            dims = {"box": "[lx, ly, lz]", "cylinder": "[radius, length]", "sphere": "[radius]"}[shape]
            return f"{at}: size of a {shape} {dims} {cause}"
        for name in ("xyz", "rpy"):
            if name in table:
                cause = _numbers(table[name], 3)
                if cause:
                    return f"{at}: {name} {cause}"
        if "name" in table and not isinstance(table["name"], str):
            return f"{at}: name must be a string (got {table['name']!r})"
    return None


_BOOL = (bool,)


@dataclass(frozen=True)
class SceneConfig:
    """``[scene]``: ground, obstacles, self-collision; the clearance rate; the collision-aware planners."""

    ground: bool | None = key(
        Field(_BOOL, "the ground plane z = 0 (default: true for a mobile robot, false for a fixed-base arm)")
    )
    obstacles: Any = key(
        Field(
            VEC,
            "fixed obstacles, `[[scene.obstacles]]` tables: `shape` (`box` size [lx, ly, lz], `cylinder` "
            "[radius, length] along z, `sphere` [radius]), `size` [m], `xyz` [m], optional `rpy` [rad], `name`",
            check=check_obstacles,
            tables=True,
        )
    )
    self_collision: bool = key(Field(_BOOL, "check the robot against itself (non-adjacent links)"), True)
    srdf: str | None = key(
        Field((str,), "SRDF whose `disable_collisions` pairs are not checked (relative to the spec)")
    )
    rate: float = key(
        Field(
            NUM,
            "rate [Hz] at which a run's clearance is computed (a contact shorter than 1/rate can be missed)",
            check=positive,
        ),
        DEFAULT_RATE,
    )
    plan: bool = key(
        Field(
            _BOOL,
            "mobile manipulator: collision-aware planning (base path around obstacles, collision-free standoff, "
            "arm motion planned in joint space when the direct one collides); the start must be collision-free",
        ),
        False,
    )
    margin: float = key(
        Field(NUM, "with plan: the clearance [m] the planned base path and arm motion keep", check=nonneg), 0.1
    )
    turning_radius: float = key(
        Field(NUM, "with plan: turning radius [m] of the planned (Dubins) base path", check=positive), 1.0
    )
    arm_v_max: float = key(
        Field(
            NUM,
            "with plan: joint speed limit [rad/s] of a planned arm motion (within the URDF's; the decoupled "
            "controllers ignore the arm's reaction on the base, so a slow motion keeps the base still)",
            check=positive,
        ),
        0.5,
    )
    seed: int = key(Field((int,), "with plan: the planners' random seed", check=nonneg), 0)
    planning_time: float = key(Field(NUM, "with plan: time budget [s] of each planner call", check=positive), 1.0)


#: The [scene] keys read only with ``plan = true``.
PLAN_KEYS = ("margin", "turning_radius", "arm_v_max", "seed", "planning_time")
#: The task kinds that plan in the scene.
PLANNING_TASKS = ("mobile_manipulator",)


def check_scene_keys(path: Path, scene: Mapping[str, Any], task_kind: str) -> None:
    """``plan = true`` only for a task that plans in the scene; the planners' keys only with ``plan = true``
    (given otherwise they would have no effect)."""
    if scene.get("plan") and task_kind not in PLANNING_TASKS:
        raise SpecError(
            f"{path}: [scene] plan applies to a {' or '.join(PLANNING_TASKS)} task, not to kind '{task_kind}' "
            "(every task's clearance is computed without it)"
        )
    if not scene.get("plan"):
        for name in PLAN_KEYS:
            if name in scene:
                raise SpecError(f"{path}: [scene] {name} applies with plan = true; it would have no effect")
