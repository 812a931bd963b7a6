"""The ``[task] kind = "base"`` runner: a differential-drive base tracks a path of its point C (thesis sect. 3.5).

The thesis's experiment: C goes from P_init = (1, 1) to P_des = (40, 60) along the straight line in 60 s
(``reference = "line"``, the default), under the I/O-linearizing controller with the predictive law
(:class:`~mmpc.control.base_tracking.IOTracking`). ``reference = "ruckig"`` is a jerk-limited, time-optimal
arc-length profile along the same line (``v_max`` [m/s], ``a_max`` [m/s²], ``j_max`` [m/s³]; ``travel_time``,
if given, is then a minimum duration); ``"step"`` a set point at ``p_goal``.

Initial state: the base at rest, heading along the line (or ``theta0``), placed so that C is at ``p_start``;
the other joints (an arm on the base) at their neutral posture, held. The run may be shorter than the
reference (``duration`` < ``travel_time``): every reference is defined for all t.

Metrics (``mmpc run --json``): those of :func:`mmpc.metrics.step_metrics` for y = (x_c, y_c) towards
``p_goal`` with the wheel torques (settling time, overshoot, ``tau_min``/``tau_max``/``max_abs_tau`` of
[tau_R, tau_L], energy, final error, ``tracking_rms`` [m]), plus

* ``max_tracking_error`` [m] per output and ``max_tracking_distance`` [m], max |y_ref − y| and max ‖y_ref − y‖;
* ``tracking_settling_time`` [s] per output: the time after which |y_ref − y| stays within the band while the
  reference moves (t < its duration: the start transient, not the stop), the band being ``metrics.band`` ×
  the peak error (relative) or ``metrics.band`` metres (absolute) — the thesis's T_r±5% ≤ 1 s (eq. 3.47)
  read on the tracking error; ``None`` when it has not settled by then;
* ``tau_limit`` [N m]: ``sim.tau_limit`` if set (it then saturates the torques), else the thesis's 150 N m
  (eq. 3.47), reported only; ``time_at_tau_limit`` per wheel (fraction of the samples with |tau| at or above
  it) and ``within_tau_limit``;
* ``max_lateral_slip`` [m/s]: max |lateral velocity of A| (eq. 3.3), round-off on the constrained plant (on an
  omni base, max |slip along a roller axis|, its constraints).

On an omni base (``[robot] base = "omni"`` or four ``wheel_joints``: :class:`~mmpc.base.OmniBase`) the offset
of C defaults to 0 (the base origin), the controllers hold the heading at theta0 as well
(:class:`~mmpc.control.pose_tracking.PoseTracking`; ``fl-cmpc``:
:class:`~mmpc.control.pose_constrained.PoseConstrainedMPC`), and the wheel torques are the four wheels'.
"""

# ruff: noqa: RUF009  (schema.key() returns a dataclasses.field carrying the spec key)
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from mmpc import metrics
from mmpc.app.build import (
    build_plant_robot,
    build_robot,
    build_settings,
    effort_excess,
    metadata,
    velocity_excess,
)
from mmpc.app.plant_engine import base_plant, with_plant_report
from mmpc.app.registry import TASKS, BaseController, BuiltController, TaskKind
from mmpc.app.results import BaseMetrics, Completion, RunResult, StepMetrics, controller_summaries
from mmpc.app.schema import NUM, VEC, Field, finite_vector, finite_vector_or_number, key
from mmpc.app.spec import ControllerSection, Spec, vector
from mmpc.app.tasks import keys as k
from mmpc.app.tasks.references import reference_for
from mmpc.base import DiffDriveModel, MobileBase, OmniBase
from mmpc.control.io_linearization import IOLinearization
from mmpc.errors import MmpcError, SingularityError, SpecError
from mmpc.metrics import BandMode
from mmpc.plan.trajectory import Reference
from mmpc.robot import Robot
from mmpc.sim import Recording, SimSettings, simulate

__all__ = [
    "THESIS_TAU_LIMIT",
    "BaseTask",
    "BaseTaskConfig",
    "actuated_v",
    "base_completion",
    "base_metrics",
    "base_task",
    "build_base_controller",
    "initial_state",
    "n_wheels",
    "run_base",
    "tracking_settling",
    "with_effort_excess",
    "with_limit_excess",
    "with_state_outputs",
]

#: Wheel torque limit of the thesis's tuning, |tau_i| <= 150 N m (eq. 3.47).
THESIS_TAU_LIMIT = 150.0


@dataclass(frozen=True)
class BaseTaskConfig:
    """``[task]`` of a base task."""

    duration: float = key(k.DURATION)
    reference: str = key(k.REFERENCE, "line")
    v_max: Any = key(k.V_MAX)
    a_max: Any = key(k.A_MAX)
    j_max: Any = key(k.J_MAX)
    p_start: tuple[float, ...] | None = key(
        Field(VEC, "base task: start of the point C path [x, y] [m]", check=finite_vector)
    )
    p_goal: tuple[float, ...] | None = key(
        Field(VEC, "base task: end of the point C path [x, y] [m]", check=finite_vector)
    )
    travel_time: float | None = key(k.TRAVEL_TIME)
    theta0: float | None = key(
        Field(NUM, "base task: initial heading [rad] (default: along the path)", check=finite_vector_or_number)
    )


@dataclass(frozen=True)
class BaseTask:
    """Everything a base run needs but the controller: the controller's and the plant's base models, C's path
    and reference, the initial heading, the settings and the band; ``offset`` is ``[controller] offset``."""

    spec: Spec
    robot: Robot
    base: DiffDriveModel | OmniBase
    plant: DiffDriveModel | OmniBase
    p_start: np.ndarray
    p_goal: np.ndarray
    theta0: float
    reference: Reference
    settings: SimSettings
    band: float
    band_mode: BandMode
    offset: tuple[float, ...] | None

    def where(self, section: str) -> str:
        return self.spec.where(section)

    def io_linearization(self) -> IOLinearization:
        """The I/O linearization (eq. 3.30–3.37) about C at ``offset`` of the controller's base model.

        Raises:
            SpecError: the offset is missing or not two numbers.
            SingularityError: C on the wheel axis (x_c^a = 0), naming the key.
        """
        if self.offset is None and self.base.n_drive == 3:  # holonomic: C at the base origin needs no offset
            return IOLinearization(self.base, 0.0, 0.0)
        if self.offset is None:
            raise self.spec.error(
                "controller", "offset", "missing (point C [x_c^a, y_c^a] in the base frame, m; eq. 3.30)"
            )
        x_ca, y_ca = vector(self.spec, "controller", "offset", 2, list(self.offset))
        try:
            return IOLinearization(self.base, x_ca, y_ca)
        except SingularityError as exc:
            raise SingularityError(f"{self.spec.where('controller', 'offset')}: {exc}") from None

    @classmethod
    def for_controller(cls, spec: Spec, base: DiffDriveModel | OmniBase, reference: Reference) -> BaseTask:
        """The part of a base task a controller builder reads, for a given model and reference."""
        z = np.zeros(2)
        return cls(
            spec,
            base.robot,
            base,
            base,
            z,
            z,
            0.0,
            reference,
            build_settings(spec, base.nu, base.robot, actuated_v(base)),
            spec.metrics.band,
            spec.metrics.band_mode,
            spec.controller.offset,
        )


def _point(spec: Spec, name: str, value: Any) -> np.ndarray:
    if value is None:
        raise spec.error("task", name, "missing (a base task needs p_start and p_goal, [x, y] of C in m)")
    return np.asarray(vector(spec, "task", name, 2, list(value)))


def base_reference(spec: Spec, p_start: np.ndarray, p_goal: np.ndarray) -> Reference:
    """C's reference from ``[task] reference`` (``line`` by default, ``ruckig`` or ``step``)."""
    c: BaseTaskConfig = spec.task
    build = reference_for("base", c.reference)
    if build is None:
        raise spec.error("task", "reference", f"'{c.reference}' is not available for a base task")
    try:
        return build(c, p_start, p_goal, spec.where("task"))
    except SpecError:
        raise
    except MmpcError as exc:
        raise SpecError(f"{spec.where('task')}: {exc}") from None


def base_task(spec: Spec) -> BaseTask:
    """The :class:`BaseTask` of a ``kind = "base"`` spec."""
    robot = build_robot(spec, load_visuals=True)  # R is the radius of the wheels' cylinder visuals
    from mmpc.app.tasks.mm_bases import mobile_base  # the spec's base kind

    base: DiffDriveModel | OmniBase = mobile_base(spec, robot)  # type: ignore[assignment]
    plant: DiffDriveModel | OmniBase = mobile_base(spec, build_plant_robot(spec, robot))  # type: ignore[assignment]
    c: BaseTaskConfig = spec.task
    p_start, p_goal = _point(spec, "p_start", c.p_start), _point(spec, "p_goal", c.p_goal)
    delta = p_goal - p_start
    theta0 = float(c.theta0) if c.theta0 is not None else (math.atan2(delta[1], delta[0]) if delta.any() else 0.0)
    reference = base_reference(spec, p_start, p_goal)
    return BaseTask(
        spec,
        robot,
        base,
        plant,
        p_start,
        p_goal,
        theta0,
        reference,
        build_settings(spec, plant.nu, robot, actuated_v(plant)),
        spec.metrics.band,
        spec.metrics.band_mode,
        spec.controller.offset,
    )


def actuated_v(base: MobileBase) -> list[int]:
    """The velocity index of each actuator of ``base``, in tau's order: its ``actuated_v_index`` when it has one
    (the omni base's four wheels, then the other joints), else the drive, then the other joints."""
    given = getattr(base, "actuated_v_index", None)
    return list(given) if given is not None else [*base.drive_v_index, *base.other_v_index]


def with_effort_excess(m: Any, robot: Robot, base: MobileBase, tau: np.ndarray) -> Any:
    """``m`` (base or mobile-manipulator metrics) with the actuators over their URDF effort limits."""
    step = dataclasses.replace(m.step, exceeds_effort_limits=effort_excess(robot, actuated_v(base), tau))
    return dataclasses.replace(m, step=step)


def with_limit_excess(m: Any, robot: Robot, base: MobileBase, rec: Any) -> Any:
    """``m`` (base or mobile-manipulator metrics) with the actuators over their URDF effort limits, and the peak
    |v| of every joint (Pinocchio's v = S(q) η of each recorded sample: the wheels' rates, the arm's joints, the
    root's planar rates) with the joints over their URDF velocity limits."""
    m = with_effort_excess(m, robot, base, rec.tau)
    v = np.array([base.joint_velocity(q, w) for q, w in zip(rec.q, rec.w, strict=True)]).reshape(-1, robot.nv)
    peak, excess = velocity_excess(robot, v)
    step = dataclasses.replace(m.step, max_abs_v=peak, exceeds_velocity_limits=excess)
    return dataclasses.replace(m, step=step)


def initial_state(io: IOLinearization, p_start: np.ndarray, theta0: float) -> tuple[np.ndarray, np.ndarray]:
    """(q0, eta0): at rest, heading ``theta0`` [rad], C at ``p_start`` [m], other joints neutral."""
    base = io.base
    q0 = pin.neutral(base.model)
    q0[:2] = io.base_origin(p_start, theta0)
    q0[base.geometry.yaw_q_index] = theta0
    return q0, np.zeros(base.n_eta)


def tracking_settling(t: np.ndarray, err: np.ndarray, band: float, band_mode: BandMode) -> list[float | None]:
    """Per output, the time after which |err| stays within the band (``band`` x its peak, or ``band`` metres)."""
    out: list[float | None] = []
    for j in range(err.shape[1]):
        peak = float(np.abs(err[:, j]).max())
        tol = band * peak if band_mode == "relative" else band
        if tol <= 0.0:
            out.append(0.0)
            continue
        out.append(metrics.settling_time(t, err[:, j : j + 1], np.zeros(1), tol, "absolute")[0])
    return out


def base_metrics(
    rec: Recording,
    plant: DiffDriveModel | OmniBase,
    p_goal: np.ndarray,
    tau_limit: float,
    band: float = 0.05,
    band_mode: BandMode = "relative",
    travel_time: float = 0.0,
) -> BaseMetrics:
    """The metrics of a base run (see the module docstring; ``as_dict()`` keys are public).

    Args:
        rec: the recording (y, y_ref of C; tau = [tau_R, tau_L, ...]).
        plant: the base model the run was simulated on (for the lateral slip).
        p_goal: the end point of C [m].
        tau_limit: the wheel torque limit to report against [N m].
        band, band_mode: settling band (``[metrics]``).
        travel_time: the reference's duration [s]; the tracking settling time is measured before it (0: the
            whole run).
    """
    wheels = rec.tau[:, : n_wheels(plant)]
    step = StepMetrics.from_dict(metrics.step_metrics(rec.t, rec.y, p_goal, wheels, band, band_mode, y_ref=rec.y_ref))
    err = rec.y_ref - rec.y
    moving = rec.t < travel_time
    if moving.sum() < 2:
        moving = np.ones(rec.t.size, dtype=bool)
    at_limit = np.abs(wheels) >= tau_limit * (1.0 - 1e-9)
    lateral = getattr(plant, "lateral_slip_velocity", None)  # a differential drive; else the omni's rollers

    def slip_of(q: np.ndarray, v: np.ndarray) -> float:
        return float(lateral(q, v)) if lateral is not None else float(np.abs(plant.roller_residuals(q, v)).max())  # type: ignore[union-attr]

    slip = [slip_of(q, plant.velocity(q, w)) for q, w in zip(rec.q, rec.w, strict=True)]
    return BaseMetrics(
        step,
        max_tracking_error=np.abs(err).max(axis=0).tolist(),
        max_tracking_distance=float(np.linalg.norm(err, axis=1).max()),
        tracking_settling_time=tracking_settling(rec.t[moving], err[moving], band, band_mode),
        tau_limit=float(tau_limit),
        time_at_tau_limit=at_limit.mean(axis=0).tolist(),
        within_tau_limit=bool(np.abs(wheels).max() <= tau_limit * (1.0 + 1e-9)),
        max_lateral_slip=float(np.abs(slip).max()),
    )


def base_completion(task: BaseTask, rec: Recording) -> Completion:
    """Done: the reference has finished by the end of the run and C ends within the settling band of p_goal."""
    from mmpc.app.tasks.joint import band_text

    t_end, ref_end = float(rec.t[-1]), float(task.reference.duration)
    if t_end < ref_end - 0.5 * task.settings.dt:
        return Completion(False, f"the reference ends at t = {ref_end:g} s, after the run (t = {t_end:g} s)")
    inside = metrics.within_band_at_end(rec.y, task.p_goal, task.band, task.band_mode)
    if all(inside):
        return Completion(True)
    err = task.p_goal - rec.y[-1]
    return Completion(
        False,
        f"C is not within the band ({band_text(task.band, task.band_mode, 'm')}) of p_goal at t = {t_end:g} s "
        f"(error {np.round(err, 6).tolist()} m)",
    )


def n_wheels(base: MobileBase) -> int:
    """The number of wheel torques at the head of tau: the actuators that are not the other joints."""
    return base.nu - (base.n_eta - base.n_drive)


def _wheel_limit(settings: SimSettings, wheels: int = 2) -> float:
    if settings.tau_limit is None:
        return THESIS_TAU_LIMIT
    lim = np.atleast_1d(np.asarray(settings.tau_limit, dtype=float))
    return float(lim[:wheels].min())


def _base_kinds() -> str:
    from mmpc.app.registry import CONTROLLERS

    return ", ".join(c.name for c in CONTROLLERS if c.base is not None)


def build_base_controller(task: BaseTask, section: ControllerSection | None = None) -> BuiltController[BaseController]:
    """The controller of ``section`` (default ``[controller]``) for the base task, from the registry."""
    section = task.spec.controller if section is None else section
    builder = section.registration.base
    if builder is None:
        raise task.spec.error(
            section.section, "kind", f"'{section.kind}' is not available for a base task (use {_base_kinds()})"
        )
    return builder(task, section.config)


def controller_io(task: BaseTask, controller: Any) -> IOLinearization:
    """The controller's I/O linearization (``io``), or the task's at ``[controller] offset`` (a custom controller
    without one)."""
    io = getattr(controller, "io", None)
    return io if isinstance(io, IOLinearization) else task.io_linearization()


def with_state_outputs(rec: Recording, io: IOLinearization, reference: Reference, extra: Any = None) -> Recording:
    """``rec`` with y = C (from the state, through ``io``) and y_ref = C's reference when the controller recorded
    neither (a custom controller): the task's metrics are C's. ``extra``: (y columns, y_ref columns) appended."""
    if rec.y.shape[1] and rec.y_ref.shape == rec.y.shape:
        return rec
    y = np.array([io.output(q) for q in rec.q]).reshape(len(rec), 2)
    y_ref = np.asarray(reference.sample_many(rec.t).pos, dtype=float).reshape(len(rec), 2)
    if extra is not None:
        y, y_ref = np.column_stack([y, extra[0]]), np.column_stack([y_ref, extra[1]])
    return dataclasses.replace(rec, y=y, y_ref=y_ref)


def simulate_base(task: BaseTask, controller: Any, progress: bool = False, plant: Any = None) -> Recording:
    """The closed loop of a base task: at rest, heading theta0, C at p_start; on ``plant`` (default: the base on
    the ``[plant] engine``)."""
    q0, eta0 = initial_state(controller_io(task, controller), task.p_start, task.theta0)
    meta = {**metadata(task.spec, task.robot), "outputs": ["x_c", "y_c"], "output_units": ["m", "m"]}
    plant = base_plant(task.spec, task.plant) if plant is None else plant
    return simulate(plant, controller, q0, eta0, task.settings, metadata=meta, progress=progress)


def run_base(spec: Spec, progress: bool = False) -> RunResult:
    """Run a ``kind = "base"`` spec; the summary has the shape of the joint task's (robot, controller, metrics, task).

    ``RunResult.extras`` (for figures): ``p_start``, ``p_goal`` (2,) [m]; ``reference`` (the Reference object);
    ``t`` (N,) [s]; ``path`` and ``path_ref`` (N, 2) [m], C and its reference; ``tracking_error`` (N, 2) [m];
    ``axle_path`` (N, 2) [m], the axle midpoint A; ``heading`` (N,) [rad]; ``wheel_tau`` (N, 2) [N m],
    [tau_R, tau_L]; ``a_cmd`` (N, 2) [m/s²]; ``tau_limit`` [N m]; ``offset`` (2,) [m].
    """
    task = base_task(spec)
    built = build_base_controller(task)
    controller, report = built.controller, built.report
    plant = base_plant(spec, task.plant)
    rec = simulate_base(task, controller, progress, plant)
    rec = with_state_outputs(rec, controller_io(task, controller), task.reference)
    limit = _wheel_limit(task.settings, n_wheels(task.plant))
    m = base_metrics(rec, task.plant, task.p_goal, limit, task.band, task.band_mode, task.reference.duration)
    m = with_limit_excess(m, task.robot, task.plant, rec)
    io = controller_io(task, controller)
    offset = [io.x_ca, io.y_ca]
    head = {"robot": rec.metadata["robot"], "controller": {**report.as_dict(), "offset": offset}}
    head.update(controller_summaries(controller))  # fl-cmpc's QP counters
    tail = {
        "task": {
            "kind": "base",
            "p_start": task.p_start.tolist(),
            "p_goal": task.p_goal.tolist(),
            "reference": spec.task.reference,
            "reference_duration": task.reference.duration,
            "theta0": task.theta0,
        },
    }
    base = task.base
    extras = {
        "p_start": task.p_start,
        "p_goal": task.p_goal,
        "reference": task.reference,
        "t": rec.t,
        "path": rec.y,
        "path_ref": rec.y_ref,
        "tracking_error": rec.y_ref - rec.y,
        "axle_path": np.array([base.axle_midpoint(q) for q in rec.q])  # the omni base's origin O
        if hasattr(base, "axle_midpoint")
        else rec.q[:, :2].copy(),
        "heading": rec.q[:, base.geometry.yaw_q_index].copy(),
        "wheel_tau": rec.tau[:, : n_wheels(base)].copy(),
        "a_cmd": rec.a_cmd,
        "tau_limit": limit,
        "offset": np.array(offset),
    }
    return with_plant_report(spec, RunResult(rec, task.robot, m, head, tail, extras, base_completion(task, rec)), plant)


TASKS.register(
    TaskKind("base", BaseTaskConfig, "a mobile base (differential drive or omni) tracks a path of C", run_base)
)
