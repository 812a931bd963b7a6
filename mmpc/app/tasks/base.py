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
* ``max_lateral_slip`` [m/s]: max |lateral velocity of A| (eq. 3.3), round-off on the constrained plant.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from mmpc import metrics
from mmpc.app.build import LawReport, build_io_linearization, build_law, build_plant_robot, build_robot, build_settings
from mmpc.app.cmpc_build import build_base_constrained
from mmpc.app.experiment import RUNNERS, Result, metadata
from mmpc.app.spec import Spec, vector
from mmpc.base import DiffDriveModel
from mmpc.control.base_tracking import IOTracking
from mmpc.control.io_linearization import IOLinearization
from mmpc.errors import MmpcError, SpecError
from mmpc.plan.trajectory import JointSetpoint, Reference, RuckigLine, StraightLine
from mmpc.sim import Recording, SimSettings, simulate

__all__ = ["THESIS_TAU_LIMIT", "base_metrics", "base_reference", "initial_state", "run_base"]

#: Wheel torque limit of the thesis's tuning, |tau_i| <= 150 N m (eq. 3.47).
THESIS_TAU_LIMIT = 150.0
#: Outer-law kinds that are "I/O linearization + a PD-form law on (x_c, y_c)".
_KINDS = ("fl-mpc", "fl-lq", "fl-pd")


def _point(spec: Spec, key: str) -> np.ndarray:
    if key not in spec.section("task"):
        raise spec.error("task", key, "missing (a base task needs p_start and p_goal, [x, y] of C in m)")
    return np.asarray(vector(spec, "task", key, 2))


def _scalar(spec: Spec, key: str) -> float:
    task = spec.section("task")
    if key not in task:
        raise spec.error("task", key, "missing (a ruckig reference needs v_max, a_max, j_max)")
    if isinstance(task[key], list):
        raise spec.error("task", key, "must be one number for a base task (a limit along the line)")
    return float(task[key])


def base_reference(spec: Spec, p_start: np.ndarray, p_goal: np.ndarray) -> Reference:
    """C's reference from ``[task] reference`` (``line`` by default, ``ruckig`` or ``step``)."""
    task = spec.section("task")
    kind = task.get("reference", "line")
    try:
        if kind == "line":
            if "travel_time" not in task:
                raise spec.error("task", "travel_time", "missing (the time to travel the line, s)")
            return StraightLine(p_start, p_goal, task["travel_time"])
        if kind == "ruckig":
            return RuckigLine(
                p_start,
                p_goal,
                _scalar(spec, "v_max"),
                _scalar(spec, "a_max"),
                _scalar(spec, "j_max"),
                min_duration=task.get("travel_time"),
            )
        return JointSetpoint(p_goal)
    except SpecError:
        raise
    except MmpcError as exc:
        raise SpecError(f"{spec.where('task')}: {exc}") from None


def initial_state(io: IOLinearization, p_start: np.ndarray, theta0: float) -> tuple[np.ndarray, np.ndarray]:
    """(q0, eta0): at rest, heading ``theta0`` [rad], C at ``p_start`` [m], other joints neutral."""
    base = io.base
    q0 = pin.neutral(base.model)
    q0[:2] = io.base_origin(p_start, theta0)
    q0[base.geometry.yaw_q_index] = theta0
    return q0, np.zeros(base.n_eta)


def _tracking_settling(t: np.ndarray, err: np.ndarray, band: float, band_mode: str) -> list[float | None]:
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
    plant: DiffDriveModel,
    p_goal: np.ndarray,
    tau_limit: float,
    band: float = 0.05,
    band_mode: metrics.BandMode = "relative",
    travel_time: float = 0.0,
) -> dict[str, Any]:
    """The JSON-ready metrics of a base run (see the module docstring; keys are public).

    Args:
        rec: the recording (y, y_ref of C; tau = [tau_R, tau_L, ...]).
        plant: the base model the run was simulated on (for the lateral slip).
        p_goal: the end point of C [m].
        tau_limit: the wheel torque limit to report against [N m].
        band, band_mode: settling band (``[metrics]``).
        travel_time: the reference's duration [s]; the tracking settling time is measured before it (0: the
            whole run).
    """
    wheels = rec.tau[:, :2]
    out = metrics.step_metrics(rec.t, rec.y, p_goal, wheels, band, band_mode, y_ref=rec.y_ref)
    err = rec.y_ref - rec.y
    out["max_tracking_error"] = np.abs(err).max(axis=0).tolist()
    out["max_tracking_distance"] = float(np.linalg.norm(err, axis=1).max())
    moving = rec.t < travel_time
    if moving.sum() < 2:
        moving = np.ones(rec.t.size, dtype=bool)
    out["tracking_settling_time"] = _tracking_settling(rec.t[moving], err[moving], band, band_mode)
    at_limit = np.abs(wheels) >= tau_limit * (1.0 - 1e-9)
    out["tau_limit"] = float(tau_limit)
    out["time_at_tau_limit"] = at_limit.mean(axis=0).tolist()
    out["within_tau_limit"] = bool(np.abs(wheels).max() <= tau_limit * (1.0 + 1e-9))
    slip = [plant.lateral_slip_velocity(q, plant.velocity(q, w)) for q, w in zip(rec.q, rec.w, strict=True)]
    out["max_lateral_slip"] = float(np.abs(slip).max())
    return out


def _wheel_limit(settings: SimSettings) -> float:
    if settings.tau_limit is None:
        return THESIS_TAU_LIMIT
    lim = np.atleast_1d(np.asarray(settings.tau_limit, dtype=float))
    return float(lim[:2].min())


def build_base_controller(spec: Spec, base: DiffDriveModel, reference: Reference) -> tuple[IOTracking, LawReport]:
    """``[controller]``: the outer law (``fl-mpc``, ``fl-lq``, ``fl-pd``) on C at ``offset`` = [x_c^a, y_c^a]."""
    c = spec.section("controller")
    if c["kind"] == "fl-cmpc":
        return build_base_constrained(spec, base, reference)
    if c["kind"] not in _KINDS:
        raise spec.error(
            "controller", "kind", f"'{c['kind']}' is not available for a base task (use {', '.join(_KINDS)})"
        )
    io = build_io_linearization(spec, base)
    law, report = build_law(spec, "controller", 2)
    return IOTracking(io, law, reference), report


def run_base(spec: Spec, progress: bool = False) -> Result:
    """Run a ``kind = "base"`` spec; the summary has the shape of ``run_joint``'s (robot, controller, metrics, task).

    ``Result.extras`` (for figures): ``p_start``, ``p_goal`` (2,) [m]; ``reference`` (the Reference object);
    ``t`` (N,) [s]; ``path`` and ``path_ref`` (N, 2) [m], C and its reference; ``tracking_error`` (N, 2) [m];
    ``axle_path`` (N, 2) [m], the axle midpoint A; ``heading`` (N,) [rad]; ``wheel_tau`` (N, 2) [N m],
    [tau_R, tau_L]; ``a_cmd`` (N, 2) [m/s²]; ``tau_limit`` [N m]; ``offset`` (2,) [m].
    """
    robot = build_robot(spec, load_visuals=True)  # R is the radius of the wheels' cylinder visuals
    radius = spec.section("robot").get("wheel_radius")
    base = DiffDriveModel(robot, radius)
    plant = DiffDriveModel(build_plant_robot(spec, robot), radius)
    task = spec.section("task")
    p_start, p_goal = _point(spec, "p_start"), _point(spec, "p_goal")
    delta = p_goal - p_start
    theta0 = float(task["theta0"]) if "theta0" in task else (math.atan2(delta[1], delta[0]) if delta.any() else 0.0)
    reference = base_reference(spec, p_start, p_goal)
    controller, report = build_base_controller(spec, base, reference)
    q0, eta0 = initial_state(controller.io, p_start, theta0)
    settings = build_settings(spec, plant.nu)
    meta = {**metadata(spec, robot), "outputs": ["x_c", "y_c"], "output_units": ["m", "m"]}
    rec = simulate(plant, controller, q0, eta0, settings, metadata=meta, progress=progress)
    m = spec.section("metrics")
    limit = _wheel_limit(settings)
    summary_metrics = base_metrics(
        rec, plant, p_goal, limit, m.get("band", 0.05), m.get("band_mode", "relative"), reference.duration
    )
    offset = [controller.io.x_ca, controller.io.y_ca]
    summary = {
        "robot": rec.metadata["robot"],
        "controller": {**report.as_dict(), "offset": offset},
        "metrics": summary_metrics,
        "task": {
            "kind": "base",
            "p_start": p_start.tolist(),
            "p_goal": p_goal.tolist(),
            "reference": task.get("reference", "line"),
            "reference_duration": reference.duration,
            "theta0": theta0,
        },
    }
    extras = {
        "p_start": p_start,
        "p_goal": p_goal,
        "reference": reference,
        "t": rec.t,
        "path": rec.y,
        "path_ref": rec.y_ref,
        "tracking_error": rec.y_ref - rec.y,
        "axle_path": np.array([base.axle_midpoint(q) for q in rec.q]),
        "heading": rec.q[:, base.geometry.yaw_q_index].copy(),
        "wheel_tau": rec.tau[:, :2].copy(),
        "a_cmd": rec.a_cmd,
        "tau_limit": limit,
        "offset": np.array(offset),
    }
    return Result(rec, summary, robot, extras)


RUNNERS["base"] = run_base
