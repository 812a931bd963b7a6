"""Monte-Carlo robustness of a joint-task spec: model error, unknown payload, encoder noise, actuation delay.

``mmpc robustness SPEC --samples N --seed S`` runs N perturbed closed loops of the spec's task for the spec's
controller and for the other controller kinds on the same task (:func:`comparables`), and reports per
controller the success rate (settled within the band at the end AND torque limits respected, with a 95 %
Wilson interval), the settling time, max |τ| and final error (median, worst), next to the nominal run. See
docs/robustness.md for runs and their discussion.

Sample i (:func:`draw_perturbation`: numpy ``SeedSequence(seed, spawn_key=(i,))``) is shared by every
controller (common random numbers: the comparison is paired):

* plant link masses and rotational inertias × U(1 − e, 1 + e), one factor per body (e = 0.2);
* an unknown point payload U(0, 1) kg at the end-effector frame;
* encoder noise N(0, 1e-3 rad) on q, seeded per sample; an actuation delay of one control period.

The controllers keep the nominal model (computed torque uses the URDF as written). ``sim.noise_std`` and
``sim.delay_steps``, when the spec sets them, replace the study's defaults (``--set sim.delay_steps=0`` studies
the model error without the delay). Sample i depends only on (seed, i): it replays alone
(:func:`robustness_sample`), and results depend neither on the number of samples nor on the number of processes.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mmpc import metrics
from mmpc.app.build import build_law, build_settings
from mmpc.app.experiment import build_joint_controller, joint_reference, run_spec
from mmpc.app.jsonio import jsonable
from mmpc.app.resources import specs_dir
from mmpc.app.spec import Spec, load_spec, validate, vector
from mmpc.app.tasks.joint import joint_task
from mmpc.errors import DivergenceError, ParameterError
from mmpc.metrics import BandMode
from mmpc.robot import Robot
from mmpc.sim import ArmPlant, Recording, SimSettings, simulate
from mmpc.tune.parallel import check_jobs

__all__ = [
    "Candidate",
    "ControllerSummary",
    "Limits",
    "Outcome",
    "Perturbation",
    "SampleResult",
    "Study",
    "StudyConfig",
    "comparables",
    "draw_perturbation",
    "format_table",
    "limits_of",
    "plant_of",
    "robustness_sample",
    "run_robustness",
    "run_study",
    "study_json",
    "wilson_interval",
]

#: Gains of the PID comparable on the thesis's 2-DOF arm (ours: the thesis gives none).
PID_SPEC = specs_dir() / "thesis_2dof_pid.toml"
#: The loop of the FL comparables when the spec's own law is no PD (pid, custom): thesis section 2.3.3.
THESIS_OMEGA0, THESIS_ZETA = 4.0, 1.0 / math.sqrt(2.0)
_PD_KINDS = ("fl-mpc", "fl-lq", "fl-pd")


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
class Candidate:
    """One controller of the comparison: the study's spec with this ``[controller]``, and how it was chosen."""

    label: str
    kind: str
    spec: Spec
    how: str


def _with_controller(spec: Spec, controller: dict[str, Any]) -> Spec:
    data = {name: dict(table) for name, table in spec.sections.items()}
    data["controller"] = controller
    return validate(spec.path, data)


def bandwidth(kp: float, kd: float) -> float:
    """-3 dB bandwidth [rad/s] of ω0²/(s² + 2ζω0 s + ω0²), ω0 = √kp, ζ = kd/(2ω0); it is ω0 at ζ = 1/√2."""
    w0 = math.sqrt(kp)
    c = 1.0 - 2.0 * (kd / (2.0 * w0)) ** 2
    return w0 * math.sqrt(c + math.sqrt(c * c + 1.0))


def comparables(spec: Spec, robot: Robot) -> list[Candidate]:
    """The spec's controller, then each other kind on the same task, chosen to be comparable:

    * ``fl-mpc``: the spec's outer gains (kp, kd) as a predictive law (cost ``velocity`` when every
      kd² >= 2 kp, ``effort`` when every kd² <= 2 kp; eq. 4.11), i.e. the same closed loop;
    * ``fl-lq``: the thesis's LQ (q_pos = 1, q_vel = 0, hence ζ = 1/√2) with r per joint such that its
      -3 dB bandwidth equals that of the spec's loop (r = 1/ω_bw⁴);
    * ``pid``: the gains of controllers/thesis_2dof_pid.toml, on the thesis's 2-DOF arm only.

    When the spec's law is no PD on the double integrators (pid, custom), the FL comparables' loop is
    ω0 = 4 rad/s, ζ = 1/√2 (thesis section 2.3.3).
    """
    kind = spec.section("controller")["kind"]
    out = [Candidate(f"{kind} (spec)", kind, spec, "the spec's controller")]
    n = robot.nv
    if kind in (*_PD_KINDS, "fl-cmpc"):  # the constrained MPC's gains are those of its unconstrained law
        law, _ = build_law(spec, "controller", n)
        kp, kd, source = law.kp.tolist(), law.kd.tolist(), "the spec's loop"
    else:
        kp, kd = [THESIS_OMEGA0**2] * n, [2.0 * THESIS_ZETA * THESIS_OMEGA0] * n
        source = "omega0 = 4, zeta = 1/sqrt(2) (thesis 2.3.3)"
    if kind != "fl-mpc":
        disc = [(b * b - 2.0 * a) / a for a, b in zip(kp, kd, strict=True)]
        cost = "velocity" if min(disc) >= -1e-9 else "effort" if max(disc) <= 1e-9 else None
        if cost is not None:
            ctrl = {"kind": "fl-mpc", "cost": cost, "kp": kp, "kd": kd}
            how = f"kp, kd of {source} as a '{cost}' predictive law"
            out.append(Candidate("fl-mpc", "fl-mpc", _with_controller(spec, ctrl), how))
    if kind != "fl-lq":
        ctrl = {"kind": "fl-lq", "r": [bandwidth(a, b) ** -4 for a, b in zip(kp, kd, strict=True)], "q_vel": 0.0}
        how = f"q_pos = 1, q_vel = 0, r = 1/w_bw^4: the -3 dB bandwidth w_bw of {source}"
        out.append(Candidate("fl-lq", "fl-lq", _with_controller(spec, {**ctrl, "q_pos": 1.0}), how))
    if kind != "pid" and robot.name == "planar_2dof" and n == 2 and PID_SPEC.is_file():
        ctrl = dict(load_spec(PID_SPEC).section("controller"))
        out.append(Candidate("pid", "pid", _with_controller(spec, ctrl), "gains of controllers/thesis_2dof_pid.toml"))
    return out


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


@dataclass(frozen=True)
class SampleResult:
    perturbation: Perturbation
    outcomes: tuple[Outcome, ...]


@dataclass(frozen=True)
class _Task:
    """What every sample of a spec shares (built once per process)."""

    robot: Robot
    candidates: tuple[Candidate, ...]
    q0: np.ndarray
    v0: np.ndarray
    q_goal: np.ndarray
    limits: Limits
    band: float
    band_mode: BandMode
    config: StudyConfig


_TASKS: dict[tuple[str, str, StudyConfig], _Task] = {}


def _task(spec: Spec, config: StudyConfig) -> _Task:
    key = (str(spec.path), json.dumps(spec.sections, sort_keys=True, default=str), config)
    if key in _TASKS:
        return _TASKS[key]
    kind = spec.task_kind
    if kind != "joint":
        raise spec.error("task", "kind", f"'{kind}': mmpc robustness supports joint (arm) tasks only")
    if spec.sections.get("plant"):
        raise spec.error("plant", None, "mmpc robustness draws the plant itself: remove the [plant] section")
    jt = joint_task(spec)
    robot = jt.robot
    cands = tuple(comparables(spec, robot))
    t = _Task(
        robot, cands, jt.q0, jt.v0, jt.q_goal, limits_of(spec, robot), jt.band, jt.band_mode, config.for_spec(spec)
    )
    _TASKS[key] = t
    return t


def _outcome(label: str, t: _Task, rec: Recording | None, diverged: bool) -> Outcome:
    if rec is None or len(rec) == 0:
        return Outcome(label, False, False, False, True, None, math.inf, math.inf)
    max_tau = np.abs(rec.tau).max(axis=0)
    ts = metrics.settling_time(rec.t, rec.q, t.q_goal, t.band, t.band_mode)
    settled = not diverged and all(x is not None for x in ts)
    within = bool(np.all(max_tau <= np.asarray(t.limits.values) * (1.0 + 1e-9))) and not diverged
    ts_max = max(x for x in ts if x is not None) if settled else None
    err = float(np.abs(t.q_goal - rec.q[-1]).max())
    return Outcome(label, settled and within, settled, within, diverged, ts_max, float(max_tau.max()), err)


def robustness_sample(spec: Spec, seed: int, index: int, config: StudyConfig | None = None) -> SampleResult:
    """Sample ``index`` of the study seeded ``seed``, for every controller of :func:`comparables`."""
    t = _task(spec, config or StudyConfig())
    p = draw_perturbation(seed, index, t.robot.model.njoints - 1, t.config)
    plant = plant_of(t.robot, p)
    c = t.config
    outcomes = []
    for cand in t.candidates:
        settings = build_settings(cand.spec)
        settings = dataclasses.replace(
            settings, noise_std=c.noise_std, noise_seed=p.noise_seed, delay_steps=c.delay_steps, record_every=1
        )
        controller, _ = build_joint_controller(cand.spec, t.robot, joint_reference(cand.spec, t.q0, t.q_goal))
        rec: Recording | None
        try:
            rec, diverged = simulate(ArmPlant(plant), controller, t.q0, t.v0, settings), False
        except DivergenceError as exc:
            rec, diverged = (exc.recording if isinstance(exc.recording, Recording) else None), True
        outcomes.append(_outcome(cand.label, t, rec, diverged))
    return SampleResult(p, tuple(outcomes))


@dataclass(frozen=True)
class ControllerSummary:
    """One row of the report: rates over the samples, medians and worst cases, and the nominal run (the spec
    as written, unperturbed). Settling times [s] are None when that sample did not settle."""

    label: str
    kind: str
    how: str
    kp: list[float] | None
    kd: list[float] | None
    samples: int
    success_rate: float
    success_ci95: tuple[float, float]
    settled_rate: float
    within_limits_rate: float
    diverged: int
    settling_time_median: float | None
    settling_time_worst: float | None
    max_abs_tau_median: float  # [N m]
    max_abs_tau_worst: float
    final_error_median: float  # [rad]
    final_error_worst: float
    nominal_settling_time: float | None
    nominal_max_abs_tau: float | None  # None: the nominal run diverged


def wilson_interval(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial rate k/n (n >= 1)."""
    p, d = k / n, 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def _median_worst(values: list[float | None]) -> tuple[float | None, float | None]:
    x = np.array([math.inf if v is None else v for v in values])
    med, worst = float(np.median(x)), float(x.max())
    return (None if math.isinf(med) else med), (None if math.isinf(worst) else worst)


def _nominal(spec: Spec, t: _Task) -> tuple[float | None, float | None, dict[str, Any]]:
    """(settling time, max |τ|, controller report) of the spec as written; (None, None, ...) if it diverges."""
    _, report = build_joint_controller(spec, t.robot, joint_reference(spec, t.q0, t.q_goal))
    try:
        m = run_spec(spec).summary["metrics"]
    except DivergenceError:
        return None, None, report.as_dict()
    return (None if None in m["settling_time"] else max(m["settling_time"])), m["max_abs_tau"], report.as_dict()


def _stats(x: list[float]) -> tuple[float, float]:
    return float(np.median(x)), float(np.max(x))


def _summarise(
    cand: Candidate, col: list[Outcome], nominal: tuple[float | None, float | None, Any]
) -> ControllerSummary:
    n, k = len(col), sum(o.success for o in col)
    rates = (k / n, wilson_interval(k, n), sum(o.settled for o in col) / n, sum(o.within_limits for o in col) / n)
    return ControllerSummary(
        *(cand.label, cand.kind, cand.how, nominal[2]["kp"], nominal[2]["kd"], n),
        *(*rates, sum(o.diverged for o in col)),
        *_median_worst([o.settling_time for o in col]),
        *_stats([o.max_abs_tau for o in col]),
        *_stats([o.final_error for o in col]),
        *nominal[:2],
    )


@dataclass(frozen=True)
class Study:
    """A whole run: what was perturbed, against which limits and band, one summary per controller, every sample."""

    spec: str
    seed: int
    samples: int
    config: StudyConfig
    limits: Limits
    band: float
    band_mode: str
    settings: SimSettings  # the spec's (before the study's noise and delay)
    controllers: tuple[ControllerSummary, ...]
    results: tuple[SampleResult, ...]


def run_study(
    spec: Spec, samples: int, seed: int = 0, config: StudyConfig | None = None, jobs: int | None = None
) -> Study:
    """Samples 0 .. samples − 1 over ``jobs`` joblib processes (default: all cores when samples >= 4)."""
    if isinstance(samples, bool) or not (isinstance(samples, int) and samples >= 1):
        raise ParameterError(f"--samples = {samples!r} must be an integer >= 1")
    draw_perturbation(seed, 0, 1)  # checks the seed before anything runs
    config = config or StudyConfig()
    t = _task(spec, config)
    nominal = [_nominal(c.spec, t) for c in t.candidates]  # also validates every comparable's spec
    jobs = (-1 if samples >= 4 else 1) if jobs is None else check_jobs(jobs)
    if jobs == 1:
        results = [robustness_sample(spec, seed, i, config) for i in range(samples)]
    else:
        from joblib import Parallel, delayed

        results = Parallel(n_jobs=jobs)(delayed(robustness_sample)(spec, seed, i, config) for i in range(samples))
    rows = tuple(_summarise(c, [r.outcomes[j] for r in results], nominal[j]) for j, c in enumerate(t.candidates))
    settings = build_settings(spec)
    return Study(str(spec.path), seed, samples, t.config, t.limits, t.band, t.band_mode, settings, rows, tuple(results))


def _f(x: float | None, digits: int = 3) -> str:
    return "-" if x is None else f"{x:.{digits}g}"


def _vec(x: list[float] | tuple[float, ...] | None) -> str:
    return "-" if x is None else "[" + ", ".join(f"{v:.4g}" for v in x) + "]"


def format_table(study: Study) -> str:
    """The text report: what was perturbed, then one row per controller (a Markdown table), then the gains."""
    c, s = study.config, study.settings
    band = f"{100 * study.band:g} % of the step" if study.band_mode == "relative" else f"{study.band:g} rad"
    lines = [
        f"spec        {study.spec} ({study.samples} samples, seed {study.seed})",
        f"plant       mass/inertia x U({1 - c.mass_error:g}, {1 + c.mass_error:g}) per body, payload "
        f"U(0, {c.payload_max:g}) kg at the end effector; the controllers keep the nominal model",
        f"sensing     encoder noise {c.noise_std:g} rad; actuation delay {c.delay_steps} control period(s) of "
        f"{1e3 * s.dt * s.control_every:g} ms (dt = {1e3 * s.dt:g} ms, {s.integrator})",
        f"limits      {_vec(study.limits.values)} N m: {study.limits.source}",
        f"success     settled within {band} at t = {s.duration:g} s, and max |tau_j| within the limits",
        "",
        "| controller | success [95% CI] | settled | in limits | Ts med / worst [s] | max abs tau med / worst [N m] "
        "| final error med / worst [rad] | nominal Ts [s], max abs tau [N m] |",
        "|---" * 8 + "|",
    ]
    for r in study.controllers:
        lo, hi = r.success_ci95
        cells = (
            r.label,
            f"{100 * r.success_rate:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]",
            f"{100 * r.settled_rate:.0f} %",
            f"{100 * r.within_limits_rate:.0f} %" + (f" ({r.diverged} diverged)" if r.diverged else ""),
            f"{_f(r.settling_time_median)} / {_f(r.settling_time_worst)}",
            f"{_f(r.max_abs_tau_median, 4)} / {_f(r.max_abs_tau_worst, 4)}",
            f"{_f(r.final_error_median, 2)} / {_f(r.final_error_worst, 2)}",
            f"{_f(r.nominal_settling_time)}, {_f(r.nominal_max_abs_tau, 4)}",
        )
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Ts '-': not settled by the end. Controllers:"]
    lines += [f"- {r.label}: kp = {_vec(r.kp)}, kd = {_vec(r.kd)}; {r.how}" for r in study.controllers]
    return "\n".join(lines)


def sample_json(r: SampleResult) -> dict[str, Any]:
    """One sample as JSON (``mmpc robustness --sample I --json``)."""
    return jsonable(dataclasses.asdict(r))


def study_json(study: Study) -> dict[str, Any]:
    """The one JSON object of ``mmpc robustness --json`` (non-finite numbers as null)."""
    out = {f.name: getattr(study, f.name) for f in dataclasses.fields(study)}
    for key in ("config", "limits", "settings"):
        out[key] = dataclasses.asdict(out[key])
    out["controllers"] = [dataclasses.asdict(r) for r in study.controllers]
    out["results"] = [dataclasses.asdict(r) for r in study.results]
    return jsonable(out)


def run_robustness(args: argparse.Namespace) -> int:
    """``mmpc robustness SPEC --samples N --seed S [--set ...] [--json]``, plus ``--sample I`` (replay one
    sample) and ``--jobs J`` when the parser offers them."""
    spec = load_spec(args.spec, args.set)
    index = getattr(args, "sample", None)
    if index is None:
        study = run_study(spec, args.samples, args.seed, jobs=getattr(args, "jobs", None))
        print(json.dumps(study_json(study), allow_nan=False) if args.json else format_table(study))
        return 0
    r = robustness_sample(spec, args.seed, index)
    if args.json:
        print(json.dumps(sample_json(r), allow_nan=False))
        return 0
    p = r.perturbation
    print(f"sample {p.index} of seed {args.seed}: inertia scale {_vec(p.inertia_scale)}, payload {p.payload:.4g} kg")
    for o in r.outcomes:
        print(
            f"  {o.label:<14} success {o.success!s:<5}  Ts {_f(o.settling_time)} s  max |tau| "
            f"{_f(o.max_abs_tau, 4)} N m  final error {_f(o.final_error)} rad"
        )
    return 0
