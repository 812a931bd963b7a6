"""One sample of a robustness study: the perturbation of sample i (a function of (seed, i) only), the torque
limits, and every comparable controller's closed loop on the perturbed plant (:func:`robustness_sample`).

See :mod:`mmpc.app.robustness` for the study and docs/robustness.md for the perturbations.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass

import numpy as np

from mmpc import metrics
from mmpc.app.comparables import Candidate, comparables
from mmpc.app.spec import Spec, vector
from mmpc.app.tasks.joint import JointTask, build_controller, joint_task
from mmpc.errors import DivergenceError, ParameterError
from mmpc.robot import Robot
from mmpc.sim import ArmPlant, Recording, simulate

__all__ = [
    "Limits",
    "Outcome",
    "Perturbation",
    "SampleResult",
    "SampleTask",
    "StudyConfig",
    "draw_perturbation",
    "limits_of",
    "payload_error",
    "plant_of",
    "robustness_sample",
    "sample_task",
    "steady_error",
]


@dataclass(frozen=True)
class StudyConfig:
    """The perturbations: mass/inertia factor U(1 ± mass_error) per body, payload U(0, payload_max) [kg],
    encoder noise ``noise_std`` [rad], actuation delay ``delay_steps`` [control periods]."""

    mass_error: float = 0.2
    payload_max: float = 1.0
    noise_std: float = 1e-3
    delay_steps: int = 1

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mass_error) and 0.0 <= self.mass_error < 1.0):
            raise ParameterError(f"mass_error = {self.mass_error!r} must be in [0, 1)")
        if not (math.isfinite(self.payload_max) and self.payload_max >= 0.0):
            raise ParameterError(f"payload_max = {self.payload_max!r} [kg] must be >= 0")
        if not (math.isfinite(self.noise_std) and self.noise_std >= 0.0):
            raise ParameterError(f"noise_std = {self.noise_std!r} [rad] must be >= 0")
        if not (isinstance(self.delay_steps, int) and self.delay_steps >= 0):
            raise ParameterError(f"delay_steps = {self.delay_steps!r} must be an integer >= 0")

    def for_spec(self, spec: Spec) -> StudyConfig:
        """The spec's ``sim.noise_std`` / ``sim.delay_steps``, when it sets them, replace the defaults."""
        sim = spec.sim
        noise = float(self.noise_std if sim.noise_std is None else sim.noise_std)
        delay = int(self.delay_steps if sim.delay_steps is None else sim.delay_steps)
        return dataclasses.replace(self, noise_std=noise, delay_steps=delay)


@dataclass(frozen=True)
class Perturbation:
    """The plant and sensor of sample ``index``: scale per body, payload [kg], seed of the encoder noise."""

    index: int
    inertia_scale: tuple[float, ...]
    payload: float
    noise_seed: int


def draw_perturbation(seed: int, index: int, n_bodies: int, config: StudyConfig | None = None) -> Perturbation:
    """Sample ``index`` of the study seeded ``seed``: a function of (seed, index) only."""
    config = config or StudyConfig()
    if isinstance(seed, bool) or not (isinstance(seed, int) and seed >= 0):
        raise ParameterError(f"--seed = {seed!r} must be an integer >= 0")
    if isinstance(index, bool) or not (isinstance(index, int) and index >= 0):
        raise ParameterError(f"sample index = {index!r} must be an integer >= 0")
    plant_ss, noise_ss = np.random.SeedSequence(seed, spawn_key=(index,)).spawn(2)
    rng = np.random.default_rng(plant_ss)
    scale = rng.uniform(1.0 - config.mass_error, 1.0 + config.mass_error, n_bodies)
    payload = float(rng.uniform(0.0, config.payload_max))
    return Perturbation(index, tuple(scale.tolist()), payload, int(noise_ss.generate_state(1, np.uint64)[0]))


def plant_of(robot: Robot, p: Perturbation) -> Robot:
    """The perturbed plant: bodies scaled, then the payload at the end effector (not scaled)."""
    return robot.with_scaled_inertias(np.asarray(p.inertia_scale)).with_payload(p.payload)


@dataclass(frozen=True)
class Limits:
    """Torque limits [N m] per joint and where they come from; ``enforced``: the simulator saturates at them."""

    values: tuple[float, ...]
    source: str
    enforced: bool


def limits_of(spec: Spec, robot: Robot) -> Limits:
    """``sim.tau_limit`` when the spec sets it (enforced by saturation), else the URDF effort limits (reported)."""
    if spec.sim.tau_limit is not None:
        values = vector(spec, "sim", "tau_limit", robot.nv, spec.sim.tau_limit)
        return Limits(tuple(values), "sim.tau_limit (saturated)", True)
    effort = np.asarray(robot.model.effortLimit, dtype=float)
    if not np.all(np.isfinite(effort) & (effort > 0)):
        raise spec.error("sim", "tau_limit", f"missing, and the URDF has no usable effort limits {effort.tolist()}")
    return Limits(tuple(effort.tolist()), "URDF effort limits (reported, not enforced)", False)


@dataclass(frozen=True)
class Outcome:
    """One controller on one sample; ``settling_time`` [s] is None when not settled at the end."""

    label: str
    success: bool  # settled and within limits
    settled: bool
    within_limits: bool
    diverged: bool
    settling_time: float | None
    max_abs_tau: float  # [N m], over joints and time
    final_error: float  # max_j |q_goal_j − q_j(T)| [rad]
    steady_error: float  # max_j |mean of q_goal_j − q_j over the last 10 % of the run| [rad]
    payload_error: float | None  # an adaptive controller's last-body mass estimate − the plant's [kg]; else None


@dataclass(frozen=True)
class SampleResult:
    perturbation: Perturbation
    outcomes: tuple[Outcome, ...]


@dataclass(frozen=True)
class SampleTask:
    """What every sample of a spec shares (built once per process): the nominal joint task, the comparable
    controllers, the torque limits and the study's perturbations."""

    task: JointTask
    candidates: tuple[Candidate, ...]
    limits: Limits
    config: StudyConfig

    @property
    def robot(self) -> Robot:
        return self.task.robot


_TASKS: dict[tuple[str, str, StudyConfig], SampleTask] = {}


def sample_task(spec: Spec, config: StudyConfig) -> SampleTask:
    """The :class:`SampleTask` of a joint-task spec (cached per process)."""
    key = (str(spec.path), json.dumps(spec.sections, sort_keys=True, default=str), config)
    if key in _TASKS:
        return _TASKS[key]
    kind = spec.task_kind
    if kind != "joint":
        raise spec.error(
            "task", "kind", f"'{kind}': this study is the joint (arm) tasks' (mmpc.app.robustness_tasks has the others)"
        )
    if spec.sections.get("plant"):
        raise spec.error("plant", None, "mmpc robustness draws the plant itself: remove the [plant] section")
    jt = joint_task(spec)
    cands = tuple(comparables(spec, jt.robot))
    t = SampleTask(jt, cands, limits_of(spec, jt.robot), config.for_spec(spec))
    _TASKS[key] = t
    return t


def steady_error(rec: Recording, q_goal: np.ndarray) -> float:
    """max_j |mean of q_goal_j − q_j over the last 10 % of the samples| [rad]: the error the loop settles at."""
    tail = rec.q[-max(1, len(rec) // 10) :]
    return float(np.abs((q_goal - tail).mean(axis=0)).max())


def payload_error(controller: object, plant: Robot) -> float | None:
    """The mass estimate of the last adapted body (capability ``mass_estimate`` with ``bodies``) minus the plant's
    mass of that body [kg]; None for a controller with no estimate."""
    masses, bodies = getattr(controller, "mass_estimate", None), getattr(controller, "bodies", None)
    if masses is None or not bodies:
        return None
    return float(np.asarray(masses)[-1] - plant.model.inertias[int(bodies[-1])].mass)


def _outcome(label: str, t: SampleTask, rec: Recording | None, diverged: bool, payload: float | None = None) -> Outcome:
    if rec is None or len(rec) == 0:
        return Outcome(label, False, False, False, True, None, math.inf, math.inf, math.inf, payload)
    q_goal = t.task.q_goal
    max_tau = np.abs(rec.tau).max(axis=0)
    ts = metrics.settling_time(rec.t, rec.q, q_goal, t.task.band, t.task.band_mode)
    settled = not diverged and all(x is not None for x in ts)
    within = bool(np.all(max_tau <= np.asarray(t.limits.values) * (1.0 + 1e-9))) and not diverged
    ts_max = max(x for x in ts if x is not None) if settled else None
    err = float(np.abs(q_goal - rec.q[-1]).max())
    return Outcome(
        label,
        settled and within,
        settled,
        within,
        diverged,
        ts_max,
        float(max_tau.max()),
        err,
        steady_error(rec, q_goal),
        payload,
    )


def robustness_sample(spec: Spec, seed: int, index: int, config: StudyConfig | None = None) -> SampleResult:
    """Sample ``index`` of the study seeded ``seed``, for every controller of :func:`comparables`."""
    t = sample_task(spec, config or StudyConfig())
    jt = t.task
    p = draw_perturbation(seed, index, jt.robot.model.njoints - 1, t.config)
    plant = plant_of(jt.robot, p)
    c = t.config
    settings = dataclasses.replace(
        jt.settings, noise_std=c.noise_std, noise_seed=p.noise_seed, delay_steps=c.delay_steps, record_every=1
    )
    outcomes = []
    for cand in t.candidates:
        controller = build_controller(jt, cand.controller).controller
        rec: Recording | None
        try:
            rec, diverged = simulate(ArmPlant(plant), controller, jt.q0, jt.v0, settings), False
        except DivergenceError as exc:
            rec, diverged = (exc.recording if isinstance(exc.recording, Recording) else None), True
        outcomes.append(_outcome(cand.label, t, rec, diverged, payload_error(controller, plant)))
    return SampleResult(p, tuple(outcomes))
