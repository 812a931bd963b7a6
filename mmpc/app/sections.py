"""The spec sections every task reads the same way: ``[robot]``, ``[sim]``, ``[metrics]``, ``[plant]``, each a
frozen config dataclass whose fields are the section's keys (:func:`mmpc.app.schema.key`)."""

# ruff: noqa: RUF009  (schema.key() returns a dataclasses.field carrying the spec key)
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from mmpc.app.schema import (
    NUM,
    NUM_OR_VEC,
    VEC,
    Field,
    fields_of,
    finite_vector,
    key,
    nonneg,
    one_of,
    positive,
)
from mmpc.errors import MmpcError, SpecError
from mmpc.metrics import BandMode
from mmpc.sim import SimSettings

__all__ = ["MetricsConfig", "PlantConfig", "RobotConfig", "SimConfig"]


@dataclass(frozen=True)
class RobotConfig:
    """``[robot]``: where the model comes from."""

    urdf: str | None = key(Field((str,), "URDF path, relative to the spec file (or `name`, or `arm`)"))
    name: str | None = key(
        Field((str,), "example-robot-data name: `ur5`, `panda`, `tiago_no_hand`, ... (or `urdf`, or `arm`)")
    )
    arm: str | None = key(
        Field(
            (str,),
            "compose a mobile manipulator: the arm, an example-robot-data name or a URDF path relative to the spec "
            "(or `urdf`, or `name`); on `base` at `mount_xyz`/`mount_rpy`, with the planar root (mmpc.compose)",
        )
    )
    base: str | None = key(
        Field(
            (str,),
            "with `arm`: a base kind (`diff_drive`, the default, or `omni`) or a base URDF path relative to the spec",
        )
    )
    mount_xyz: Any = key(
        Field(
            VEC,
            "with `arm`: the arm's root in the base frame [m] (default: the top of a base kind's chassis, "
            "[0, 0, chassis_height + chassis_size[2] / 2] = [0, 0, 0.35] by default; [0, 0, 0.35] on a base URDF)",
            check=finite_vector,
        )
    )
    mount_rpy: Any = key(
        Field(VEC, "with `arm`: the arm's roll, pitch, yaw in the base frame [rad] (default 0)", check=finite_vector)
    )
    base_params: Any = key(
        Field(
            (dict,),
            "with `arm` and a base kind: its dimensions [m] and masses [kg] (`diff_drive`: wheel_radius 0.15, "
            "half_track 0.3, wheel_width 0.05, wheel_mass 1, chassis_size [0.6, 0.45, 0.2], chassis_height 0.25, "
            "chassis_mass 20, wheel_effort 150, wheel_velocity 50; `omni`: wheel_radius 0.1, half_wheelbase 0.25, "
            "half_track 0.25, wheel_width 0.06, wheel_mass 1.5, chassis_size [0.7, 0.5, 0.2], chassis_height 0.25, "
            "chassis_mass 30, wheel_effort 100, wheel_velocity 50)",
        )
    )
    wheel_joints: Any = key(
        Field(
            VEC,
            "the driving-wheel joints [right, left] of a differential drive (default "
            "[`wheel_right_joint`, `wheel_left_joint`]), or four [front left, front right, rear left, rear right] "
            "of an omni base (default `wheel_front_left_joint`, ...)",
            names=True,
        )
    )
    root_joint: str | None = key(Field((str,), "`planar` for a mobile base (x, y, yaw), `planar_se2`, `freeflyer`"))
    ee_frame: str | None = key(
        Field(
            (str,),
            "end-effector frame (default: the known tool frame, `ee`/`end_effector`/`tool0`/`ee_link`, a serial "
            "robot's tip or a bare base's root link; else required)",
        )
    )
    package_dirs: Any = key(
        Field(
            VEC,
            "folders searched first for `package://` meshes, relative to the spec file (then ROS_PACKAGE_PATH, "
            "AMENT_PREFIX_PATH, the URDF's ancestors)",
            names=True,
        )
    )
    gravity: float | None = key(
        Field(NUM, "gravity magnitude [m/s²] along −z (default 9.81; the thesis's tables used 10)", check=nonneg)
    )
    wheel_radius: float | None = key(
        Field(NUM, "driving-wheel radius [m] when the URDF has no cylinder wheel visual (TIAGo)", check=positive)
    )
    lock_joints: Any = key(
        Field(
            VEC,
            "joints locked at their neutral position (Pinocchio's reduced model), by name or pattern (`hand_*`): "
            "casters, suspensions, fingers; each entry must match a joint",
            names=True,
        )
    )


def _tau_limit(v: Any) -> str | None:
    if isinstance(v, str):
        return None if v == "urdf" else f"must be numbers or 'urdf' (got {v!r})"
    return positive(v)


def _compute_delay(v: Any) -> str | None:
    if isinstance(v, str):
        ok = v in ("measured", "measured_wall")
        return None if ok else f"must be 'measured', 'measured_wall' or a latency in seconds (got {v!r})"
    return nonneg(v)


@dataclass(frozen=True)
class SimConfig:
    """``[sim]``: the simulation settings (:class:`~mmpc.sim.SimSettings`) but the duration (``[task]``)."""

    dt: float | None = key(Field(NUM, "integration step [s]", check=positive))
    integrator: str | None = key(
        Field((str,), "`rk4` or `semi_implicit_euler`", check=one_of("rk4", "semi_implicit_euler"))
    )
    control_period: float | None = key(Field(NUM, "controller period [s], a multiple of dt", check=positive))
    tau_limit: Any = key(
        Field(
            (*NUM_OR_VEC, str),
            "torque saturation [N m] (scalar, per actuator, or `urdf`: the URDF's effort limits; without it they "
            "are reported, metrics.exceeds_effort_limits)",
            check=_tau_limit,
        )
    )
    delay_steps: int | None = key(Field((int,), "actuation delay in control periods", check=nonneg))
    compute_delay: Any = key(
        Field(
            (*NUM, str),
            "the controller's computing time: `measured` (each call's CPU time), `measured_wall` (its wall time) or "
            "a latency [s]; the command is applied that long after it is computed, rounded up to dt (general loop)",
            check=_compute_delay,
        )
    )
    noise_std: float | None = key(Field(NUM, "encoder noise standard deviation [rad]", check=nonneg))
    noise_seed: int | None = key(Field((int,), "seed of the encoder noise", check=nonneg))
    record_every: int | None = key(Field((int,), "keep one sample every N steps", check=positive))

    def settings(self, duration: float, where: str, effort_limit: tuple[float, ...] | None = None) -> SimSettings:
        """The :class:`SimSettings` of a run of ``duration`` [s]; a bad combination is a SpecError at ``where``.

        ``effort_limit``: the actuators' URDF effort limits [N m], the saturation of ``tau_limit = "urdf"``.
        """
        given = {name: getattr(self, name) for name in fields_of(SimConfig) if getattr(self, name) is not None}
        if self.tau_limit == "urdf":
            if effort_limit is None:
                raise SpecError(f"{where}: [sim] tau_limit = 'urdf' is not available here (give numbers)")
            given["tau_limit"] = tuple(effort_limit)
        try:
            return SimSettings(duration=duration, **given)
        except MmpcError as exc:
            raise SpecError(f"{where}: {exc}") from None


@dataclass(frozen=True)
class MetricsConfig:
    """``[metrics]``: the settling band."""

    band: float = key(Field(NUM, "settling band (fraction of the step, or rad/m when absolute)", check=positive), 0.05)
    band_mode: BandMode = key(
        Field((str,), "`relative` or `absolute`", check=one_of("relative", "absolute")), "relative"
    )


def _engine(v: Any) -> str | None:
    from mmpc.sim.engines import PLANT_ENGINES

    return None if v in PLANT_ENGINES else f"must be one of {', '.join(map(repr, PLANT_ENGINES))} (got {v!r})"


#: The keys of ``[plant] contact`` (:class:`mmpc.sim.mujoco.ContactSettings`, but the friction).
CONTACT_KEYS = ("timeconst", "dampratio", "cone", "impratio")


def _contact(v: Any) -> str | None:
    unknown = sorted(set(v) - set(CONTACT_KEYS))
    if unknown:
        return f"unknown key(s) {', '.join(unknown)} (known: {', '.join(CONTACT_KEYS)})"
    for name, x in v.items():
        if name == "cone":
            if x not in ("elliptic", "pyramidal"):
                return f"cone must be 'elliptic' or 'pyramidal' (got {x!r})"
        elif isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x) or x <= 0:
            return f"{name} must be a number > 0 (got {x!r})"
    return None


@dataclass(frozen=True)
class PlantConfig:
    """``[plant]``: the engine and its contact model, and controller/plant mismatch."""

    engine: str = key(
        Field(
            (str,),
            "the simulator of the plant: `pinocchio` (mmpc's, exact rolling constraints), `mujoco` (the same robot "
            "generated as a MuJoCo model, the base on its wheels with friction; docs/sim_to_sim.md) or "
            "`pinocchio_balanced` (mmpc's with the inertias MuJoCo runs)",
            check=_engine,
        ),
        "pinocchio",
    )
    friction: float | None = key(
        Field(
            NUM,
            "engine = `mujoco`: sliding friction coefficient between the wheels (any robot geometry but the "
            "casters) and the ground (default 1)",
            check=nonneg,
        )
    )
    contact: Any = key(
        Field(
            (dict,),
            "engine = `mujoco`: the soft contact, a table of `timeconst` [s] (default 0.02, MuJoCo's), `dampratio` "
            "(1), `cone` (`elliptic` or `pyramidal`, default `elliptic`), `impratio` (1)",
            check=_contact,
        )
    )
    ground: str = key(
        Field(
            (str,),
            "engine = `mujoco`: `plane` (the ground z = 0, default) or `none` (an arm mounted on a wall: the thesis's "
            "planar arms swing below their base)",
            check=one_of("plane", "none"),
        ),
        "plane",
    )

    payload: float = key(
        Field(NUM, "unknown payload at the end effector [kg] (controller/plant mismatch)", check=nonneg), 0.0
    )
    inertia_scale: Any = key(Field(NUM_OR_VEC, "plant mass/inertia scale per body (mismatch)", check=positive))
