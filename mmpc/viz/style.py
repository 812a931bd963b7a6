"""The look of every mmpc figure, and the drawing primitives the figure sets share.

One place for colours, line styles, fonts and sizes (so the thesis figure sets look alike), plus the small
helpers every figure needs: a new figure outside pyplot's registry (nothing to leak, nothing to close),
min/max decimation of long time series, shaded phases, labels with units, and an atomic save.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NamedTuple

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from mmpc.errors import ParameterError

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
DESIRED = {"linestyle": "--", "linewidth": 1.2, "alpha": 0.9}
#: Phase shading, cycled.
PHASE_COLOURS = ("#9ecae1", "#fdd0a2", "#c7e9c0", "#dadaeb")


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

RC: dict[str, Any] = {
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
    "axes.prop_cycle": mpl.cycler(color=list(SERIES)),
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
    fig = Figure(figsize=(7.0, height or max(3.2, 2.3 * nrows + 0.6)), layout="constrained")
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
                    1.0,
                    str(ph["name"]),
                    transform=ax.get_xaxis_transform(),
                    ha="center",
                    va="bottom",
                    fontsize=7.5,
                    color="0.25",
                )


def zoom_window(t: np.ndarray, err: np.ndarray, fraction: float = 0.02) -> tuple[float, float]:
    """The initial transient: from t[0] until |err| stays below ``fraction`` of its peak (plus a margin)."""
    e = np.abs(np.atleast_2d(np.asarray(err).T).T).max(axis=1)
    peak = float(e.max()) if e.size else 0.0
    span = float(t[-1] - t[0]) if len(t) else 0.0
    if peak <= 0.0 or span <= 0.0:
        return float(t[0]), float(t[-1])
    above = np.flatnonzero(e > fraction * peak)
    end = float(t[above[-1]]) if above.size else float(t[0])
    width = min(span, max(0.05 * span, 1.3 * (end - float(t[0]))))
    return float(t[0]), float(t[0]) + width


def save(fig: Figure, path: Path) -> Path:
    """Write ``fig`` to ``path`` atomically (temporary file in the same directory, then rename)."""
    fmt = path.suffix.lstrip(".").lower()
    if fmt not in FORMATS:
        raise ParameterError(f"figure format '{fmt}' is not one of {', '.join(FORMATS)}")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fig.savefig(fh, format=fmt, dpi=DPI, metadata=_metadata(fmt))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _metadata(fmt: str) -> dict[str, Any] | None:
    # Reproducible files: no creation date in SVG/PDF output.
    if fmt == "svg":
        return {"Date": None}
    if fmt == "pdf":
        return {"CreationDate": None}
    return None
