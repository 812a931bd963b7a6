"""From a validated :class:`~mmpc.app.spec.Spec` to the objects every task kind shares: the robot, the plant's
robot (``[plant]`` mismatch), the settings (``[sim] tau_limit = "urdf"``: the URDF's effort limits), the URDF
effort limits a run exceeded, the run's metadata.

Controllers come from the controller registry (:mod:`mmpc.app.registry`, kinds in :mod:`mmpc.app.controllers`).
"""

from __future__ import annotations

import platform
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from mmpc import __version__
from mmpc.app.spec import Spec, vector
from mmpc.compose import BASE_URDF_KINDS, compose_mobile_manipulator
from mmpc.errors import MmpcError, SpecError
from mmpc.robot import Robot, load_robot
from mmpc.sim import SimSettings

__all__ = [
    "EffortExcess",
    "VelocityExcess",
    "actuator_effort_limits",
    "build_plant_robot",
    "build_robot",
    "build_settings",
    "effort_excess",
    "metadata",
    "velocity_excess",
    "versions",
    "wheel_joint_names",
]


def build_robot(spec: Spec, *, load_visuals: bool = False) -> Robot:
    """The robot of ``[robot]`` (a URDF path is relative to the spec file; ``arm``: a composed robot)."""
    r = spec.robot
    if r.arm is not None:
        return _locked(spec, _composed_robot(spec, load_visuals))
    # an absolute path: recordings name the robot they were made with, to be rendered from anywhere
    source = str(spec.resolve(r.urdf).resolve()) if r.urdf is not None else str(r.name)
    dirs = [str(spec.resolve(d).resolve()) for d in r.package_dirs or ()]
    robot = load_robot(
        source, r.root_joint, r.ee_frame, load_visuals=load_visuals, gravity=r.gravity, package_dirs=dirs
    )
    return _locked(spec, robot)


def _locked(spec: Spec, robot: Robot) -> Robot:
    """``robot`` with ``[robot] lock_joints`` (names or fnmatch patterns) locked at the neutral configuration."""
    patterns = spec.robot.lock_joints
    if not patterns:
        return robot
    import fnmatch

    names = [n for n in robot.model.names[1:] if n not in ("root_x", "root_y", "root_yaw")]
    chosen: list[str] = []
    for p in patterns:
        hit = [n for n in names if fnmatch.fnmatchcase(n, str(p))]
        if not hit:
            raise spec.error("robot", "lock_joints", f"'{p}' matches no joint of {robot.name}")
        chosen.extend(n for n in hit if n not in chosen)
    return robot.locked(chosen, robot.neutral())


def _spec_source(spec: Spec, text: str) -> str:
    """A name, or a path relative to the spec made absolute (a URDF, or a file that exists beside the spec)."""
    p = spec.resolve(text)
    return str(p.resolve()) if text.lower().endswith((".urdf", ".xml")) or p.exists() else text


def _composed_robot(spec: Spec, load_visuals: bool) -> Robot:
    r = spec.robot
    assert r.arm is not None
    base = r.base or "diff_drive"
    if base not in BASE_URDF_KINDS:
        base = _spec_source(spec, base)
    if r.base_params and base not in BASE_URDF_KINDS:
        raise spec.error(
            "robot", "base_params", f"applies to a base kind ({', '.join(BASE_URDF_KINDS)}), not to a URDF"
        )
    dirs = [str(spec.resolve(d).resolve()) for d in r.package_dirs or ()]
    try:
        return compose_mobile_manipulator(
            _spec_source(spec, r.arm),
            base,
            None if r.mount_xyz is None else list(r.mount_xyz),  # None: the base kind's chassis top
            list(r.mount_rpy or (0.0, 0.0, 0.0)),
            base_params=dict(r.base_params or {}),
            ee_frame=r.ee_frame,
            load_visuals=load_visuals,
            gravity=r.gravity,
            package_dirs=dirs,
        )
    except MmpcError as exc:
        raise SpecError(f"{spec.where('robot')}: {exc}") from None


def wheel_joint_names(spec: Spec) -> dict[str, str]:
    """``[robot] wheel_joints`` as the ``right_wheel``/``left_wheel`` arguments of a differential drive."""
    names = spec.robot.wheel_joints
    return {} if not names else {"right_wheel": str(names[0]), "left_wheel": str(names[1])}


def build_plant_robot(spec: Spec, robot: Robot) -> Robot:
    """The plant's robot: the controller's, or a perturbed copy when ``[plant]`` asks for mismatch."""
    p = spec.plant
    out = robot
    if p.inertia_scale is not None:
        scale = p.inertia_scale
        out = out.with_scaled_inertias(
            np.asarray(vector(spec, "plant", "inertia_scale", robot.model.njoints - 1, list(scale)))
            if isinstance(scale, tuple)
            else scale
        )
    if p.payload > 0:
        out = out.with_payload(p.payload)
    return out


def actuator_effort_limits(robot: Robot, actuated_v: Sequence[int]) -> list[float]:
    """The URDF effort limit [N m or N] of each actuator (its velocity index in ``actuated_v``); inf where the
    URDF gives none (no ``<limit>``, or effort 0)."""
    lim = robot.effort_limit[list(actuated_v)]
    return [float(x) if np.isfinite(x) and x > 0 else float("inf") for x in lim]


def build_settings(
    spec: Spec, nu: int | None = None, robot: Robot | None = None, actuated_v: Any = None
) -> SimSettings:
    """``[sim]`` as :class:`SimSettings`; with ``nu`` (number of actuators) a tau_limit vector is length-checked;
    with ``robot`` (and its actuators' velocity indices, default all), ``tau_limit = "urdf"`` is its effort limits.
    """
    if spec.sim.tau_limit != "urdf":
        return spec.settings(nu)
    if robot is None:
        raise spec.error("sim", "tau_limit", "'urdf' is not available for this command (give numbers)")
    index = list(range(robot.nv)) if actuated_v is None else list(actuated_v)
    limits = actuator_effort_limits(robot, index)
    missing = [_v_name(robot, v) for v, x in zip(index, limits, strict=True) if not np.isfinite(x)]
    if missing:
        raise spec.error("sim", "tau_limit", f"'urdf': the URDF gives no effort limit to {', '.join(missing)}")
    return spec.sim.settings(spec.task.duration, str(spec.path), tuple(limits))


def _v_name(robot: Robot, v: int) -> str:
    model = robot.model
    for j in range(1, model.njoints):
        if model.idx_vs[j] <= v < model.idx_vs[j] + model.nvs[j]:
            return model.names[j] if model.nvs[j] == 1 else f"{model.names[j]}[{v - model.idx_vs[j]}]"
    return f"v[{v}]"


@dataclass(frozen=True)
class EffortExcess:
    """An actuator whose torque exceeded its URDF effort limit during a run."""

    joint: str
    max_abs_tau: float  # [N m or N]
    limit: float  # [N m or N]

    def as_dict(self) -> dict[str, Any]:
        return {"joint": self.joint, "max_abs_tau": self.max_abs_tau, "limit": self.limit}


def effort_excess(robot: Robot, actuated_v: Sequence[int], tau: np.ndarray) -> tuple[EffortExcess, ...] | None:
    """The actuators whose max |tau| over a run (``tau``: (N, nu) [N m]) exceeds their URDF effort limit, or
    None when every one stays within (or has none)."""
    limits = actuator_effort_limits(robot, actuated_v)
    peak = np.abs(np.asarray(tau, dtype=float)).max(axis=0) if len(tau) else np.zeros(len(limits))
    out = tuple(
        EffortExcess(_v_name(robot, v), float(p), lim)
        for v, p, lim in zip(actuated_v, peak, limits, strict=True)
        if p > lim * (1.0 + 1e-9)
    )
    return out or None


@dataclass(frozen=True)
class VelocityExcess:
    """A joint whose speed exceeded its URDF velocity limit during a run."""

    joint: str
    max_abs_v: float  # [rad/s or m/s]
    limit: float  # [rad/s or m/s]

    def as_dict(self) -> dict[str, Any]:
        return {"joint": self.joint, "max_abs_v": self.max_abs_v, "limit": self.limit}


def velocity_excess(robot: Robot, v: np.ndarray) -> tuple[list[float], tuple[VelocityExcess, ...] | None]:
    """(max |v| per joint over a run (``v``: (N, nv)), the joints over their URDF velocity limit or None when every
    one stays within or has none)."""
    peak = np.abs(np.asarray(v, dtype=float)).max(axis=0) if len(v) else np.zeros(robot.nv)
    limits = robot.model.velocityLimit
    out = tuple(
        VelocityExcess(_v_name(robot, j), float(p), float(lim))
        for j, (p, lim) in enumerate(zip(peak, limits, strict=True))
        if np.isfinite(lim) and lim > 0 and p > lim * (1.0 + 1e-9)
    )
    return [float(x) for x in peak], out or None


def versions() -> dict[str, str]:
    return {
        "mmpc": __version__,
        "pinocchio": pin.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


def _locks(robot: Robot) -> list[dict[str, Any]]:
    """The joints locked in ``robot`` (``[robot] lock_joints``), for a render to lock them again."""
    return [{"joints": list(c[1]), "q": list(c[2])} for c in robot.source.changes if c[0] == "lock"]


def metadata(spec: Spec, robot: Robot) -> dict[str, Any]:
    """What a recording says about its run: the robot, the spec, the versions."""
    return {
        "robot": {
            "source": robot.source.source,
            "root_joint": robot.source.root_joint,
            "nq": robot.nq,
            "nv": robot.nv,
            "name": robot.name,
            "ee_frame": robot.source.ee_frame,
            "package_dirs": list(robot.source.package_dirs),
            **({} if robot.source.composition is None else {"composition": robot.source.composition.as_dict()}),
            **({"locked": locks} if (locks := _locks(robot)) else {}),
        },
        "spec": {"path": str(spec.path), "sections": spec.sections},
        "versions": versions(),
    }
