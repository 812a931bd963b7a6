"""``fl-cmpc``: the constrained MPC, on a joint task (:class:`mmpc.control.constrained.ConstrainedMPC`) or on a
base task (:class:`mmpc.control.base_constrained.BaseConstrainedMPC`); ``[controller.params]`` in docs/beyond.md.

Gains: the keys of ``fl-mpc`` (omega0+zeta, h+rho or kp+kd); ``horizon_steps``: N (default 20). Arm torque
limits: ``[sim] tau_limit``, else the URDF's; speed and position limits: the URDF's. A step reference is replaced
by the time-optimal one to the same goal along the straight joint path (at ``torque_margin`` of the limits)
unless ``params.reference = "given"``. Wheel torque limits: ``[sim] tau_limit``, else the URDF's, else 150 N m
(eq. 3.47).
"""

# ruff: noqa: RUF009  (schema.key() returns a dataclasses.field carrying the spec key)
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from mmpc.app.controllers import keys as k
from mmpc.app.controllers.laws import PredictiveConfig, predictive_law_of
from mmpc.app.registry import CONTROLLERS, BaseController, BuiltController, ControllerKind, LawReport, law_of
from mmpc.app.schema import NUM, VEC, Field, fields_of, key, positive
from mmpc.control.base_constrained import DEFAULT_STEP_PERIOD, THESIS_TAU_LIMIT, BaseConstrainedMPC
from mmpc.control.constrained import DEFAULT_HORIZON_STEPS, ConstrainedMPC
from mmpc.control.qp import SOLVERS
from mmpc.errors import ParameterError, PlanningError, SpecError
from mmpc.plan.time_optimal import time_optimal_path
from mmpc.plan.trajectory import JointSetpoint

__all__ = ["ArmParams", "BaseParams", "CmpcConfig", "build_arm", "build_base", "cmpc_report", "parse_params"]

DEFAULT_TORQUE_MARGIN = 0.95  # share of the torque limits the time-optimal reference may use [-]
_STEP = Field(NUM, "[s] period of the MPC's steps")
_BLOCKS = Field(VEC, "move blocking: steps per block")
_SOLVER = Field((str,), f"QP solver: {', '.join(SOLVERS)} (default proxsuite)")


@dataclass(frozen=True)
class CmpcConfig(PredictiveConfig):
    """``fl-cmpc``: the gains of ``fl-mpc``, the horizon, the ``[controller.params]`` table."""

    horizon_steps: int = key(
        Field((int,), "fl-cmpc: number of prediction steps (default 20)", check=positive), DEFAULT_HORIZON_STEPS
    )
    params: Any = key(k.PARAMS)


@dataclass(frozen=True)
class ArmParams:
    """``[controller.params]`` of fl-cmpc on a joint task."""

    step_period: float | None = key(_STEP)
    blocks: Any = key(_BLOCKS)
    torque_margin: float = key(Field(NUM, "share of the torque limits of the time-optimal reference"), 0.95)
    reference: str = key(Field((str,), "`time_optimal` (default) or `given`"), "time_optimal")
    solver: str = key(_SOLVER, "proxsuite")
    delay: float = key(Field(NUM, "[s] measurement-to-torque delay the MPC predicts over (default 0)"), 0.0)
    feedforward: str = key(
        Field((str,), "reference acceleration per step: `sample` (at its start, default) or `mean` (over it)"),
        "sample",
    )
    brake_acceleration: Any = key(
        Field(
            (*VEC, tuple, *NUM),
            "[rad/s²] deceleration at the torque limits (one or one per joint): viability rows at the horizon's end "
            "(default none)",
        )
    )


@dataclass(frozen=True)
class BaseParams:
    """``[controller.params]`` of fl-cmpc on a base task."""

    step_period: float = key(_STEP, DEFAULT_STEP_PERIOD)
    blocks: Any = key(_BLOCKS)
    solver: str = key(_SOLVER, "proxsuite")
    wheel_speed_max: float | None = key(Field(NUM, "[rad/s] wheel speed limit (default: none)"))


def parse_params(cls: type, params: dict[str, Any] | None, where: str, what: str) -> Any:
    """``[controller.params]`` as ``cls`` (typed fields; an unknown name or a wrong type is one line)."""
    fields, params = fields_of(cls), dict(params or {})
    unknown = sorted(set(params) - set(fields))
    if unknown:
        raise SpecError(f"{where} params: unknown {what} parameter(s) {unknown} (known: {list(fields)})")
    for name, value in params.items():
        if isinstance(value, bool) or not isinstance(value, fields[name].types):
            raise SpecError(f"{where} params.{name}: has the wrong type: {type(value).__name__} {value!r}")
    return cls(**params)


def _arm_torque_limits(task: Any) -> np.ndarray:
    robot = task.robot
    if task.settings.tau_limit is not None:
        return np.asarray(k.vector(task.where("sim"), "tau_limit", task.settings.tau_limit, robot.nv), float)
    effort = robot.model.effortLimit.copy()
    if effort.size != robot.nv or not np.all(np.isfinite(effort) & (effort > 0)):
        raise SpecError(f"{task.where('sim')} tau_limit: missing: fl-cmpc needs torque limits (the URDF has none)")
    return effort


def build_arm(task: Any, c: CmpcConfig) -> BuiltController[Any]:
    """fl-cmpc on a joint task (:class:`~mmpc.app.tasks.joint.JointTask`)."""
    where, robot, reference = task.where("controller"), task.robot, task.reference
    params: ArmParams = parse_params(ArmParams, c.params, where, "fl-cmpc")
    with k.as_spec_error(where):
        law, _ = law_of("fl-cmpc", c, robot.nv, where)
        settings = task.settings
        tau_max = _arm_torque_limits(task)
        goal = reference.sample(reference.duration + 1.0).pos
        hold = np.abs(robot.gravity(goal))
        if np.any(hold > tau_max):
            j = int(np.argmax(hold - tau_max))
            raise PlanningError(
                f"infeasible limits: holding the goal needs |tau[{j}]| = {hold[j]:.4g} N m > tau_limit "
                f"{tau_max[j]:.4g} N m"
            )
        if params.reference not in ("time_optimal", "given"):
            raise ParameterError(f"params.reference = {params.reference!r} must be 'time_optimal' or 'given'")
        if params.reference == "time_optimal" and isinstance(reference, JointSetpoint):
            v_lim = robot.model.velocityLimit
            reference = time_optimal_path(
                robot,
                np.asarray(task.q0, float),
                goal,
                tau_max,
                v_max=v_lim if np.all(np.isfinite(v_lim) & (v_lim > 0)) else None,
                margin=float(params.torque_margin),
            )
        ctrl = ConstrainedMPC(
            robot,
            reference,
            law.kp,
            law.kd,
            c.horizon_steps,
            float(params.step_period if params.step_period is not None else settings.control_period or settings.dt),
            tau_max,
            blocks=None if params.blocks is None else list(params.blocks),
            solver=str(params.solver),
            delay=float(params.delay),
            feedforward=str(params.feedforward),
            brake_acceleration=None
            if params.brake_acceleration is None
            else np.asarray(k.vector(where, "params.brake_acceleration", params.brake_acceleration, robot.nv)),
        )
    return BuiltController(ctrl, cmpc_report(*ctrl.gains))


def _wheel_torque_limit(task: Any) -> np.ndarray:
    base = task.base
    nw = len(base.wheel_v_index)
    if task.settings.tau_limit is not None:
        return np.asarray(k.vector(task.where("sim"), "tau_limit", task.settings.tau_limit, base.nu), float)[:nw]
    effort = base.model.effortLimit[list(base.wheel_v_index)]
    return effort.copy() if np.all(np.isfinite(effort) & (effort > 0)) else np.full(nw, THESIS_TAU_LIMIT)


def build_base(task: Any, c: CmpcConfig) -> BuiltController[BaseController]:
    """fl-cmpc on a base task (:class:`~mmpc.app.tasks.base.BaseTask`): the constrained MPC on C."""
    where = task.where("controller")
    io = task.io_linearization()
    params: BaseParams = parse_params(BaseParams, c.params, where, "fl-cmpc base")
    law, _ = law_of("fl-cmpc", c, 2, where)
    if io.base.n_drive == 3:  # a holonomic base (omni): the full pose in the prediction
        return _build_pose(task, io, params, law, c, where)
    with k.as_spec_error(where):
        ctrl = BaseConstrainedMPC(
            io,
            task.reference,
            law.kp,
            law.kd,
            c.horizon_steps,
            float(params.step_period),
            _wheel_torque_limit(task),
            wheel_speed_max=params.wheel_speed_max,
            blocks=None if params.blocks is None else list(params.blocks),
            solver=str(params.solver),
        )
    return BuiltController(ctrl, cmpc_report(*ctrl.gains))


def _build_pose(task: Any, io: Any, params: BaseParams, law: Any, c: CmpcConfig, where: str) -> BuiltController[Any]:
    """fl-cmpc on an omni base: :class:`~mmpc.control.pose_constrained.PoseConstrainedMPC` on (x_c, y_c, theta)."""
    from mmpc.control.pose_constrained import PoseConstrainedMPC
    from mmpc.control.pose_tracking import PoseTracking

    with k.as_spec_error(where):
        pose = PoseTracking(io, law, task.reference)
        ctrl = PoseConstrainedMPC(
            pose,
            law.kp,
            law.kd,
            c.horizon_steps,
            float(params.step_period),
            _wheel_torque_limit(task),
            blocks=None if params.blocks is None else list(params.blocks),
            solver=str(params.solver),
            wheel_speed_max=params.wheel_speed_max,
        )
    kp, kd = ctrl.gains
    return BuiltController(ctrl, cmpc_report(kp[:2], kd[:2]))


def cmpc_report(kp: np.ndarray, kd: np.ndarray) -> LawReport:
    """The fl-cmpc law's gains, with the (h, ρ) of eq. 4.11 (velocity cost) where they exist."""
    hz = k.horizons_of(kp, kd, "velocity")
    return LawReport("fl-cmpc", kp.tolist(), kd.tolist(), [x and x.h for x in hz], [x and x.rho for x in hz])


CONTROLLERS.register(
    ControllerKind("fl-cmpc", CmpcConfig, "constrained MPC", joint=build_arm, base=build_base, law=predictive_law_of)
)
