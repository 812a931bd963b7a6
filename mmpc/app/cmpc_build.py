"""From a validated :class:`~mmpc.app.spec.Spec` to the constrained MPC (``[controller] kind = "fl-cmpc"``).

:func:`build_constrained` for a joint task (:class:`mmpc.control.constrained.ConstrainedMPC`),
:func:`build_base_constrained` for a ``[task] kind = "base"`` spec
(:class:`mmpc.control.base_constrained.BaseConstrainedMPC`); their ``[controller.params]`` in docs/beyond.md.
The spec-facing half of those controllers, next to :mod:`mmpc.app.build`: the control layer knows no spec.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mmpc.app.build import LawReport, build_io_linearization, build_law, build_settings
from mmpc.app.spec import Spec, vector
from mmpc.base import DiffDriveModel
from mmpc.control.base_constrained import DEFAULT_STEP_PERIOD, THESIS_TAU_LIMIT, BaseConstrainedMPC
from mmpc.control.constrained import DEFAULT_HORIZON_STEPS, ConstrainedMPC
from mmpc.control.gains import Horizon, horizon_from_gains
from mmpc.control.protocol import Reference
from mmpc.errors import MmpcError, ParameterError, PlanningError, SpecError
from mmpc.plan.time_optimal import time_optimal_path
from mmpc.plan.trajectory import JointSetpoint
from mmpc.robot import Robot

__all__ = ["BASE_PARAMS", "PARAMS", "build_base_constrained", "build_constrained"]

DEFAULT_TORQUE_MARGIN = 0.95  # share of the torque limits the time-optimal reference may use [-]
#: ``[controller.params]`` of fl-cmpc and their TOML types (docs/beyond.md)
PARAMS = dict(step_period=(int, float), blocks=(list,), torque_margin=(int, float), reference=(str,), solver=(str,))
#: ``[controller.params]`` of fl-cmpc on the base and their TOML types (docs/beyond.md)
BASE_PARAMS = dict(step_period=(int, float), blocks=(list,), solver=(str,), wheel_speed_max=(int, float))


# --- joint task ----------------------------------------------------------------------------------
def _arm_params(spec: Spec) -> dict[str, Any]:
    params = dict(spec.section("controller").get("params", {}))
    unknown = sorted(set(params) - set(PARAMS))
    if unknown:
        raise spec.error("controller", "params", f"unknown fl-cmpc parameter(s) {unknown} (known: {list(PARAMS)})")
    for key, value in params.items():
        if isinstance(value, bool) or not isinstance(value, PARAMS[key]):
            raise spec.error("controller", f"params.{key}", f"has the wrong type: {type(value).__name__} {value!r}")
    return params


def _torque_limits(spec: Spec, robot: Robot) -> np.ndarray:
    if "tau_limit" in spec.section("sim"):
        return np.asarray(vector(spec, "sim", "tau_limit", robot.nv), float)
    effort = robot.model.effortLimit.copy()
    if effort.size != robot.nv or not np.all(np.isfinite(effort) & (effort > 0)):
        raise spec.error("sim", "tau_limit", "missing: fl-cmpc needs torque limits (the URDF has none)")
    return effort


def build_constrained(spec: Spec, robot: Robot, reference: Reference) -> tuple[ConstrainedMPC, LawReport]:
    """``kind = "fl-cmpc"``: the constrained MPC of a spec, and the report of its unconstrained gains.

    Gains: the keys of ``fl-mpc`` (omega0+zeta, h+rho or kp+kd). ``horizon_steps``: N (default 20). Torque
    limits: ``[sim] tau_limit``, else the URDF's; speed and position limits: the URDF's. A step reference is
    replaced by the time-optimal one to the same goal along the straight joint path
    (:func:`mmpc.plan.time_optimal.time_optimal_path` at ``torque_margin`` of the limits) unless
    ``[controller.params] reference = "given"``. ``[controller.params]`` also takes ``step_period`` [s]
    (default: the control period), ``blocks`` and ``solver`` (docs/beyond.md).

    Raises:
        SpecError: a bad key or parameter, no torque limits, or limits under which the arm cannot hold its goal.
    """
    c = spec.section("controller")
    n = robot.nv
    params = _arm_params(spec)
    try:
        law, _ = build_law(spec, "controller", n)
        settings = build_settings(spec)
        tau_max = _torque_limits(spec, robot)
        goal = reference.sample(reference.duration + 1.0).pos
        hold = np.abs(robot.gravity(goal))
        if np.any(hold > tau_max):
            j = int(np.argmax(hold - tau_max))
            raise PlanningError(
                f"infeasible limits: holding the goal needs |tau[{j}]| = {hold[j]:.4g} N m > tau_limit "
                f"{tau_max[j]:.4g} N m"
            )
        mode = params.get("reference", "time_optimal")
        if mode not in ("time_optimal", "given"):
            raise ParameterError(f"params.reference = {mode!r} must be 'time_optimal' or 'given'")
        if mode == "time_optimal" and isinstance(reference, JointSetpoint):
            v_lim = robot.model.velocityLimit
            reference = time_optimal_path(
                robot,
                np.asarray(vector(spec, "task", "q0", n), float),
                goal,
                tau_max,
                v_max=v_lim if np.all(np.isfinite(v_lim) & (v_lim > 0)) else None,
                margin=float(params.get("torque_margin", DEFAULT_TORQUE_MARGIN)),
            )
        ctrl = ConstrainedMPC(
            robot,
            reference,
            law.kp,
            law.kd,
            c.get("horizon_steps", DEFAULT_HORIZON_STEPS),
            float(params.get("step_period", settings.control_period or settings.dt)),
            tau_max,
            blocks=params.get("blocks"),
            solver=str(params.get("solver", "proxsuite")),
        )
    except SpecError:
        raise
    except MmpcError as exc:
        raise SpecError(f"{spec.where('controller')}: {exc}") from None
    return ctrl, _report(*ctrl.gains)


# --- base task -----------------------------------------------------------------------------------
def _base_params(spec: Spec) -> dict[str, Any]:
    params = dict(spec.section("controller").get("params", {}))
    unknown = sorted(set(params) - set(BASE_PARAMS))
    if unknown:
        raise spec.error(
            "controller", "params", f"unknown fl-cmpc base parameter(s) {unknown} (known: {list(BASE_PARAMS)})"
        )
    for key, value in params.items():
        if isinstance(value, bool) or not isinstance(value, BASE_PARAMS[key]):
            raise spec.error("controller", f"params.{key}", f"has the wrong type: {type(value).__name__} {value!r}")
    return params


def _wheel_torque_limit(spec: Spec, base: DiffDriveModel) -> np.ndarray:
    """``[sim] tau_limit`` (its wheel entries), else the URDF's wheel efforts, else the thesis's 150 N m."""
    if "tau_limit" in spec.section("sim"):
        return np.asarray(vector(spec, "sim", "tau_limit", base.nu), float)[:2]
    effort = base.model.effortLimit[list(base.wheel_v_index)]
    return effort.copy() if np.all(np.isfinite(effort) & (effort > 0)) else np.full(2, THESIS_TAU_LIMIT)


def build_base_constrained(
    spec: Spec, base: DiffDriveModel, reference: Reference
) -> tuple[BaseConstrainedMPC, LawReport]:
    """``kind = "fl-cmpc"`` of a ``[task] kind = "base"`` spec: the constrained MPC on C, and its gains' report.

    Keys: ``offset`` (C, eq. 3.30) and the gains of ``fl-mpc`` (omega0+zeta, h+rho or kp+kd) as for the base's
    fl-mpc; ``horizon_steps`` (default 20). Wheel torque limits: ``[sim] tau_limit``, else the URDF's, else
    150 N m (eq. 3.47). ``[controller.params]``: ``step_period`` [s] (default 0.02),
    ``blocks``, ``solver``, ``wheel_speed_max`` [rad/s] (default: none).

    Raises:
        SpecError: a missing offset, a bad key or parameter (one line naming it).
        SingularityError: C on the wheel axis (x_c^a = 0).
    """
    c = spec.section("controller")
    io = build_io_linearization(spec, base)
    params = _base_params(spec)
    law, _ = build_law(spec, "controller", 2)
    try:
        ctrl = BaseConstrainedMPC(
            io,
            reference,
            law.kp,
            law.kd,
            c.get("horizon_steps", DEFAULT_HORIZON_STEPS),
            float(params.get("step_period", DEFAULT_STEP_PERIOD)),
            _wheel_torque_limit(spec, base),
            wheel_speed_max=params.get("wheel_speed_max"),
            blocks=params.get("blocks"),
            solver=str(params.get("solver", "proxsuite")),
        )
    except SpecError:
        raise
    except MmpcError as exc:
        raise SpecError(f"{spec.where('controller')}: {exc}") from None
    return ctrl, _report(*ctrl.gains)


def _report(kp: np.ndarray, kd: np.ndarray) -> LawReport:
    """The fl-cmpc law's gains, with the (h, ρ) of eq. 4.11 where they exist."""
    hz = [_horizon(a, b) for a, b in zip(kp, kd, strict=True)]
    return LawReport("fl-cmpc", kp.tolist(), kd.tolist(), [x and x.h for x in hz], [x and x.rho for x in hz])


def _horizon(kp: float, kd: float) -> Horizon | None:
    """The (h, ρ) of eq. 4.11 reproducing the unconstrained gains, or None (ζ < 1/√2)."""
    try:
        return horizon_from_gains(float(kp), float(kd), "velocity")
    except MmpcError:
        return None
