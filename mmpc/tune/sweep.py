r"""Graphical tuning (thesis sect. 2.6.3, Figs. 2.25–2.27; sect. 3.4.3, Figs. 3.7–3.9): sweep ω0, read the band.

For each ω0 of a grid, with the damping ζ and the cost of the spec, the predictive law's gains
(eq. 2.90–2.91 → eq. 2.85, or eq. 2.41–2.44 → eq. 2.38: kp = ω0², kd = 2ζω0) drive the nonlinear closed loop
(all ω0 in one batch, :func:`mmpc.sim.batch.simulate_batch`; the feed-forward gain is 1, the spec default
``effort_on = "tracking"``, which only matters for a moving reference). Per ω0 and joint it records the largest and the
smallest applied torque and the measured settling time (last exit from the band, :mod:`mmpc.metrics`), plus
the thesis's envelope estimate eq. 2.93, T = −ln(0.05 √(1 − ζ²)) / (ζ ω0), which the thesis used instead of a
measurement.

Feasible: max_i τ_i,max ≤ τ_max, min_i τ_i,min ≥ −τ_max and max_i T_i ≤ T_max (each only when given), and
the run did not diverge. The feasible grid points form intervals (maximal runs of consecutive feasible
points, reported by their first and last ω0). Choice rule: the largest feasible ω0 — the fastest response the
torque limit allows; it is the thesis's rule in both places it tunes this way (ω0 = 2.79 in 2.7 ≤ ω0 ≤ 2.8,
sect. 2.6.3; ω0 = 9 in 4.8 ≤ ω0 ≤ 9, sect. 3.4.3). The same intervals with eq. 2.93 in place of the measured
settling time are reported as ``thesis_intervals``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mmpc.atomic import write_atomically
from mmpc.control.gains import gains_from_horizon, horizon_from_natural, settling_time_estimate
from mmpc.errors import MmpcError, ParameterError
from mmpc.tune.parallel import Evaluator, TuningProblem
from mmpc.validate import require

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["SweepResult", "feasible_intervals", "new_figure", "omega0_grid", "plot_sweep", "sweep_omega0"]


def omega0_grid(text: str) -> np.ndarray:
    """``"START:STOP:STEP"`` [rad/s] → the grid START, START+STEP, ..., STOP (inclusive, to 1e-9 of a step)."""
    parts = text.split(":")
    try:
        start, stop, step = (float(p) for p in parts)
    except ValueError:
        raise ParameterError(f"--omega0 {text!r}: expected START:STOP:STEP, e.g. 1:10:0.05") from None
    ok = all(math.isfinite(x) for x in (start, stop, step)) and 0 < start <= stop and step > 0
    require(ok, ParameterError, f"--omega0 {text!r}: need 0 < START <= STOP and STEP > 0")
    count = math.floor((stop - start) / step + 1e-9) + 1
    require(count <= 100_000, ParameterError, f"--omega0 {text!r}: {count} points (at most 100000)")
    return start + step * np.arange(count)


def feasible_intervals(omega0: np.ndarray, feasible: np.ndarray) -> list[tuple[float, float]]:
    """Maximal runs of consecutive feasible grid points, as (first ω0, last ω0)."""
    out: list[tuple[float, float]] = []
    start = None
    for i, ok in enumerate(feasible):
        if ok and start is None:
            start = i
        if start is not None and (not ok or i == len(feasible) - 1):
            end = i if ok else i - 1
            out.append((float(omega0[start]), float(omega0[end])))
            start = None
    return out


@dataclass(frozen=True)
class SweepResult:
    """The sweep: per ω0 (K,) and joint (n).

    Attributes:
        omega0: the grid [rad/s]; zeta, cost: the law's damping and cost; kp, kd: (K, n) gains.
        tau_max, tau_min: (K, n) extrema of the applied torque [N m].
        settling_time: (K, n) measured [s] (NaN: not settled by the end of the run).
        settling_estimate: (K,) eq. 2.93 [s] (NaN unless 0 < ζ < 1).
        diverged: (K,) bool.
        tau_limit, settling_limit: the constraints (None: not constrained).
        feasible, thesis_feasible: (K,) bool, with the measured / eq. 2.93 settling time.
    """

    omega0: np.ndarray
    zeta: float
    cost: str
    kp: np.ndarray
    kd: np.ndarray
    tau_max: np.ndarray
    tau_min: np.ndarray
    settling_time: np.ndarray
    settling_estimate: np.ndarray
    diverged: np.ndarray
    tau_limit: float | tuple[float, ...] | None
    settling_limit: float | None
    feasible: np.ndarray
    thesis_feasible: np.ndarray

    @property
    def intervals(self) -> list[tuple[float, float]]:
        return feasible_intervals(self.omega0, self.feasible)

    @property
    def thesis_intervals(self) -> list[tuple[float, float]]:
        return feasible_intervals(self.omega0, self.thesis_feasible)

    @property
    def choice(self) -> float | None:
        """The largest feasible ω0 (module docstring), None when none is feasible."""
        idx = np.flatnonzero(self.feasible)
        return float(self.omega0[idx[-1]]) if idx.size else None

    def index(self, omega0: float) -> int:
        return int(np.argmin(np.abs(self.omega0 - omega0)))


def feasible_mask(
    tau_max: np.ndarray,
    tau_min: np.ndarray,
    settling: np.ndarray,
    diverged: np.ndarray,
    tau_limit: float | tuple[float, ...] | None,
    settling_limit: float | None,
) -> np.ndarray:
    """(K,) bool: run k did not diverge, kept |τ| ≤ ``tau_limit`` [N m] (one, or one per output) and settled every
    output within ``settling_limit`` [s] (None: that limit is not checked; an unsettled output, NaN, fails it).

    ``tau_max``, ``tau_min``, ``settling``: (K, n) per run and output; ``diverged``: (K,) bool.
    """
    ok = ~diverged
    if tau_limit is not None:  # one limit, or one per output
        lim = np.asarray(tau_limit, dtype=float)
        ok &= np.all(tau_max <= lim, axis=1) & np.all(tau_min >= -lim, axis=1)
    if settling_limit is not None:
        with np.errstate(invalid="ignore"):
            ok &= np.nan_to_num(settling, nan=np.inf).max(axis=1) <= settling_limit
    return ok


_feasible = feasible_mask  # the old name, until mmpc.app.base_sweep imports feasible_mask (tests/test_api.py)


def sweep_omega0(
    problem: TuningProblem,
    evaluator: Evaluator,
    omega0: np.ndarray,
    zeta: float,
    *,
    tau_limit: float | tuple[float, ...] | None = None,
    settling_limit: float | None = None,
) -> SweepResult:
    """Run the closed loop for every ω0 of the grid (one batch, or the evaluator's chunks) and read the band.

    Args:
        problem: the arm, the move and the simulation settings.
        evaluator: where the batch runs (:func:`mmpc.tune.parallel.make_evaluator`).
        omega0: the grid (K,) [rad/s].
        zeta: damping ratio of the law (in the domain of ``problem.cost``).
        tau_limit: |τ_i| ≤ tau_limit [N m], one value or one per joint (None: not constrained).
        settling_limit: T_i ≤ settling_limit [s] (None: not constrained).

    Raises:
        ParameterError: an empty grid, or (ω0, ζ) outside the cost's domain.
    """
    omega0 = np.asarray(omega0, dtype=float).ravel()
    if omega0.size == 0:
        raise ParameterError("the omega0 grid is empty")
    n = problem.n
    kp, kd = np.empty((omega0.size, n)), np.empty((omega0.size, n))
    for i, w in enumerate(omega0):  # the path of `mmpc run` for fl-mpc with omega0 + zeta
        hz = horizon_from_natural(float(w), zeta, problem.cost)
        kp[i], kd[i] = gains_from_horizon(hz.h, hz.rho, problem.cost)
    m = evaluator(kp, kd)
    try:
        estimate = np.array([settling_time_estimate(w, zeta) for w in omega0])
    except MmpcError:
        estimate = np.full(omega0.size, np.nan)  # eq. 2.93 is for 0 < ζ < 1 only
    feasible = feasible_mask(m.tau_max, m.tau_min, m.settling_time, m.diverged, tau_limit, settling_limit)
    thesis = feasible_mask(
        m.tau_max, m.tau_min, np.repeat(estimate[:, None], n, axis=1), m.diverged, tau_limit, settling_limit
    )
    return SweepResult(
        omega0=omega0,
        zeta=float(zeta),
        cost=problem.cost,
        kp=kp,
        kd=kd,
        tau_max=m.tau_max,
        tau_min=m.tau_min,
        settling_time=m.settling_time,
        settling_estimate=estimate,
        diverged=m.diverged,
        tau_limit=tau_limit,
        settling_limit=settling_limit,
        feasible=feasible,
        thesis_feasible=thesis,
    )


# --- figures -------------------------------------------------------------------------------------------

_COLOURS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442", "#000000")


def new_figure(width: float = 7.0, height: float = 4.2) -> Figure:
    """A matplotlib Figure on the Agg canvas, outside pyplot (nothing to close, no display needed)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    fig.add_subplot(1, 1, 1)
    return fig


def write_figure(fig: Figure, path: Path) -> Path:
    """Save ``fig`` to ``path`` (format from the suffix) atomically (:func:`mmpc.atomic.write_atomically`)."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    metadata = {"Date": None} if fmt in ("svg", "pdf") else None
    write_atomically(path, lambda fh: fig.savefig(fh, format=fmt, dpi=110, metadata=metadata), "the figure")
    return path


def _shade(ax: Axes, result: SweepResult) -> None:
    for i, (a, b) in enumerate(result.intervals):
        half = 0.5 * (result.omega0[1] - result.omega0[0]) if result.omega0.size > 1 else 0.0
        ax.axvspan(a - half, b + half, color="#009E73", alpha=0.15, lw=0, label="feasible" if i == 0 else None)
    if result.choice is not None:
        ax.axvline(result.choice, color="#009E73", lw=1.0, ls=":", label=f"choice ω0 = {result.choice:.4g}")


def plot_sweep(result: SweepResult, directory: Path, label: str = "") -> list[Path]:
    """Figs. 2.25–2.27: max torque, min torque, settling time vs ω0, constraints and feasible band; PNG + SVG."""
    directory = Path(directory)
    prefix = f"{label}_" if label else ""
    paths: list[Path] = []
    n = result.tau_max.shape[1]
    panels = (
        ("tau_max", "maximum torque τ_i,max [N m]", result.tau_max, result.tau_limit),
        (
            "tau_min",
            "minimum torque τ_i,min [N m]",
            result.tau_min,
            None if result.tau_limit is None else tuple(-np.atleast_1d(result.tau_limit)),
        ),
        ("settling", "settling time T_r±5% [s]", result.settling_time, result.settling_limit),
    )
    for name, ylabel, data, limit in panels:
        fig = new_figure()
        ax = fig.axes[0]
        for j in range(n):
            ax.plot(result.omega0, data[:, j], color=_COLOURS[j % len(_COLOURS)], lw=1.4, label=f"joint {j + 1}")
        if name == "settling" and np.any(np.isfinite(result.settling_estimate)):
            ax.plot(result.omega0, result.settling_estimate, "k--", lw=1.0, label="eq. 2.93 (thesis estimate)")
        if limit is not None:
            for lim in dict.fromkeys(np.atleast_1d(np.asarray(limit, dtype=float)).tolist()):
                ax.axhline(lim, color="#D55E00", lw=1.2, ls="--", label=f"constraint {lim:g}")
        _shade(ax, result)
        ax.set_xlabel("natural frequency ω0 [rad/s]")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{ylabel.split(' [')[0]} vs ω0 (ζ = {result.zeta:.4g}, cost {result.cost})")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        for ext in ("png", "svg"):
            paths.append(write_figure(fig, directory / f"{prefix}sweep_{name}.{ext}"))
    return paths
