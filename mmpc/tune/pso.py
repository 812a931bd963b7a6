r"""COPSO: constrained particle swarm optimization of the PD gains (thesis sect. 4.5, eq. 4.7–4.11, sect. 4.7).

The swarm (eq. 4.7–4.8): N particles x_i in a box [lower, upper] ⊂ R^d with velocities v_i,

    v_i(k+1) = w_k v_i(k) + c1 r1 (P_i − x_i(k)) + c2 r2 (P_g − x_i(k)),   x_i(k+1) = x_i(k) + v_i(k+1),

r1, r2 ~ U(0, 1) drawn per particle and dimension, the inertia w_k decreasing linearly from w_max = 0.9 to
w_min = 0.4, c1 = c2 = 2, N = 100, 50 iterations (sect. 4.7). Two details the thesis leaves open, fixed here:
velocities are clamped to ±``v_max_fraction`` × (upper − lower) (without a clamp c1 = c2 = 2 and w = 0.9
make the swarm explode), and a particle leaving the box is put back on its wall with that velocity
component zeroed. "Iterations" counts swarm evaluations, the initial one included: 100 × 50 = 5000 runs.

Constraints by Deb's feasibility rules (Deb, 2000), the "C" of COPSO: every evaluation returns a fitness and
a total violation g ≥ 0 (0 = feasible), and a is better than b when

1. a is feasible and b is not, or
2. both are feasible and f(a) < f(b), or
3. both are infeasible and g(a) < g(b) (ties broken by f),

i.e. the lexicographic order on (g, f) (:func:`deb_better`). No penalty weight is needed. NaN counts as +inf.

For the arm (:func:`tune_gains`), x = (kp_1..kp_n, kd_1..kd_n) (or one (kp, kd) for all joints), the fitness
is eq. 4.9, δ = Σe² + Σė² over the nonlinear closed-loop run (the batch simulator, one batch per iteration),
and g sums normalised violations: Σ_i max(0, max|τ_i|/τ_max − 1) + Σ_i max(0, T_i/T_max − 1) + identifiability
(the gains must have an (h, ρ) of the chosen cost: kd² ≥ 2 kp for "velocity", ≤ for "effort", eq. 4.11
corrected), a joint that has not settled counting T_i = duration × |e_end|/band. The optimum's (h, ρ) comes
from :func:`~mmpc.control.gains.horizon_from_gains`. The base's counterpart (eq. 4.10, the gains of the
differential drive's point C) runs :func:`copso` on batches of whole kernel runs (``mmpc.app.base_tune``), and
so do the mobile manipulator's arm and base on the whole two-phase task (``mmpc.app.mm_tune``).

Randomness: one ``numpy.random.default_rng(SeedSequence(seed))`` in the calling process draws everything;
evaluations are deterministic, so serial, joblib and Dask runs give bit-identical results.

Checkpoints (``copso(..., checkpoint=FILE)``, ``mmpc tune --method pso --checkpoint FILE``): after each
iteration the swarm (positions, velocities, personal bests, the history so far) and the generator's state are
written to FILE atomically (an ``.npz``; a reader sees the previous iteration's file or this one's). A run given
an existing FILE resumes after its last iteration and ends bit for bit as the uninterrupted run with the same
seed; a FILE of another problem, seed, box or swarm is refused. The file is kept at the end (resuming a
finished run returns its result).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from mmpc.control.gains import COSTS, Horizon, horizon_from_gains
from mmpc.errors import MmpcError, ParameterError
from mmpc.sim.batch import BatchMetrics
from mmpc.tune.parallel import Evaluator, TuningProblem
from mmpc.validate import integer, require

__all__ = [
    "ArmConstraints",
    "Evaluation",
    "GainBounds",
    "GainTuning",
    "PSOResult",
    "PSOSettings",
    "arm_evaluation",
    "copso",
    "deb_better",
    "plot_convergence",
    "tune_gains",
]


@dataclass(frozen=True)
class PSOSettings:
    """Swarm parameters (sect. 4.7 defaults)."""

    particles: int = 100
    iterations: int = 50
    w_max: float = 0.9
    w_min: float = 0.4
    c1: float = 2.0
    c2: float = 2.0
    v_max_fraction: float = 0.2

    def __post_init__(self) -> None:
        for name in ("particles", "iterations"):
            integer(f"pso.{name}", getattr(self, name), 1)
        for name in ("w_max", "w_min", "c1", "c2", "v_max_fraction"):
            value = getattr(self, name)
            ok = isinstance(value, int | float) and math.isfinite(value) and value >= 0
            require(ok, ParameterError, f"pso.{name} = {value!r} must be a finite number >= 0")
        require(self.w_min <= self.w_max, ParameterError, f"pso.w_min = {self.w_min} must be <= w_max = {self.w_max}")
        require(self.v_max_fraction != 0, ParameterError, "pso.v_max_fraction must be > 0")

    def inertia(self, update: int) -> float:
        """w of velocity update ``update`` = 0 .. iterations − 2, linear from w_max to w_min."""
        last = max(self.iterations - 2, 1)
        return self.w_max - (self.w_max - self.w_min) * min(update, last) / last


class Evaluation(NamedTuple):
    """Fitness (N,) and total constraint violation (N,) ≥ 0 of N candidates."""

    fitness: np.ndarray
    violation: np.ndarray


def deb_better(f_a: np.ndarray, g_a: np.ndarray, f_b: np.ndarray, g_b: np.ndarray) -> np.ndarray:
    """Deb's rules: True where candidate a beats b (lexicographic on (violation, fitness); NaN = +inf)."""
    f_a, g_a, f_b, g_b = (np.nan_to_num(np.asarray(x, float), nan=np.inf) for x in (f_a, g_a, f_b, g_b))
    return (g_a < g_b) | ((g_a == g_b) & (f_a < f_b))


def _best(f: np.ndarray, g: np.ndarray) -> int:
    """Index of the best candidate by Deb's rules (lowest index on a tie)."""
    f, g = np.nan_to_num(f, nan=np.inf), np.nan_to_num(g, nan=np.inf)
    return int(np.lexsort((np.arange(f.size), f, g))[0])


@dataclass(frozen=True)
class PSOResult:
    """The best particle and the convergence history (one entry per swarm evaluation).

    Attributes:
        x: best position (d,); fitness, violation: its values.
        best_fitness, best_violation: the global best after each evaluation (iterations,).
        feasible_fraction: share of the swarm that was feasible at each evaluation (iterations,).
        evaluations: candidates evaluated.
    """

    x: np.ndarray
    fitness: float
    violation: float
    best_fitness: np.ndarray
    best_violation: np.ndarray
    feasible_fraction: np.ndarray
    evaluations: int

    @property
    def feasible(self) -> bool:
        return self.violation == 0.0


def _box(lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.asarray(lower, float).ravel(), np.asarray(upper, float).ravel()
    shaped = lo.shape == hi.shape and lo.size > 0
    require(shaped, ParameterError, f"lower {lo.shape} and upper {hi.shape} bounds must be non-empty and of one size")
    ok = np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)
    require(ok, ParameterError, f"bounds must be finite with upper > lower (got {lo.tolist()}, {hi.tolist()})")
    return lo, hi


_SWARM = ("x", "v", "p_x", "p_f", "p_g", "best_f", "best_g", "feasible")


def _fingerprint(lo: np.ndarray, hi: np.ndarray, settings: PSOSettings, seed: int, key: str) -> dict[str, Any]:
    """What a checkpoint must match to be resumed (JSON-comparable)."""
    return {"settings": asdict(settings), "seed": seed, "lower": lo.tolist(), "upper": hi.tolist(), "problem": key}


def _save(path: Path, k: int, state: dict[str, np.ndarray], rng: np.random.Generator, fp: dict[str, Any]) -> None:
    from mmpc.atomic import write_atomically

    meta = json.dumps({"format": "mmpc-copso-checkpoint/1", "iteration": k, "rng": rng.bit_generator.state, **fp})
    savez: Any = np.savez  # (its keyword arrays are not typed apart from its options)
    write_atomically(path, lambda fh: savez(fh, meta=np.array(meta), **state), "the COPSO checkpoint")


def _load(path: Path, fp: dict[str, Any]) -> tuple[int, dict[str, np.ndarray], dict[str, Any]]:
    """(last iteration done, swarm arrays, generator state) of a checkpoint that matches ``fp``."""
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            state = {name: z[name] for name in _SWARM}
    except (OSError, ValueError, KeyError, json.JSONDecodeError) as exc:
        raise MmpcError(f"{path}: not a COPSO checkpoint ({' '.join(str(exc).split())})") from None
    if not isinstance(meta, dict) or meta.get("format") != "mmpc-copso-checkpoint/1":
        raise MmpcError(f"{path}: not a COPSO checkpoint (no mmpc-copso-checkpoint/1 header)")
    differ = [name for name in fp if meta.get(name) != fp[name]]
    if differ:
        raise MmpcError(
            f"{path}: a checkpoint of another run (its {', '.join(differ)} differ); delete it or choose another file"
        )
    return int(meta["iteration"]), state, meta["rng"]


def copso(
    evaluate: Callable[[np.ndarray], Evaluation],
    lower: np.ndarray,
    upper: np.ndarray,
    settings: PSOSettings = PSOSettings(),
    seed: int = 0,
    *,
    progress: bool = False,
    callback: Callable[[int, np.ndarray, Evaluation], None] | None = None,
    checkpoint: str | Path | None = None,
    checkpoint_key: str = "",
) -> PSOResult:
    """Minimise ``evaluate`` over the box by a constrained PSO (eq. 4.7–4.8 + Deb's rules).

    Args:
        evaluate: (N, d) positions → :class:`Evaluation`; called once per iteration with the whole swarm.
        lower, upper: the box (d,).
        settings: swarm parameters.
        seed: seeds ``numpy.random.SeedSequence``; the same seed gives the same result.
        progress: show a tqdm bar with the best fitness.
        callback: called after each evaluation with (iteration, positions, evaluation).
        checkpoint: a file saving the swarm after each iteration, resumed from when it exists (module docstring).
        checkpoint_key: what else the checkpoint must match to be resumed (the problem, as text).

    Returns:
        :class:`PSOResult`.
    """
    lo, hi = _box(lower, upper)
    n, d = settings.particles, lo.size
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    span = hi - lo
    v_max = settings.v_max_fraction * span
    x = lo + rng.random((n, d)) * span
    v = (2.0 * rng.random((n, d)) - 1.0) * v_max
    best_f, best_g, feasible = (np.empty(settings.iterations) for _ in range(3))
    path = None if checkpoint is None else Path(checkpoint)
    fp = _fingerprint(lo, hi, settings, seed, checkpoint_key)
    start = 0  # the first iteration to run
    if path is not None and path.exists():
        last, state, rng_state = _load(path, fp)
        x, v, p_x, p_f, p_g = (state[name].copy() for name in ("x", "v", "p_x", "p_f", "p_g"))
        best_f[:], best_g[:], feasible[:] = state["best_f"], state["best_g"], state["feasible"]
        rng.bit_generator.state = rng_state
        g = _best(p_f, p_g)
        start = last + 1
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=settings.iterations, initial=start, desc="COPSO", unit="it", leave=False)

    def run(k: int, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ev = evaluate(x)
        f = np.nan_to_num(np.asarray(ev.fitness, float), nan=np.inf)
        viol = np.nan_to_num(np.asarray(ev.violation, float), nan=np.inf)
        if f.shape != (n,) or viol.shape != (n,):
            raise ParameterError(f"evaluate returned shapes {f.shape}, {viol.shape}; expected ({n},)")
        if callback is not None:
            callback(k, x, Evaluation(f, viol))
        return f, viol

    def log(k: int, viol: np.ndarray) -> None:
        best_f[k], best_g[k], feasible[k] = p_f[g], p_g[g], np.mean(viol == 0.0)
        if bar is not None:
            bar.set_postfix(best=f"{p_f[g]:.5g}", violation=f"{p_g[g]:.3g}", refresh=False)
            bar.update(1)
        if path is not None:
            arrays = (x, v, p_x, p_f, p_g, best_f, best_g, feasible)
            _save(path, k, dict(zip(_SWARM, arrays, strict=True)), rng, fp)

    try:
        if start == 0:
            f, viol = run(0, x)
            p_x, p_f, p_g = x.copy(), f, viol
            g = _best(p_f, p_g)
            log(0, viol)
        for k in range(max(start, 1), settings.iterations):
            r1, r2 = rng.random((n, d)), rng.random((n, d))
            v = settings.inertia(k - 1) * v + settings.c1 * r1 * (p_x - x) + settings.c2 * r2 * (p_x[g] - x)
            np.clip(v, -v_max, v_max, out=v)
            x = x + v
            out = (x < lo) | (x > hi)
            np.clip(x, lo, hi, out=x)
            v[out] = 0.0
            f, viol = run(k, x)
            better = deb_better(f, viol, p_f, p_g)
            p_x[better], p_f[better], p_g[better] = x[better], f[better], viol[better]
            g = _best(p_f, p_g)
            log(k, viol)
    finally:
        if bar is not None:
            bar.close()
    return PSOResult(
        x=p_x[g].copy(),
        fitness=float(p_f[g]),
        violation=float(p_g[g]),
        best_fitness=best_f,
        best_violation=best_g,
        feasible_fraction=feasible,
        evaluations=n * settings.iterations,
    )


# --- the arm's gains -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GainBounds:
    """Search box of the gains: kp in [kp_min, kp_max] [1/s²], kd in [kd_min, kd_max] [1/s] (every joint).

    The defaults contain Table 4.1 (kp 17–25, kd 7–10) with room on both sides.
    """

    kp_min: float = 1.0
    kp_max: float = 100.0
    kd_min: float = 1.0
    kd_max: float = 30.0

    def __post_init__(self) -> None:
        for lo, hi, name in ((self.kp_min, self.kp_max, "kp"), (self.kd_min, self.kd_max, "kd")):
            ok = math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi
            require(ok, ParameterError, f"{name} bounds [{lo}, {hi}] must be finite with 0 < min < max")


@dataclass(frozen=True)
class ArmConstraints:
    """|τ_i| ≤ tau_max [N m], settling T_i ≤ settling_max [s] (None: not constrained), identifiable gains."""

    tau_max: float | tuple[float, ...] | None = None  # one value, or one per joint
    settling_max: float | None = None
    identifiable: bool = True

    def __post_init__(self) -> None:
        for name in ("tau_max", "settling_max"):
            value = getattr(self, name)
            values = [] if value is None else np.atleast_1d(np.asarray(value, dtype=float)).tolist()
            ok = all(math.isfinite(v) and v > 0 for v in values)
            require(ok, ParameterError, f"{name} = {value!r} must be > 0")


def _settling_for_constraint(m: BatchMetrics, problem: TuningProblem) -> np.ndarray:
    """Settling time, with an unsettled joint counted as duration × |e_end| / band (≥ duration)."""
    step = np.abs(problem.goal - np.asarray(problem.q0, float))
    tol = problem.band * step if problem.band_mode == "relative" else np.full_like(step, problem.band)
    with np.errstate(divide="ignore", invalid="ignore"):
        unsettled = m.duration * np.abs(m.final_error) / tol
    return np.where(np.isnan(m.settling_time), unsettled, m.settling_time)


def arm_evaluation(
    m: BatchMetrics, kp: np.ndarray, kd: np.ndarray, problem: TuningProblem, constraints: ArmConstraints
) -> Evaluation:
    """Eq. 4.9 fitness and the total normalised violation of each candidate (module docstring)."""
    g = np.zeros(m.size)
    if constraints.tau_max is not None:
        peak = np.maximum(np.abs(m.tau_min), np.abs(m.tau_max))
        g += np.maximum(peak / np.asarray(constraints.tau_max, dtype=float) - 1.0, 0.0).sum(axis=1)
    if constraints.settling_max is not None:
        ts = _settling_for_constraint(m, problem)
        g += np.maximum(ts / constraints.settling_max - 1.0, 0.0).sum(axis=1)
    if constraints.identifiable:
        ratio = kd * kd / (2.0 * kp)
        g += (np.maximum(1.0 - ratio, 0.0) if problem.cost == "velocity" else np.maximum(ratio - 1.0, 0.0)).sum(1)
    g = np.where(m.diverged, np.inf, np.nan_to_num(g, nan=np.inf))
    return Evaluation(m.fitness, g)


@dataclass(frozen=True)
class GainTuning:
    """COPSO's answer for an arm: gains per joint, their (h, ρ), the best run's metrics, the history."""

    kp: np.ndarray
    kd: np.ndarray
    horizons: list[Horizon | None]
    cost: str
    metrics: BatchMetrics  # of the best candidate (size 1)
    pso: PSOResult
    constraints: ArmConstraints
    seed: int

    def margins(self) -> dict[str, list[float] | None]:
        """tau_max − max|τ_i| [N m] and settling_max − T_i [s] per joint (positive: satisfied)."""
        m = self.metrics
        peak = np.maximum(np.abs(m.tau_min[0]), np.abs(m.tau_max[0]))
        c = self.constraints
        return {
            "tau": None if c.tau_max is None else (np.asarray(c.tau_max, dtype=float) - peak).tolist(),
            "settling": None if c.settling_max is None else (c.settling_max - m.settling_time[0]).tolist(),
        }


def tune_gains(
    problem: TuningProblem,
    evaluator: Evaluator,
    bounds: GainBounds = GainBounds(),
    constraints: ArmConstraints = ArmConstraints(),
    settings: PSOSettings = PSOSettings(),
    seed: int = 0,
    *,
    per_joint: bool = True,
    progress: bool = False,
    checkpoint: str | Path | None = None,
) -> GainTuning:
    """COPSO over (kp, kd) of every joint (``per_joint``) or one pair for all, on the problem's closed loop.

    ``checkpoint``: a file to save the swarm to after each iteration and resume from (:func:`copso`).
    """
    if problem.cost not in COSTS:
        raise ParameterError(f"cost = {problem.cost!r} is not one of {COSTS}")
    n = problem.n
    m_dim = n if per_joint else 1
    lower = np.r_[np.full(m_dim, bounds.kp_min), np.full(m_dim, bounds.kd_min)]
    upper = np.r_[np.full(m_dim, bounds.kp_max), np.full(m_dim, bounds.kd_max)]

    def gains(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        kp, kd = x[:, :m_dim], x[:, m_dim:]
        if not per_joint:
            kp, kd = np.repeat(kp, n, axis=1), np.repeat(kd, n, axis=1)
        return np.ascontiguousarray(kp), np.ascontiguousarray(kd)

    def evaluate(x: np.ndarray) -> Evaluation:
        kp, kd = gains(x)
        return arm_evaluation(evaluator(kp, kd), kp, kd, problem, constraints)

    p = problem
    key = repr((p.source, np.asarray(p.q0).tolist(), p.goal.tolist(), p.settings, p.plant, p.band, p.band_mode))
    key += repr((p.cost, constraints, per_joint))
    result = copso(evaluate, lower, upper, settings, seed, progress=progress, checkpoint=checkpoint, checkpoint_key=key)
    kp, kd = gains(result.x[None, :])
    best = evaluator(kp, kd)
    horizons: list[Horizon | None] = []
    for a, b in zip(kp[0], kd[0], strict=True):
        try:
            horizons.append(horizon_from_gains(float(a), float(b), problem.cost))
        except MmpcError:
            horizons.append(None)  # outside the cost's damping domain (only when identifiable=False)
    return GainTuning(kp[0], kd[0], horizons, problem.cost, best, result, constraints, seed)


def plot_convergence(result: PSOResult, path: Path, title: str = "COPSO fitness convergence") -> Path:
    """Best fitness per iteration (Figs. 4.3 / 4.5), infeasible iterations marked; written atomically."""
    from mmpc.tune.sweep import new_figure, write_figure

    fig = new_figure()
    ax = fig.axes[0]
    it = np.arange(1, result.best_fitness.size + 1)
    ok = result.best_violation == 0.0
    ax.plot(it, result.best_fitness, color="#0072B2", lw=1.5, label="best fitness (eq. 4.9)")
    if np.any(~ok):
        ax.plot(it[~ok], result.best_fitness[~ok], "x", color="#D55E00", label="best still infeasible")
    if np.all(np.isfinite(result.best_fitness)) and np.all(result.best_fitness > 0):
        ax.set_yscale("log")
    ax.set_xlabel("iteration")
    ax.set_ylabel("fitness δ = Σe² + Σė²")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    return write_figure(fig, path)
