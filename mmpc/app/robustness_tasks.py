"""Monte-Carlo robustness of a base or mobile-manipulator spec (``mmpc robustness`` on those task kinds).

Every sample i (``numpy.random.SeedSequence(seed, spawn_key=(i,))``, shared by every controller: a paired
comparison) draws a plant the controllers do not know, expressed as the spec's ``[plant]`` section:

* the base's bodies (chassis and wheels: every body that is not an arm joint's) mass and inertia × U(0.8, 1.2),
  one factor for the whole base (``plant.inertia_scale``);
* a mobile manipulator's arm carries an unknown payload U(0, 2) kg at the end effector (``plant.payload``);
* encoder noise N(0, 1e-3) on q (seeded per sample) and one control period of actuation delay, as the joint
  study (:mod:`mmpc.app.robustness`); a spec's ``sim.noise_std`` / ``sim.delay_steps`` replace them.

Success: a mobile manipulator's end effector within ``ee_tolerance`` (5 mm) of the target N at the end; a base
task done (its ``metrics.done``: C within the band of its goal at the end). The controllers compared: the
spec's, and, when it uses the model-error kinds (``fl-dob`` arm, ``fl-mpci`` base), the thesis's laws they build
on (the same gains without the observer / the integral).
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mmpc.app.experiment import run_spec
from mmpc.app.results import MobileManipulatorMetrics
from mmpc.app.robustness import collect_samples, wilson_interval
from mmpc.app.spec import Spec, validate
from mmpc.errors import DivergenceError, ParameterError

__all__ = [
    "TaskCandidate",
    "TaskOutcome",
    "TaskPerturbation",
    "TaskSample",
    "TaskStudy",
    "TaskStudyConfig",
    "TaskSummary",
    "draw_task_perturbation",
    "run_task_study",
    "task_candidates",
    "task_sample",
    "task_study_json",
]


@dataclass(frozen=True)
class TaskStudyConfig:
    """Base mass factor U(1 ± base_mass_error), arm payload U(0, payload_max) [kg], encoder noise [rad], delay
    [control periods], and the mobile manipulator's success tolerance on the end effector [m]."""

    base_mass_error: float = 0.2
    payload_max: float = 2.0
    noise_std: float = 1e-3
    delay_steps: int = 1
    ee_tolerance: float = 0.005

    def __post_init__(self) -> None:
        if not (math.isfinite(self.base_mass_error) and 0.0 <= self.base_mass_error < 1.0):
            raise ParameterError(f"base_mass_error = {self.base_mass_error!r} must be in [0, 1)")
        if not (math.isfinite(self.payload_max) and self.payload_max >= 0.0):
            raise ParameterError(f"payload_max = {self.payload_max!r} [kg] must be >= 0")
        if not (math.isfinite(self.ee_tolerance) and self.ee_tolerance > 0.0):
            raise ParameterError(f"ee_tolerance = {self.ee_tolerance!r} [m] must be > 0")


@dataclass(frozen=True)
class TaskPerturbation:
    """Sample ``index``: the base's mass factor, the arm's payload [kg] (0 on a bare base), the noise's seed."""

    index: int
    base_scale: float
    payload: float
    noise_seed: int


def draw_task_perturbation(seed: int, index: int, config: TaskStudyConfig, arm: bool) -> TaskPerturbation:
    """Sample ``index`` of the study seeded ``seed`` (a function of (seed, index) only)."""
    if isinstance(seed, bool) or not (isinstance(seed, int) and seed >= 0):
        raise ParameterError(f"--seed = {seed!r} must be an integer >= 0")
    plant_ss, noise_ss = np.random.SeedSequence(seed, spawn_key=(index,)).spawn(2)
    rng = np.random.default_rng(plant_ss)
    scale = float(rng.uniform(1.0 - config.base_mass_error, 1.0 + config.base_mass_error))
    payload = float(rng.uniform(0.0, config.payload_max)) if arm else 0.0
    return TaskPerturbation(index, scale, payload, int(noise_ss.generate_state(1, np.uint32)[0]))  # a spec integer


@dataclass(frozen=True)
class TaskCandidate:
    """One controller of the comparison: its label, how it was chosen, and the spec's tables with it."""

    label: str
    how: str
    sections: dict[str, dict[str, Any]]


def _thesis_of(sections: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]] | None:
    """The tables with fl-dob → fl-mpc (observer dropped) and fl-mpci → fl-mpc (sigma = 0: its h, rho); None when
    the spec uses neither."""
    out = copy.deepcopy(sections)
    changed = False
    arm = out.get("controller", {})
    if arm.get("kind") == "fl-dob":
        arm["kind"] = "fl-mpc"
        arm.pop("observer_gain", None)
        changed = True
    base = out.get("base_controller", {})
    if base.get("kind") == "fl-mpci":
        base["kind"] = "fl-mpc"
        base["cost"] = "velocity"
        base.pop("sigma", None)
        base.pop("integral_band", None)
        changed = True
    return out if changed else None


def task_candidates(spec: Spec) -> list[TaskCandidate]:
    """The spec's controller, then the thesis's laws it builds on (when it uses fl-dob / fl-mpci)."""
    out = [TaskCandidate(f"{spec.controller.kind} (spec)", "the spec's controllers", copy.deepcopy(spec.sections))]
    thesis = _thesis_of(spec.sections)
    if thesis is not None:
        how = "the spec's gains without the arm's observer (fl-dob) and the base's integral (fl-mpci: sigma = 0)"
        out.append(TaskCandidate("thesis laws", how, thesis))
    return out


@dataclass(frozen=True)
class TaskOutcome:
    """One controller on one sample; ``error``: the end effector's distance to N [m] (mobile manipulator) or
    C's to its goal (base) at the end."""

    label: str
    success: bool
    diverged: bool
    error: float
    max_abs_tau: float


@dataclass(frozen=True)
class TaskSample:
    perturbation: TaskPerturbation
    outcomes: tuple[TaskOutcome, ...]


def _base_bodies(spec: Spec) -> tuple[int, list[bool]]:
    """(number of bodies, whether each is the base's) of the spec's robot."""
    from mmpc.app.build import build_robot, wheel_joint_names
    from mmpc.base import DiffDriveModel

    robot = build_robot(spec, load_visuals=spec.task_kind == "mobile_manipulator")
    model = robot.model
    if spec.task_kind != "mobile_manipulator":
        return model.njoints - 1, [True] * (model.njoints - 1)
    plant = DiffDriveModel(robot, spec.robot.wheel_radius, **wheel_joint_names(spec))
    arm = set(plant.geometry.other_v_index)
    return model.njoints - 1, [model.idx_vs[j] not in arm for j in range(1, model.njoints)]


_BODIES: dict[str, tuple[int, list[bool]]] = {}


def _run(spec: Spec, cand: TaskCandidate, p: TaskPerturbation | None, config: TaskStudyConfig) -> TaskOutcome:
    data = copy.deepcopy(cand.sections)
    mm = spec.task_kind == "mobile_manipulator"
    if p is not None:
        key = str(spec.path)
        if key not in _BODIES:
            _BODIES[key] = _base_bodies(spec)
        _, is_base = _BODIES[key]
        data["plant"] = {"inertia_scale": [p.base_scale if b else 1.0 for b in is_base]}
        if mm:
            data["plant"]["payload"] = p.payload
        sim = data.setdefault("sim", {})
        sim.setdefault("noise_std", config.noise_std)
        sim.setdefault("delay_steps", config.delay_steps)
        sim["noise_seed"] = p.noise_seed
    s = validate(spec.path, data)
    try:
        res = run_spec(s)
    except DivergenceError:
        return TaskOutcome(cand.label, False, True, math.inf, math.inf)
    m = res.metrics
    tau = float(np.abs(res.recording.tau).max())
    if isinstance(m, MobileManipulatorMetrics):
        err = float(m.ee_final_error)
        return TaskOutcome(cand.label, err <= config.ee_tolerance, False, err, tau)
    y_end, y_goal = res.recording.y[-1], res.recording.y_ref[-1]
    done = res.completion is not None and res.completion.done
    return TaskOutcome(cand.label, done, False, float(np.linalg.norm(y_end - y_goal)), tau)


def task_sample(spec: Spec, seed: int, index: int, config: TaskStudyConfig | None = None) -> TaskSample:
    """Sample ``index`` of the study seeded ``seed`` for every controller of :func:`task_candidates`."""
    config = config or TaskStudyConfig()
    p = draw_task_perturbation(seed, index, config, spec.task_kind == "mobile_manipulator")
    return TaskSample(p, tuple(_run(spec, c, p, config) for c in task_candidates(spec)))


@dataclass(frozen=True)
class TaskSummary:
    """One row: success rate with its 95 % Wilson interval, the final error and max |τ| (median, worst), and
    the nominal run's (the spec unperturbed)."""

    label: str
    how: str
    samples: int
    success_rate: float
    success_ci95: tuple[float, float]
    diverged: int
    error_median: float
    error_worst: float
    max_abs_tau_median: float
    max_abs_tau_worst: float
    nominal_error: float
    nominal_max_abs_tau: float


@dataclass(frozen=True)
class TaskStudy:
    spec: str
    task_kind: str
    seed: int
    samples: int
    config: TaskStudyConfig
    controllers: tuple[TaskSummary, ...]
    results: tuple[TaskSample, ...]


def run_task_study(
    spec: Spec,
    samples: int,
    seed: int = 0,
    config: TaskStudyConfig | None = None,
    jobs: int | None = None,
    checkpoint: str | Path | None = None,
) -> TaskStudy:
    """Samples 0 .. samples − 1 (over ``jobs`` joblib processes; default all cores when samples >= 4);
    ``checkpoint``: a file keeping the finished samples, resumed from when it exists (as the joint study's)."""
    if isinstance(samples, bool) or not (isinstance(samples, int) and samples >= 1):
        raise ParameterError(f"--samples = {samples!r} must be an integer >= 1")
    if spec.sections.get("plant"):
        raise spec.error("plant", None, "mmpc robustness draws the plant itself: remove the [plant] section")
    config = config or TaskStudyConfig()
    draw_task_perturbation(seed, 0, config, False)  # checks the seed before anything runs
    cands = task_candidates(spec)
    nominal = [_run(spec, c, None, config) for c in cands]
    jobs = (-1 if samples >= 4 else 1) if jobs is None else jobs
    key = json.dumps([spec.sections, seed, dataclasses.asdict(config), spec.task_kind], sort_keys=True, default=str)
    results = collect_samples(lambda i: task_sample(spec, seed, i, config), samples, jobs, checkpoint, key)
    rows = []
    for j, c in enumerate(cands):
        col = [r.outcomes[j] for r in results]
        k = sum(o.success for o in col)
        err, tau = [o.error for o in col], [o.max_abs_tau for o in col]
        rows.append(
            TaskSummary(
                *(c.label, c.how, samples, k / samples, wilson_interval(k, samples), sum(o.diverged for o in col)),
                *(float(np.median(err)), float(np.max(err)), float(np.median(tau)), float(np.max(tau))),
                *(nominal[j].error, nominal[j].max_abs_tau),
            )
        )
    return TaskStudy(str(spec.path), spec.task_kind, seed, samples, config, tuple(rows), tuple(results))


def task_study_json(study: TaskStudy) -> dict[str, Any]:
    """The JSON object of ``mmpc robustness --json`` for a base or mobile-manipulator spec."""
    from mmpc.app.jsonio import jsonable

    out = dataclasses.asdict(study)
    return dict(jsonable(out))
