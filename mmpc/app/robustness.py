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

``--checkpoint FILE`` (``run_study(..., checkpoint=FILE)``) keeps every finished sample in FILE (rewritten
atomically after each one) and, when FILE exists, runs only the samples it lacks: an interrupted study resumes
and ends with the same numbers as an uninterrupted one. FILE is a pickle of this spec's samples (the spec's
sections, the seed and the study's configuration must match, else it is refused): load only files you wrote.
"""

from __future__ import annotations

import dataclasses
import json
import math
import pickle
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mmpc.app.comparables import Candidate
from mmpc.app.jsonio import jsonable
from mmpc.app.registry import LawReport
from mmpc.app.robustness_samples import (
    Limits,
    Outcome,
    SampleResult,
    SampleTask,
    StudyConfig,
    draw_perturbation,
    robustness_sample,
    sample_task,
)
from mmpc.app.spec import Spec
from mmpc.app.tasks.joint import build_controller, joint_metrics, simulate_joint
from mmpc.errors import DivergenceError, MmpcError, ParameterError
from mmpc.metrics import BandMode
from mmpc.sim import SimSettings
from mmpc.tune.parallel import check_jobs

__all__ = [
    "ControllerSummary",
    "Nominal",
    "Study",
    "collect_samples",
    "load_checkpoint",
    "run_study",
    "sample_json",
    "save_checkpoint",
    "study_json",
    "wilson_interval",
]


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
    steady_error_median: float  # [rad]: the mean error over the last 10 % of the run
    steady_error_worst: float
    payload_error_median: float | None  # |estimate − true| [kg] of an adaptive controller's last body; else None
    payload_error_worst: float | None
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


@dataclass(frozen=True)
class Nominal:
    """A controller on the task as written (unperturbed): settling time [s] (None: not settled), max |τ| [N m]
    (None: the run diverged), and the report of its gains."""

    settling_time: float | None
    max_abs_tau: float | None
    report: LawReport


def _nominal(cand: Candidate, t: SampleTask) -> Nominal:
    built = build_controller(t.task, cand.controller)
    try:
        m = joint_metrics(t.task, simulate_joint(t.task, built.controller))
    except DivergenceError:
        return Nominal(None, None, built.report)
    settling = None if None in m.settling_time else max(x for x in m.settling_time if x is not None)
    return Nominal(settling, m.max_abs_tau, built.report)


def _stats(x: list[float]) -> tuple[float, float]:
    return float(np.median(x)), float(np.max(x))


def _payload_stats(col: list[Outcome]) -> tuple[float | None, float | None]:
    errors = [abs(o.payload_error) for o in col if o.payload_error is not None]
    return _stats(errors) if errors else (None, None)


def _summarise(cand: Candidate, col: list[Outcome], nominal: Nominal) -> ControllerSummary:
    n, k = len(col), sum(o.success for o in col)
    rates = (k / n, wilson_interval(k, n), sum(o.settled for o in col) / n, sum(o.within_limits for o in col) / n)
    return ControllerSummary(
        *(cand.label, cand.kind, cand.how, nominal.report.kp, nominal.report.kd, n),
        *(*rates, sum(o.diverged for o in col)),
        *_median_worst([o.settling_time for o in col]),
        *_stats([o.max_abs_tau for o in col]),
        *_stats([o.final_error for o in col]),
        *_stats([o.steady_error for o in col]),
        *_payload_stats(col),
        nominal.settling_time,
        nominal.max_abs_tau,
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
    band_mode: BandMode
    settings: SimSettings  # the spec's (before the study's noise and delay)
    controllers: tuple[ControllerSummary, ...]
    results: tuple[SampleResult, ...]


_CHECKPOINT_FORMAT = "mmpc-robustness-checkpoint/2"


def _study_key(spec: Spec, seed: int, config: StudyConfig) -> str:
    """What a checkpoint's samples depend on: the spec's sections, the seed, the perturbations."""
    return json.dumps([spec.sections, seed, dataclasses.asdict(config)], sort_keys=True, default=str)


def load_checkpoint(path: Path, key: str) -> dict[int, Any]:
    """The finished samples {index: result} of a study's checkpoint file, which must have been written for the
    study ``key`` (what its samples depend on); else a one-line MmpcError naming the file."""
    try:
        with path.open("rb") as fh:
            data = pickle.load(fh)
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError, ValueError) as exc:
        raise MmpcError(f"{path}: not a robustness checkpoint ({type(exc).__name__}: {exc})") from None
    if not isinstance(data, dict) or data.get("format") != _CHECKPOINT_FORMAT:
        raise MmpcError(f"{path}: not a robustness checkpoint (no {_CHECKPOINT_FORMAT} header)")
    if data.get("key") != key:
        raise MmpcError(
            f"{path}: a checkpoint of another study (spec, seed or perturbations differ); delete it or choose another"
        )
    return dict(data["results"])


def save_checkpoint(path: Path, key: str, done: dict[int, Any]) -> None:
    """Write the finished samples of study ``key`` to ``path`` atomically (:func:`load_checkpoint` reads them)."""
    from mmpc.atomic import write_atomically

    data = {"format": _CHECKPOINT_FORMAT, "key": key, "results": done}
    write_atomically(path, lambda fh: pickle.dump(data, fh, protocol=pickle.HIGHEST_PROTOCOL), "the checkpoint")


def collect_samples(
    run: Callable[[int], Any], samples: int, jobs: int, checkpoint: str | Path | None, key: str
) -> list[Any]:
    """``run(i)`` for i = 0 .. samples − 1 over ``jobs`` joblib processes (1: in this process), each result kept in
    ``checkpoint`` (study ``key``) as soon as it is there, and the samples found there not run again."""
    path = None if checkpoint is None else Path(checkpoint)
    done = load_checkpoint(path, key) if path is not None and path.exists() else {}
    todo = [i for i in range(samples) if i not in done]
    if jobs == 1 or len(todo) <= 1:
        finished: Any = (run(i) for i in todo)
    else:
        from joblib import Parallel, delayed

        parallel = Parallel(n_jobs=jobs, return_as="generator")  # in order, each as soon as it is there
        finished = parallel(delayed(run)(i) for i in todo)
    for i, r in zip(todo, finished, strict=True):
        done[i] = r
        if path is not None:
            save_checkpoint(path, key, done)
    return [done[i] for i in range(samples)]


def run_study(
    spec: Spec,
    samples: int,
    seed: int = 0,
    config: StudyConfig | None = None,
    jobs: int | None = None,
    checkpoint: str | Path | None = None,
) -> Study:
    """Samples 0 .. samples − 1 over ``jobs`` joblib processes (default: all cores when samples >= 4);
    ``checkpoint``: a file keeping the finished samples, resumed from when it exists (module docstring)."""
    if isinstance(samples, bool) or not (isinstance(samples, int) and samples >= 1):
        raise ParameterError(f"--samples = {samples!r} must be an integer >= 1")
    draw_perturbation(seed, 0, 1)  # checks the seed before anything runs
    config = config or StudyConfig()
    t = sample_task(spec, config)
    nominal = [_nominal(c, t) for c in t.candidates]  # also builds every comparable once
    jobs = (-1 if samples >= 4 else 1) if jobs is None else check_jobs(jobs)
    key = _study_key(spec, seed, config)
    results = collect_samples(lambda i: robustness_sample(spec, seed, i, config), samples, jobs, checkpoint, key)
    rows = tuple(_summarise(c, [r.outcomes[j] for r in results], nominal[j]) for j, c in enumerate(t.candidates))
    jt = t.task
    return Study(
        str(spec.path), seed, samples, t.config, t.limits, jt.band, jt.band_mode, jt.settings, rows, tuple(results)
    )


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
