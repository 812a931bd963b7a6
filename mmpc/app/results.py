"""Typed results of a run: :class:`RunResult` (recording, robot, typed metrics, the controller's report) and the
metrics dataclasses. JSON only at the CLI edge: ``as_dict()`` / ``RunResult.summary`` give today's keys."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from mmpc.robot import Robot
from mmpc.sim import Recording

__all__ = [
    "BaseMetrics",
    "Completion",
    "Metrics",
    "MobileManipulatorMetrics",
    "RunResult",
    "StepMetrics",
    "controller_summaries",
]

#: The reports a controller may offer after a run (a method returning a JSON-ready dict), by their key in the
#: run's summary: an adaptive law's estimates (fl-adaptive), a constrained MPC's QP counters (fl-cmpc).
SUMMARY_METHODS = {"adaptation": "adaptation_summary", "solver": "solver_summary"}


def controller_summaries(controller: object) -> dict[str, Any]:
    """The after-run reports ``controller`` offers (:data:`SUMMARY_METHODS`), for the head of the run's summary."""
    out = {}
    for name, method in SUMMARY_METHODS.items():
        fn = getattr(controller, method, None)
        if callable(fn):
            out[name] = fn()
    return out


@dataclass(frozen=True)
class StepMetrics:
    """:func:`mmpc.metrics.step_metrics`, typed (per output: lists; ``tracking_rms`` None without a reference)."""

    settling_time: list[float | None]
    overshoot: list[float | None]
    overshoot_abs: list[float]
    tau_min: list[float]
    tau_max: list[float]
    max_abs_tau: float
    energy: float
    final_error: list[float]
    band: float
    band_mode: str
    tracking_rms: list[float] | None = None
    #: The actuators over their URDF effort limit ({joint, max_abs_tau, limit} each), None when all stay within.
    exceeds_effort_limits: tuple[Any, ...] | None = None
    #: max |v| per joint (Pinocchio's v, nv values) over the run [rad/s or m/s]; None where not computed
    max_abs_v: list[float] | None = None
    #: The joints over their URDF speed limit ({joint, max_abs_v, limit} each), None when all stay within.
    exceeds_velocity_limits: tuple[Any, ...] | None = None
    overshoot_note: str | None = None  # why an overshoot is None (a negligible step), mmpc.metrics
    settling_note: str | None = None

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> StepMetrics:
        """The metrics of :func:`mmpc.metrics.step_metrics` (its dict keys are these fields)."""
        return cls(
            settling_time=d["settling_time"],
            overshoot=d["overshoot"],
            overshoot_abs=d["overshoot_abs"],
            tau_min=d["tau_min"],
            tau_max=d["tau_max"],
            max_abs_tau=d["max_abs_tau"],
            energy=d["energy"],
            final_error=d["final_error"],
            band=d["band"],
            band_mode=d["band_mode"],
            tracking_rms=d.get("tracking_rms"),
            overshoot_note=d.get("overshoot_note"),
            settling_note=d.get("settling_note"),
        )

    def as_dict(self) -> dict[str, Any]:
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        if self.tracking_rms is None:
            del out["tracking_rms"]
        if self.exceeds_effort_limits is not None:
            out["exceeds_effort_limits"] = [e.as_dict() for e in self.exceeds_effort_limits]
        if self.max_abs_v is None:
            del out["max_abs_v"], out["exceeds_velocity_limits"]
        elif self.exceeds_velocity_limits is not None:
            out["exceeds_velocity_limits"] = [e.as_dict() for e in self.exceeds_velocity_limits]
        return out


@dataclass(frozen=True)
class BaseMetrics:
    """A base run: the step metrics of C towards p_goal, and the tracking, torque and slip figures."""

    step: StepMetrics
    max_tracking_error: list[float]
    max_tracking_distance: float
    tracking_settling_time: list[float | None]
    tau_limit: float
    time_at_tau_limit: list[float]
    within_tau_limit: bool
    max_lateral_slip: float

    def as_dict(self) -> dict[str, Any]:
        return _with_step(self)


@dataclass(frozen=True)
class MobileManipulatorMetrics:
    """A mobile-manipulator run: the step metrics of (C, arm joints), and the task's figures."""

    step: StepMetrics
    ee_final_error: float
    base_final_error: float
    base_tracking_rms: list[float]
    wheel_max_abs_tau: float
    arm_max_abs_tau: float
    ee_tolerance: float
    switch_time: float | None
    task_time: float | None
    #: The ZMP's smallest signed distance to the support polygon along the run [m] (negative: the planar plant asked
    #: the ground to pull, a real base would tip; mmpc.support), when it was last smallest [s], the first time it
    #: was negative [s], and the largest |f_xy| / f_z the motion needed; None for a base without a polygon.
    min_support_margin: float | None = None
    t_min_support_margin: float | None = None
    t_support_margin_negative: float | None = None
    max_friction_needed: float | None = None

    def as_dict(self) -> dict[str, Any]:
        return _with_step(self)


def _with_step(m: BaseMetrics | MobileManipulatorMetrics) -> dict[str, Any]:
    """The step metrics' keys, then the task's own (one flat dict: the keys ``mmpc run --json`` prints)."""
    out = m.step.as_dict()
    out.update({f.name: getattr(m, f.name) for f in dataclasses.fields(m) if f.name != "step"})
    return out


@dataclass(frozen=True)
class Completion:
    """Whether the task was done at the end of the run (``metrics.done``) and, when not, why
    (``metrics.done_reason``): each task kind's runner states its criterion."""

    done: bool
    reason: str | None = None

    def as_dict(self) -> dict[str, Any]:
        return {"done": self.done, "done_reason": None if self.done else self.reason}


#: The metrics of a run, one dataclass per task kind.
Metrics = StepMetrics | BaseMetrics | MobileManipulatorMetrics


@dataclass(frozen=True)
class RunResult:
    """A run: its recording, the robot it ran on, typed metrics, and the parts of the summary.

    ``summary`` is the JSON-ready dict ``mmpc run --json`` prints (``head``, then ``metrics``, then ``tail``);
    ``extras`` the plot and render inputs (plans, markers, ...); ``completion`` adds ``done`` and
    ``done_reason`` to the metrics.
    """

    recording: Recording
    robot: Robot
    metrics: Metrics
    head: Mapping[str, Any]
    tail: Mapping[str, Any]
    extras: dict[str, Any] = field(default_factory=dict)
    completion: Completion | None = None
    #: Metrics every task adds after its run (the clearance: mmpc.app.scene_run), JSON-ready.
    extra_metrics: Mapping[str, Any] = field(default_factory=dict)

    @property
    def summary(self) -> dict[str, Any]:
        metrics = self.metrics.as_dict()
        metrics.update(self.extra_metrics)
        if self.completion is not None:
            metrics.update(self.completion.as_dict())
        return {**self.head, "metrics": metrics, **self.tail}

    def as_dict(self) -> dict[str, Any]:
        return self.summary
