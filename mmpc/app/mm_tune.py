r"""Batched tuning of a mobile manipulator (``mmpc tune MM_SPEC --part arm|base``): the ω0 sweep and COPSO of the
arm's (``[controller]``) or the base's (``[base_controller]``) gains on the whole two-phase task (thesis ch. 4).

The thesis tunes the 6-DOF arm by COPSO (section 4.5, Table 4.1) and the base by its graphical method (section
3.4.3; eq. 4.10 for COPSO), each on its own model. Here a candidate is the *whole* mobile-manipulator task of the
spec with one section's gains changed — the base drives A → M while the arm holds its posture against the coupled
plant's reactions, the switch re-plans the arm's goal from the base's actual pose, the arm drives there while the
base holds C — so the gains are judged where the coupling acts. A candidate is one :func:`mmpc.app.experiment.
run_spec` of the spec with that section's config changed (the spec loaded once per worker process,
:func:`spec_for`): the same run as ``mmpc run`` with those gains, bit for bit (tests/test_mm_tune.py), which goes
through the kernel's mobile-manipulator loop (:mod:`mmpc.sim.native_base`) when the controllers and the plant offer
it. The batch is split into contiguous chunks over joblib's loky processes (:class:`MMEvaluator`, a
:class:`mmpc.tune.parallel.BlockEvaluator`); COPSO is the base tuner's (:func:`mmpc.app.base_tune.tune_outputs`).

Per candidate (:class:`MMCandidates`), for the tuned part's outputs and actuators:

* ``part = "arm"``: the fitness is eq. 4.9 on the arm's joints over the whole run, δ = Σe² + Σė², e = y_ref − y
  [rad] (the held posture, then the goal solved at the switch), ė = q̇_ref − q̇ [rad/s]; the torque extrema of
  the arm's joints; the settling time of each joint measured from the switch (T_r±5 % of its step from the
  posture at the switch to the goal; a joint whose step is negligible, :func:`mmpc.metrics.negligible_steps`,
  gets the band of the largest step, as a joint that does not move does); no switch: not settled.
* ``part = "base"``: the fitness is the base tuner's counterpart of eq. 4.10, Σ‖e‖² + Σ‖ė‖² on C over the whole
  run, ė = ẏ_ref − Γ(q) η; the wheel torque extrema; the tracking settling time of each output of C while its
  reference moves (:func:`mmpc.app.tasks.base.tracking_settling`).
* Both: the end effector's final distance to the target N (``ee_final_error``, ``mmpc run``'s), the switch time and
  the task time.

Constraints (Deb's rules, :func:`mmpc.app.base_tune.base_evaluation`): max(0, max|τ_i|/τ_max − 1) over the part's
actuators, max(0, T_j/T_max − 1) over its outputs (an unsettled output counting T_j = window × max(1,
|e_end|/band)), and the identifiability of the gains (kd² ≥ 2 kp for the "velocity" cost, ≤ for "effort").
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mmpc import metrics
from mmpc.app.base_sweep import sweep_result
from mmpc.app.base_tune import BaseTuning, CandidateRows, output_velocities, tune_outputs
from mmpc.app.experiment import run_spec
from mmpc.app.registry import law_of
from mmpc.app.results import MobileManipulatorMetrics, RunResult
from mmpc.app.spec import ControllerSection, Spec, load_spec, vector
from mmpc.app.tasks.base import tracking_settling
from mmpc.control.gains import natural_from_gains
from mmpc.control.io_linearization import IOLinearization
from mmpc.errors import DivergenceError, ParameterError
from mmpc.tune.parallel import BlockEvaluator, check_jobs
from mmpc.tune.pso import ArmConstraints, GainBounds, PSOSettings
from mmpc.tune.sweep import SweepResult

__all__ = [
    "PARTS",
    "MMCandidates",
    "MMEvaluator",
    "MMSweep",
    "MMTuningProblem",
    "actuators",
    "candidate_metrics",
    "evaluate_mm",
    "part_zeta",
    "run_candidate",
    "spec_for",
    "sweep_mm",
    "tune_mm",
    "with_gains",
]

#: The parts of a mobile manipulator a tuner changes, and the spec section holding each one's law.
PARTS = {"arm": "controller", "base": "base_controller"}


@dataclass(frozen=True)
class MMTuningProblem:
    """A mobile-manipulator spec to tune: its file, its ``--set`` overrides, the part whose gains change.

    Picklable (a path and strings): each worker process loads the spec once (:func:`spec_for`).
    """

    spec: str
    sets: tuple[str, ...] = ()
    part: str = "arm"
    label: str = ""

    def __post_init__(self) -> None:
        if self.part not in PARTS:
            raise ParameterError(f"--part {self.part!r}: expected one of {', '.join(PARTS)}")

    @property
    def section(self) -> str:
        """The spec section of the part's law (``controller`` or ``base_controller``)."""
        return PARTS[self.part]


@dataclass(frozen=True)
class _Loaded:
    spec: Spec
    n_out: int  # the part's outputs: the arm's joints, or C's two coordinates
    n_act: int  # the part's actuators: the arm's joints, or the base's wheels
    n_base_tau: int
    n_drive: int
    io: IOLinearization  # C of the nominal whole robot (the base part's ẏ = Γ(q) η)


_LOADED: dict[MMTuningProblem, _Loaded] = {}


def _load(problem: MMTuningProblem) -> _Loaded:
    hit = _LOADED.get(problem)
    if hit is None:
        from mmpc.app.build import build_robot
        from mmpc.app.tasks.mm_bases import mobile_base
        from mmpc.app.tasks.mobile_manipulator import tracked_point_offset

        spec = load_spec(Path(problem.spec), list(problem.sets))
        _check(spec, problem)
        plant = mobile_base(spec, build_robot(spec, load_visuals=True))
        n_arm = len(plant.other_v_index)
        n_base_tau = plant.nu - n_arm
        io = IOLinearization(plant, *tracked_point_offset(spec))
        n_out, n_act = (n_arm, n_arm) if problem.part == "arm" else (2, n_base_tau)
        hit = _LOADED[problem] = _Loaded(spec, n_out, n_act, n_base_tau, plant.n_drive, io)
    return hit


def actuators(problem: MMTuningProblem) -> int:
    """How many actuators the part has (the arm's joints, or the base's wheels): ``--tau-max`` gives one or that
    many limits."""
    return _load(problem).n_act


def spec_for(problem: MMTuningProblem) -> Spec:
    """The problem's spec, loaded (and checked: a mobile-manipulator task, a part's law with gains) once per
    process."""
    return _load(problem).spec


def _section(spec: Spec, problem: MMTuningProblem) -> ControllerSection:
    section = getattr(spec, problem.section)
    if section is None:
        raise spec.error(problem.section, None, f"missing: --part {problem.part} tunes its law")
    return section


def _check(spec: Spec, problem: MMTuningProblem) -> None:
    if spec.task_kind != "mobile_manipulator":
        raise spec.error("task", "kind", f"'{spec.task_kind}': --part tunes a mobile-manipulator task only")
    section = _section(spec, problem)
    names = {f.name for f in dataclasses.fields(section.config)} if dataclasses.is_dataclass(section.config) else set()
    if not {"kp", "kd"} <= names:
        raise spec.error(
            problem.section, "kind", f"'{section.kind}': --part {problem.part} tunes kp and kd; this law has none"
        )


def with_gains(spec: Spec, problem: MMTuningProblem, change: dict[str, Any]) -> Spec:
    """The spec with the part's section config changed (the keys of ``change``, e.g. ``kp`` and ``kd``)."""
    section = _section(spec, problem)
    new = dataclasses.replace(section, config=dataclasses.replace(section.config, **change))
    if problem.part == "arm":
        return dataclasses.replace(spec, controller=new)
    return dataclasses.replace(spec, base_controller=new)


def run_candidate(problem: MMTuningProblem, change: dict[str, Any]) -> RunResult:
    """One candidate: the spec's whole task with the part's section changed (``mmpc run``'s run)."""
    return run_spec(with_gains(spec_for(problem), problem, change))


@dataclass(frozen=True)
class MMCandidates(CandidateRows):
    """Metrics of B candidate runs (rows), for the tuned part's n outputs and its actuators. NaN rows: diverged, or
    not run (``ran`` False)."""

    kp: np.ndarray  # (B, n) the gains the law used [1/s²]
    kd: np.ndarray  # (B, n) [1/s]
    tau_max: np.ndarray  # (B, n_act) [N m], the part's actuators
    tau_min: np.ndarray  # (B, n_act) [N m]
    settling_time: np.ndarray  # (B, n) [s] (NaN: not settled)
    final_error: np.ndarray  # (B, n) |e| at the end of the settling window [rad or m]
    tolerance: np.ndarray  # (B, n) the band an unsettled output's final error is counted against
    window_end: np.ndarray  # (B,) [s] the settling window's length (arm) or end (base)
    ee_final_error: np.ndarray  # (B,) [m] the end effector's final distance to N
    switch_time: np.ndarray  # (B,) [s] (NaN: no switch)
    task_time: np.ndarray  # (B,) [s] (NaN: the end effector did not stay within its tolerance of N)
    fitness: np.ndarray  # (B,) eq. 4.9 (arm) or the base's eq. 4.10 counterpart
    diverged: np.ndarray  # (B,) bool
    ran: np.ndarray  # (B,) bool


def _settling_from(t: np.ndarray, err: np.ndarray, tol: np.ndarray) -> np.ndarray:
    """Per column, the time from t[0] after which |err| stays within tol (NaN: outside at the last sample)."""
    out = np.full(err.shape[1], np.nan)
    for j in range(err.shape[1]):
        s = metrics.settling_time(t, err[:, j : j + 1], np.zeros(1), float(tol[j]), "absolute")[0]
        out[j] = np.nan if s is None else s
    return out


def candidate_metrics(problem: MMTuningProblem, result: RunResult) -> dict[str, Any]:
    """One run's tuning metrics for the problem's part (the module docstring)."""
    loaded = _load(problem)
    spec, rec = loaded.spec, result.recording
    band, mode = spec.metrics.band, spec.metrics.band_mode
    m = result.metrics
    if not isinstance(m, MobileManipulatorMetrics):
        raise TypeError(f"a mobile-manipulator run's metrics, not {type(m).__name__}")
    nb, nd = loaded.n_base_tau, loaded.n_drive
    if problem.part == "arm":
        err = rec.y_ref[:, 2:] - rec.y[:, 2:]
        derr = rec.v_ref[:, 2:] - rec.w[:, nd:]
        tau = rec.tau[:, nb:]
        arm = rec.phase == 1
        switched = bool(arm.any())
        goal = np.asarray(result.head["plan"]["q_arm_goal" if switched else "q_arm_goal_nominal"], dtype=float)
        window = arm if switched else np.ones(len(rec), dtype=bool)
        t, y = rec.t[window], rec.y[window, 2:]
        step = goal - y[0]
        step = np.where(metrics.negligible_steps(step), 0.0, step)
        tol = metrics.relative_tolerance(step, band) if mode == "relative" else np.full(step.size, band)
        gap = goal - y
        settle = _settling_from(t, gap, tol) if switched else np.full(step.size, np.nan)
        final, window_end = np.abs(gap[-1]), float(t[-1] - t[0])
    else:
        err = rec.y_ref[:, :2] - rec.y[:, :2]
        derr = rec.v_ref[:, :2] - output_velocities(loaded.io, rec.q, rec.w)
        tau = rec.tau[:, :nb]
        ref = result.extras["plan"].phases[0].reference
        moving = rec.t < ref.duration
        if moving.sum() < 2:
            moving = np.ones(rec.t.size, dtype=bool)
        settle = np.array(
            [np.nan if s is None else s for s in tracking_settling(rec.t[moving], err[moving], band, mode)]
        )
        last = int(np.flatnonzero(moving)[-1])
        final, window_end = np.abs(err[last]), float(rec.t[last])
        c_step = np.abs(ref.sample(ref.duration + 1.0).pos - ref.sample(0.0).pos)
        tol = np.maximum(band * c_step if mode == "relative" else np.full(2, band), 1e-12)
    report = result.head["controller" if problem.part == "arm" else "base_controller"]
    return {
        "kp": np.asarray(report["kp"], dtype=float),
        "kd": np.asarray(report["kd"], dtype=float),
        "tau_max": tau.max(axis=0),
        "tau_min": tau.min(axis=0),
        "settling_time": settle,
        "final_error": final,
        "tolerance": np.asarray(tol, dtype=float),
        "window_end": window_end,
        "ee_final_error": float(m.ee_final_error),
        "switch_time": np.nan if m.switch_time is None else float(m.switch_time),
        "task_time": np.nan if m.task_time is None else float(m.task_time),
        "fitness": float(np.sum(err * err) + np.sum(derr * derr)),
    }


def _nan_row(loaded: _Loaded, change: dict[str, Any]) -> dict[str, Any]:
    n, na = loaded.n_out, loaded.n_act

    def gains(name: str) -> np.ndarray:
        given = change.get(name)
        return np.full(n, np.nan) if given is None else np.asarray(given, dtype=float)

    return {
        "kp": gains("kp"),
        "kd": gains("kd"),
        **{name: np.full(na, np.nan) for name in ("tau_max", "tau_min")},
        **{name: np.full(n, np.nan) for name in ("settling_time", "final_error", "tolerance")},
        **{name: np.nan for name in ("window_end", "ee_final_error", "switch_time", "task_time")},
        "fitness": np.inf,
    }


def evaluate_mm(problem: MMTuningProblem, changes: list[dict[str, Any]]) -> MMCandidates:
    """Run every candidate (the part's section changes) of one block in this process, a whole task each."""
    loaded = _load(problem)
    rows: list[dict[str, Any]] = []
    for change in changes:
        try:
            result = run_candidate(problem, change)
        except DivergenceError:
            rows.append({**_nan_row(loaded, change), "diverged": True, "ran": True})
        else:
            rows.append({**candidate_metrics(problem, result), "diverged": False, "ran": True})
    names = [f.name for f in dataclasses.fields(MMCandidates)]
    if not rows:
        template = {**_nan_row(loaded, {}), "diverged": False, "ran": False}
        return MMCandidates(**{n: np.empty((0, *np.shape(template[n]))) for n in names})
    return MMCandidates(**{n: np.array([r[n] for r in rows]) for n in names})


class MMEvaluator(BlockEvaluator[MMTuningProblem, MMCandidates]):
    """``evaluator(changes) -> MMCandidates``: the candidates in contiguous chunks over joblib's loky processes
    (:class:`mmpc.tune.parallel.BlockEvaluator`); every ``jobs`` gives the same metrics bit for bit."""

    def __init__(self, problem: MMTuningProblem, jobs: int = -1) -> None:
        check_jobs(jobs)
        spec_for(problem)  # a bad spec fails here, before the first batch
        super().__init__(problem, evaluate_mm, MMCandidates.concatenate, jobs)


def tune_mm(
    problem: MMTuningProblem,
    evaluator: MMEvaluator,
    bounds: GainBounds | None = None,
    constraints: ArmConstraints | None = None,
    settings: PSOSettings | None = None,
    seed: int = 0,
    *,
    per_output: bool = True,
    progress: bool = False,
    checkpoint: str | Path | None = None,
) -> BaseTuning:
    """COPSO over (kp, kd) of the part's outputs (``per_output``: one pair each, else one pair for all) on the
    whole mobile-manipulator task (:func:`mmpc.app.base_tune.tune_outputs`).

    ``bounds``, ``constraints``, ``settings``: default :class:`GainBounds`, :class:`ArmConstraints` (none but
    identifiability), :class:`PSOSettings` (100 x 50); ``checkpoint``: as :func:`mmpc.tune.pso.copso`'s.
    """
    loaded = _load(problem)
    constraints = ArmConstraints() if constraints is None else constraints
    bounds = GainBounds() if bounds is None else bounds
    # a checkpoint resumes only the same problem: the spec's text (not only its path), overrides, box, constraints
    key = repr((problem, Path(problem.spec).read_text(), constraints, per_output, bounds))
    config = _section(loaded.spec, problem).config
    return tune_outputs(
        config,
        loaded.n_out,
        lambda m: m.tolerance,
        evaluator,
        key,
        bounds,
        constraints,
        settings,
        seed,
        per_output=per_output,
        progress=progress,
        checkpoint=checkpoint,
    )


def part_zeta(problem: MMTuningProblem) -> float:
    """The sweep's damping: the part's ``zeta`` (one value), else ζ of its law's first output."""
    loaded = _load(problem)
    spec, section = loaded.spec, _section(loaded.spec, problem)
    zeta = getattr(section.config, "zeta", None)
    if zeta is not None:
        z = vector(spec, problem.section, "zeta", loaded.n_out, list(zeta) if isinstance(zeta, tuple) else zeta)
        if len(set(z)) != 1:
            raise spec.error(problem.section, "zeta", "the sweep needs one damping for all outputs")
        return float(z[0])
    law, _ = law_of(section.kind, section.config, loaded.n_out, spec.where(problem.section))
    return natural_from_gains(float(law.kp[0]), float(law.kd[0])).zeta


def sweep_mm(
    evaluator: MMEvaluator,
    omega0: np.ndarray,
    zeta: float,
    *,
    tau_limit: float | tuple[float, ...] | None = None,
    settling_limit: float | None = None,
) -> MMSweep:
    """The part's law at every ω0 of the grid (its ``zeta`` and cost; its kp, kd, h, ρ cleared), one whole task
    each, as one batch (``evaluator.workers`` processes)."""
    problem = evaluator.problem
    spec = spec_for(problem)
    config = _section(spec, problem).config
    names = {f.name for f in dataclasses.fields(config)}
    if "omega0" not in names:
        raise spec.error(problem.section, "kind", "the sweep sets omega0: this law has none (use fl-mpc)")
    clear = {name: None for name in ("kp", "kd", "h", "rho") if name in names}
    omega0 = np.asarray(omega0, dtype=float).ravel()
    if omega0.size == 0:
        raise ParameterError("the omega0 grid is empty")
    m = evaluator([{**clear, "omega0": float(w), "zeta": float(zeta)} for w in omega0])
    kp, kd = m.kp.copy(), m.kd.copy()
    kp[m.diverged] = kd[m.diverged] = np.nan
    cost = getattr(config, "cost", "velocity")
    res = sweep_result(
        omega0, zeta, cost, kp, kd, m.tau_max, m.tau_min, m.settling_time, m.diverged, tau_limit, settling_limit
    )
    return MMSweep(res, m)


@dataclass(frozen=True)
class MMSweep:
    """The sweep of a part (:func:`sweep_mm`): the shared :class:`~mmpc.tune.SweepResult` (feasible band, choice,
    figures) and every ω0's run metrics (the end effector's final error among them)."""

    sweep: SweepResult
    candidates: MMCandidates
