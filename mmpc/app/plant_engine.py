"""``[plant] engine``: the plant a task runs on, built by the engine's registration (:mod:`mmpc.sim.engines`), and
what the engine adds to a run's summary (``plant``: the engine, the inertias changed for it, the wheel contact).

The task runners call :func:`arm_plant` / :func:`base_plant` where they built their Pinocchio plant, and
:func:`with_plant_report` on the result.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from mmpc.app.results import BaseMetrics, RunResult
from mmpc.app.scene_run import obstacles_of
from mmpc.app.spec import Spec
from mmpc.base import MobileBase
from mmpc.errors import MmpcError, SpecError
from mmpc.robot import Robot
from mmpc.sim import Plant
from mmpc.sim.engines import EngineOptions, plant_engine
from mmpc.sim.mujoco import ContactSettings

__all__ = ["arm_plant", "base_plant", "engine_options", "plant_report", "require_pinocchio", "with_plant_report"]


def require_pinocchio(spec: Spec, command: str) -> None:
    """A command that simulates on the Pinocchio plant only (batched tuning, the robustness study) refuses a spec
    asking for another engine, rather than ignoring ``[plant] engine``."""
    if spec.plant.engine != "pinocchio":
        raise spec.error(
            "plant",
            "engine",
            f"'{spec.plant.engine}' is read by mmpc run and mmpc compare-plants; mmpc {command} simulates on the "
            "Pinocchio plant (remove the key, or --set plant.engine='\"pinocchio\"')",
        )


def engine_options(spec: Spec) -> EngineOptions:
    """``[plant] friction``, ``contact``, ``ground`` and the obstacles of ``[scene]`` as :class:`EngineOptions`; the
    ``[plant]`` keys given to an engine that does not read them, a SpecError (they would have no effect)."""
    p = spec.plant
    engine = plant_engine(p.engine)
    given = [name for name in ("friction", "contact", "ground") if name in spec.section("plant")]
    if given and not engine.reads_contact:
        raise spec.error("plant", given[0], f"applies to engine = 'mujoco', not to engine = '{p.engine}'")
    table = dict(p.contact or {})
    try:
        contact = ContactSettings(friction=1.0 if p.friction is None else float(p.friction), **table)
    except (MmpcError, TypeError) as exc:
        raise SpecError(f"{spec.where('plant', 'contact')}: {exc}") from None
    return EngineOptions(contact, p.ground == "plane", tuple(obstacles_of(spec)))


def _built(spec: Spec, build: Any, *args: Any) -> Any:
    try:
        return build(*args)
    except MmpcError as exc:
        raise SpecError(f"{spec.where('plant', 'engine')}: {exc}") from None


def arm_plant(spec: Spec, robot: Robot) -> Plant:
    """The plant of a fixed-base robot on ``[plant] engine``."""
    return _built(spec, plant_engine(spec.plant.engine).arm, robot, engine_options(spec))


def base_plant(spec: Spec, base: MobileBase) -> Any:
    """The plant of a mobile base (with any arm) on ``[plant] engine``."""
    return _built(spec, plant_engine(spec.plant.engine).base, base, engine_options(spec))


def plant_report(spec: Spec, plant: Any) -> dict[str, Any]:
    """The ``plant`` entry of a summary: the engine, the inertias changed for it, the wheel-ground contact."""
    out: dict[str, Any] = {"engine": spec.plant.engine}
    changes = getattr(plant, "inertia_changes", None)
    if changes is not None:
        out["inertia_changes"] = [c.as_dict() for c in changes]
    contact = getattr(plant, "contact", None)
    if isinstance(contact, ContactSettings):
        out["contact_settings"] = dataclasses.asdict(contact)
        out["casters"] = list(getattr(plant, "casters", ()))
    model = getattr(plant, "mj_model", None)
    if model is not None:
        out["obstacle_geoms"] = sum(1 for g in range(model.ngeom) if model.geom(g).name.startswith("obstacle_"))
    steps = getattr(plant, "contact_steps", None)
    if steps is not None:
        out["ground_contact_steps"] = int(steps)
    hits = getattr(plant, "obstacle_contact_steps", None)
    if hits is not None:
        out["obstacle_contact_steps"] = int(hits)
    log = getattr(plant, "contact_log", None)
    if callable(log):
        out["wheel_contact"] = log().metrics().as_dict()
    return out


def with_plant_report(spec: Spec, result: RunResult, plant: Any) -> RunResult:
    """``result`` with the ``plant`` entry in its tail (only for an engine other than Pinocchio: the Pinocchio runs'
    summaries keep their keys) and, for a base on MuJoCo, ``max_lateral_slip`` measured on the MuJoCo state."""
    if spec.plant.engine == "pinocchio":
        return result
    report = plant_report(spec, plant)
    metrics = result.metrics
    contact = report.get("wheel_contact")
    if contact is not None and isinstance(metrics, BaseMetrics):
        metrics = dataclasses.replace(metrics, max_lateral_slip=contact["max_lateral_slip"])
    return dataclasses.replace(result, metrics=metrics, tail={**result.tail, "plant": report})
