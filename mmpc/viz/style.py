"""The look of every mmpc figure, and the drawing primitives the figure sets share.

One place for colours, line styles, fonts and sizes (so the thesis figure sets look alike), plus the small
helpers every figure needs: a new figure outside pyplot's registry (nothing to leak, nothing to close),
min/max decimation of long time series, shaded phases, labels with units, and an atomic save.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.rcsetup import cycler

from mmpc.atomic import write_atomically
from mmpc.errors import ParameterError

if TYPE_CHECKING:
    from matplotlib.typing import RcKeyType

#: Units of the axis labels.
RAD, RAD_S, RAD_S2, NM, M, M_S2, S = "rad", "rad/s", "rad/s²", "N m", "m", "m/s²", "s"

#: At most this many points per plotted line (the extrema of each bucket are kept).
MAX_POINTS = 2000
#: Resolution of the PNG files [dots per inch].
DPI = 110
#: Formats :func:`save` writes.
FORMATS = ("png", "svg", "pdf")

#: One colour per series (joint, actuator, output), colour-blind safe (Okabe-Ito).
SERIES = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442", "#000000")
#: The desired / reference curve of a series: same colour, dashed, thinner.
DESIRED: dict[str, Any] = {"linestyle": "--", "linewidth": 1.2, "alpha": 0.9}
#: Phase shading, cycled.
PHASE_COLOURS = ("#9ecae1", "#fdd0a2", "#c7e9c0", "#dadaeb")
#: Marker shapes of named points, cycled.
MARKERS = ("*", "X", "P", "D")


class LineStyle(NamedTuple):
    """How one controller is drawn in a comparison."""

    color: str
    linestyle: str
    linewidth: float


#: One style per controller in a comparison (the thesis: MPC full line, LQ dotted).
CONTROLLERS = (
    LineStyle("#0072B2", "-", 1.8),
    LineStyle("#D55E00", "--", 1.6),
    LineStyle("#009E73", "-.", 1.6),
    LineStyle("#CC79A7", ":", 2.0),
    LineStyle("#E69F00", (0, (5, 1, 1, 1)), 1.6),  # type: ignore[arg-type]
)

RC: dict[RcKeyType, Any] = {
    "font.size": 9.0,
    "axes.titlesize": 9.5,
    "axes.labelsize": 9.0,
    "legend.fontsize": 8.0,
    "xtick.labelsize": 8.0,
    "ytick.labelsize": 8.0,
    "axes.grid": True,
    "grid.alpha": 0.35,
    "grid.linestyle": "-",
    "grid.linewidth": 0.6,
    "lines.linewidth": 1.6,
    "axes.prop_cycle": cycler(color=list(SERIES)),
    "legend.framealpha": 0.85,
    "svg.fonttype": "none",  # text stays text: smaller, searchable SVG
    "path.simplify": True,
    "agg.path.chunksize": 10000,
}


@contextmanager
def style() -> Iterator[None]:
    """Apply the mmpc style to the figures created inside the block."""
    with mpl.rc_context(RC):
        yield


def series_style(i: int) -> dict[str, Any]:
    return {"color": SERIES[i % len(SERIES)]}


def controller_style(i: int) -> dict[str, Any]:
    s = CONTROLLERS[i % len(CONTROLLERS)]
    return {"color": s.color, "linestyle": s.linestyle, "linewidth": s.linewidth}


def new_figure(nrows: int = 1, ncols: int = 1, title: str | None = None, height: float | None = None) -> Figure:
    """A figure with ``nrows`` x ``ncols`` axes, not registered with pyplot (garbage-collected, never leaked)."""
    fig = Figure(figsize=(7.0, height or max(3.2, 2.3 * nrows + 0.6)), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    fig.subplots(nrows, ncols, squeeze=False)
    if title:
        fig.suptitle(title, fontsize=10.5, fontweight="bold")
    return fig


def label(ax: Axes, title: str | None, xlabel: str, xunit: str, ylabel: str, yunit: str, legend: bool = True) -> None:
    """Title, axis labels with their units in brackets, grid and legend."""
    if title:
        ax.set_title(title)
    ax.set_xlabel(f"{xlabel} [{xunit}]")
    ax.set_ylabel(f"{ylabel} [{yunit}]")
    ax.grid(True)
    if legend and ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best")


def decimate(x: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """At most ``max_points`` samples of the curve (x, y), keeping the min and max of every bucket.

    x is the (increasing) time; peaks and overshoots survive, unlike a plain stride.
    """
    x = np.asarray(x)
    y = np.asarray(y)
    n = x.shape[0]
    if n <= max_points:
        return x, y
    buckets = max(1, (max_points - 2) // 2)
    b = -(-n // buckets)  # ceil
    pad = buckets * b - n
    yy = np.concatenate([y, np.full(pad, y[-1])]) if pad else y
    rows = yy.reshape(buckets, b)
    base = np.arange(buckets) * b
    lo = base + np.argmin(rows, axis=1)
    hi = base + np.argmax(rows, axis=1)
    idx = np.unique(np.concatenate([[0, n - 1], np.minimum(lo, n - 1), np.minimum(hi, n - 1)]))
    return x[idx], y[idx]


def stride(n: int, max_points: int = MAX_POINTS) -> np.ndarray:
    """Indices of at most ``max_points`` evenly spaced samples of ``n``, the last one included."""
    if n <= max_points:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, max_points).round().astype(int))


def plot_series(ax: Axes, t: np.ndarray, y: np.ndarray, **kw: Any) -> None:
    """One time series, decimated."""
    ax.plot(*decimate(t, y), **kw)


def shade_phases(axes: Sequence[Axes], intervals: Sequence[dict[str, Any]], names: bool = True) -> None:
    """Shade each phase of a multi-phase run and mark the switches with vertical lines."""
    if len(intervals) < 2:
        return
    for k, ax in enumerate(axes):
        for i, ph in enumerate(intervals):
            t0, t1 = float(ph["t_start"]), float(ph["t_end"])
            if i + 1 < len(intervals):
                t1 = float(intervals[i + 1]["t_start"])  # no gap between consecutive phases
            ax.axvspan(t0, t1, color=PHASE_COLOURS[i % len(PHASE_COLOURS)], alpha=0.25, lw=0, zorder=0)
            if i:
                ax.axvline(t0, color="0.3", linestyle=":", linewidth=1.0, zorder=1)
            if names and k == 0:
                ax.text(
                    0.5 * (t0 + t1),
                    0.97,
                    str(ph["name"]),
                    transform=ax.get_xaxis_transform(),
                    ha="center",
                    va="top",
                    fontsize=7.5,
                    color="0.3",
                    clip_on=True,
                )


def zoom_window(t: np.ndarray, err: np.ndarray) -> tuple[float, float]:
    """The initial transient: from t[0] until the first burst of |err| (above 10 % of its peak) has decayed
    below 5 % of the peak, with a margin (later bursts, e.g. when the reference stops, are left out)."""
    e = np.abs(np.atleast_2d(np.asarray(err).T).T).max(axis=1)
    span = float(t[-1] - t[0]) if len(t) else 0.0
    peak = float(e.max()) if e.size else 0.0
    if peak <= 0.0 or span <= 0.0:
        return (float(t[0]), float(t[-1])) if len(t) else (0.0, 1.0)
    first = int(np.flatnonzero(e > 0.1 * peak)[0])
    below = np.flatnonzero(e[first:] < 0.05 * peak)
    end = float(t[first + below[0]]) if below.size else float(t[-1])
    width = min(span, max(0.02 * span, 1.5 * (end - float(t[0]))))
    return float(t[0]), float(t[0]) + width


def zoom_time(ax: Axes, t: np.ndarray, y: np.ndarray, t0: float, t1: float) -> None:
    """Zoom ``ax`` on t0 <= t <= t1, its y limits fitted to the samples of ``y`` (N, k) in that window."""
    ax.set_xlim(t0, t1)
    sel = (t >= t0) & (t <= t1)
    if sel.any():
        lo, hi = float(np.min(y[sel])), float(np.max(y[sel]))
        pad = 0.05 * max(hi - lo, 1e-9)
        ax.set_ylim(lo - pad, hi + pad)


def zoom_on_goal(ax: Axes, paths: Sequence[np.ndarray], goal: np.ndarray, extent: float) -> None:
    """Square limits about ``goal`` that hold each 2-D path from where it first comes near the goal."""
    w = 0.0
    for path in paths:
        d = np.linalg.norm(path - goal, axis=1)
        near = np.flatnonzero(d < 0.05 * extent)
        w = max(w, float(d[near[0] :].max()) if near.size else 0.0)
    w = float(np.clip(1.3 * w, 0.005 * extent, 0.25 * extent))
    ax.set_xlim(goal[0] - w, goal[0] + w)
    ax.set_ylim(goal[1] - w, goal[1] + w)


def limit_lines(fig: Figure, limit: Any) -> None:
    """The actuation limit ±τ_max [N m] on every axes of ``fig`` (when ``limit`` is one finite number)."""
    lim = np.asarray(limit if limit is not None else np.nan, dtype=float).reshape(-1)
    if lim.size != 1 or not np.isfinite(lim[0]):
        return
    for ax in fig.axes:
        for sign in (1.0, -1.0):
            ax.axhline(sign * lim[0], color="0.4", ls=":", lw=1.0, label="± τ_max" if sign > 0 else None)
        ax.legend(loc="best")


def pad3(p: np.ndarray) -> np.ndarray:
    """A 2-D or 3-D point as 3-D (z = 0)."""
    p = np.asarray(p, dtype=float).reshape(-1)
    return np.concatenate([p, np.zeros(3 - p.size)]) if p.size < 3 else p[:3]


def plot_markers(ax: Axes, markers: Mapping[str, np.ndarray] | None, axes_idx: Sequence[int]) -> None:
    """Named points (target N, standoff M, goal), one marker shape and colour each."""
    for i, (name, p) in enumerate((markers or {}).items()):
        xyz = pad3(p)[list(axes_idx)]
        ax.plot(*xyz, MARKERS[i % len(MARKERS)], color=SERIES[(i + 1) % len(SERIES)], ms=11, mec="k", ls="", label=name)


def headings(ax: Axes, pose: np.ndarray, count: int = 12) -> None:
    """The base drawn as a heading arrow at ``count`` instants of ``pose`` (N, 3) = (x, y, θ)."""
    idx = np.linspace(0, len(pose) - 1, count).round().astype(int)
    ax.quiver(
        pose[idx, 0],
        pose[idx, 1],
        np.cos(pose[idx, 2]),
        np.sin(pose[idx, 2]),
        color="0.35",
        scale=35.0,
        scale_units="width",
        width=0.003,
        alpha=0.8,
        zorder=3,
    )
    ax.plot([], [], color="0.35", label="heading")


def path_figure(
    t: np.ndarray,
    y: np.ndarray,
    y_ref: np.ndarray | None,
    titles: tuple[str, str | None],
    markers: Mapping[str, np.ndarray] | None = None,
    pose: np.ndarray | None = None,
) -> Figure:
    """Planar path y (N, 2) [m] and its reference; a zoom on the initial transient when ``titles[1]`` is set."""
    fig = new_figure(1, 2 if titles[1] else 1, None, height=4.2)
    idx = stride(len(t))
    for k, ax in enumerate(fig.axes):
        if y_ref is not None:
            ax.plot(y_ref[idx, 0], y_ref[idx, 1], color="k", label="desired", **DESIRED)
        ax.plot(y[idx, 0], y[idx, 1], color=SERIES[0], label="real")
        ax.plot(y[0, 0], y[0, 1], "o", color="k", ms=6, label="start")
        plot_markers(ax, markers, (0, 1))
        if pose is not None and k == 0:
            headings(ax, pose)
        if k == 1 and y_ref is not None:
            t0, t1 = zoom_window(t, y_ref - y)
            sel = (t >= t0) & (t <= t1)
            box = np.vstack([y[sel], y_ref[sel]])
            lo, hi = box.min(axis=0), box.max(axis=0)
            pad = 0.1 * max(float((hi - lo).max()), 1e-6)
            ax.set_xlim(lo[0] - pad, hi[0] + pad)
            ax.set_ylim(lo[1] - pad, hi[1] + pad)
        else:
            ax.set_aspect("equal", adjustable="datalim")
        label(ax, titles[k], "x", M, "y", M, legend=k == 0)
    return fig


def freeze_layout(fig: Figure) -> None:
    """Run the constrained layout once and keep it (else every save runs it again, in an extra draw)."""
    if fig.get_layout_engine() is not None:
        fig.draw_without_rendering()
        fig.set_layout_engine("none")


def save(fig: Figure, path: Path) -> Path:
    """Write ``fig`` to ``path`` atomically (:func:`mmpc.atomic.write_atomically`); the format is the suffix."""
    fmt = path.suffix.lstrip(".").lower()
    if fmt not in FORMATS:
        raise ParameterError(f"figure format '{fmt}' is not one of {', '.join(FORMATS)}")
    write_atomically(path, lambda fh: fig.savefig(fh, format=fmt, dpi=DPI, metadata=_metadata(fmt)), "the figure")
    return path


def _metadata(fmt: str) -> dict[str, Any] | None:
    # Reproducible files: no creation date in SVG/PDF output.
    if fmt == "svg":
        return {"Date": None}
    if fmt == "pdf":
        return {"CreationDate": None}
    return None
