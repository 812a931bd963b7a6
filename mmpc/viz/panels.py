"""The building blocks of the figure sets (:mod:`mmpc.viz.figures`): the thesis's figure numbers, curve
families, time-series and end-effector-path figures, and the signals they draw from a recording."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from matplotlib.figure import Figure

from mmpc import metrics
from mmpc.sim.recording import Recording
from mmpc.viz import style as st
from mmpc.viz.protocol import RunResult
from mmpc.viz.style import M, S

__all__ = [
    "COMPARISON_NUMBERS",
    "JOINT_NUMBERS",
    "NO_NUMBERS",
    "Numbers",
    "Run",
    "Values",
    "base_pose",
    "chain",
    "column",
    "ee_path_figure",
    "grouped",
    "marker",
    "nth",
    "per_column",
    "time_figure",
    "titled",
    "tracking_error",
]

#: A signal of a recording, (N, k).
Values = Callable[[Recording], np.ndarray]


class Numbers(NamedTuple):
    """Thesis figure numbers of a joint-space figure set (None: no counterpart in the thesis)."""

    ee: str | None
    joints: tuple[str, ...]
    errors: tuple[str, ...]
    velocities: tuple[str, ...]
    a_cmd: tuple[str, ...]
    tau: tuple[str, ...]
    ee_zoom: str | None = None


NO_NUMBERS = Numbers(None, (), (), (), (), ())
#: Single runs, by number of joints: chapter 2 (2-DOF, 3-DOF) and chapter 4 (6-DOF arm).
JOINT_NUMBERS = {
    2: Numbers("2.8", ("2.9", "2.10"), ("2.11",), (), ("2.12",), ("2.13",)),
    3: Numbers("2.28", ("2.29", "2.30", "2.31"), ("2.32",), (), ("2.33",), ("2.34",)),
    6: Numbers("4.19", tuple(f"4.{i}" for i in range(8, 14)), ("4.14",), ("4.15",), ("4.16",), ("4.17", "4.18")),
}
#: Comparisons (one panel per joint): MPC vs LQ (2-DOF, Figs 2.14-2.18), PSO vs graphical tuning (6-DOF).
COMPARISON_NUMBERS = {
    2: Numbers("2.14a", ("2.15b", "2.15a"), ("2.18a", "2.18b"), (), ("2.17a", "2.17b"), ("2.16a", "2.16b"), "2.14b"),
    6: JOINT_NUMBERS[6]._replace(errors=("4.14",) * 6, a_cmd=("4.16",) * 6, tau=("4.17",) * 3 + ("4.18",) * 3),
}


class Run(NamedTuple):
    """One curve family: a labelled result, drawn with ``style`` (None: one colour per series)."""

    label: str
    result: RunResult
    style: dict[str, Any] | None


def titled(number: str | None, text: str) -> str:
    return f"Fig. {number} — {text}" if number else text


def nth(numbers: Sequence[str], i: int) -> str | None:
    return numbers[i] if i < len(numbers) else None


def tracking_error(rec: Recording) -> np.ndarray:
    return rec.y_ref - rec.y


# --- time series ---------------------------------------------------------------------------------------
def time_figure(
    runs: Sequence[Run],
    values: Values,
    names: Sequence[str],
    unit: str,
    panels: Sequence[tuple[str | None, Sequence[int]]],
    desired: Values | None = None,
    suptitle: str | None = None,
) -> Figure:
    """Time series ``values(rec)[:, col]`` of every run, one axes per panel (title, columns)."""
    ncols = 2 if len(panels) > 3 else 1
    nrows = -(-len(panels) // ncols)
    fig = st.new_figure(nrows, ncols, suptitle, height=max(3.2, (2.2 if ncols == 1 else 1.9) * nrows + 0.7))
    axes = fig.axes
    for ax, (title, cols) in zip(axes, panels, strict=False):
        for r, run in enumerate(runs):
            rec = run.result.recording
            y = values(rec)
            for c in cols:
                if run.style is None:
                    kw = st.series_style(c)
                    who = f"{names[c]} real" if desired is not None else names[c]
                else:
                    kw = dict(run.style)
                    who = run.label if len(cols) == 1 else f"{run.label}: {names[c]}"
                st.plot_series(ax, rec.t, y[:, c], label=who, **kw)
                if desired is not None and r == 0:
                    ref = desired(rec)
                    dkw = {**st.DESIRED, "color": kw["color"] if run.style is None else "k"}
                    st.plot_series(ax, rec.t, ref[:, c], label=f"{names[c]} desired", **dkw)
        st.shade_phases([ax], runs[0].result.recording.phase_intervals(), names=ax is axes[0])
        ylabel = names[cols[0]] if len(cols) == 1 else ", ".join(names[c] for c in cols)
        st.label(ax, title, "time t", S, ylabel, unit)
    for ax in axes[len(panels) :]:
        ax.set_visible(False)
    return fig


def grouped(n: int, numbers: Sequence[str], text: str, names: Sequence[str]) -> list[tuple[str | None, list[int]]]:
    """All columns on one axes, or one axes per thesis figure when the thesis splits them (Figs 4.17-4.18)."""
    if len(numbers) <= 1:
        return [(titled(nth(numbers, 0), text), list(range(n)))]
    size = -(-n // len(numbers))
    groups = [list(range(i, min(n, i + size))) for i in range(0, n, size)]
    return [(titled(nth(numbers, k), f"{text} {', '.join(names[c] for c in g)}"), g) for k, g in enumerate(groups)]


def per_column(numbers: Sequence[str], text: Callable[[int], str], cols: Sequence[int]):
    return [(titled(nth(numbers, k), text(c)), [c]) for k, c in enumerate(cols)]


# --- paths ---------------------------------------------------------------------------------------------
def chain(robot: Any, q: np.ndarray) -> np.ndarray:
    """World positions of the joints from the root to the end-effector frame, then the frame itself."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    fid = robot.ee_frame_id
    pts = [data.oMf[fid].translation.copy()]
    j = model.frames[fid].parentJoint
    while j > 0:
        if model.names[j] not in ("root_x", "root_y"):  # the planar root's virtual joints: keep the base only
            pts.append(data.oMi[j].translation.copy())
        j = model.parents[j]
    return np.array(pts[::-1])


def marker(extras: Mapping[str, Any], *keys: str) -> np.ndarray | None:
    """The first of ``extras[key]`` that is set, as a flat float array."""
    found = [extras[k] for k in keys if extras.get(k) is not None]
    return np.asarray(found[0], dtype=float).reshape(-1) if found else None


def ee_path_figure(
    runs: Sequence[Run],
    title: str,
    markers: Mapping[str, np.ndarray] | None = None,
    force_3d: bool = False,
    zoom: str | None = None,
    ground: np.ndarray | None = None,
) -> Figure:
    """End-effector path of each run (in its plane when planar, else 3-D), the arm drawn at start and end.

    With ``zoom`` (a title), a second panel zooms on the first marker (the goal, Fig. 2.14b); ``ground``
    (N, 2) is the base's path, drawn on z = 0 in 3-D.
    """
    paths = []
    for run in runs:
        rec, robot = run.result.recording, run.result.robot
        q = rec.q[st.stride(len(rec))]
        paths.append((metrics.ee_path(robot, q), chain(robot, q[0]), chain(robot, q[-1])))
    pts = np.vstack([np.vstack(p) for p in paths] + [st.pad3(m) for m in (markers or {}).values()])
    rng = np.ptp(pts, axis=0)
    three = force_3d or rng.min() > 1e-6 * max(rng.max(), 1e-9)
    ix = [0, 1, 2] if three else sorted(np.argsort(rng)[-2:].tolist())
    zoom = zoom if zoom and markers and not three else None
    fig = st.new_figure(1, 2 if zoom else 1, None, height=4.6)
    if three:
        fig.axes[0].remove()
        fig.add_subplot(1, 1, 1, projection="3d").set_box_aspect(np.maximum(rng, 0.15 * rng.max()))
    for k, view in enumerate(fig.axes):
        for r, (run, (path, first, last)) in enumerate(zip(runs, paths, strict=True)):
            kw: dict[str, Any] = dict(run.style) if run.style is not None else {"color": st.SERIES[0]}
            view.plot(*path[:, ix].T, label=f"{run.label}: end effector" if len(runs) > 1 else "end effector", **kw)
            if k == 0:
                grey: dict[str, Any] = {"label": "arm at t = 0"} if r == 0 else {}
                view.plot(*first[:, ix].T, "o-", color="0.7", lw=2.5, ms=4, **grey)
                end = "arm at the end" if r == 0 else None
                view.plot(*last[:, ix].T, "o-", color=kw["color"], lw=2.5, ms=4, alpha=0.5, label=end)
        if three and ground is not None:
            g = ground[st.stride(len(ground))]
            view.plot(g[:, 0], g[:, 1], np.zeros(len(g)), color="0.45", ls="-.", lw=1.2, label="base path")
        view.plot(*paths[0][0][0, ix], "o", color="k", ms=6, ls="", label="start")
        st.plot_markers(view, markers, ix)
        if three:
            view.set_title(title)
            for axis, name in zip(("x", "y", "z"), "xyz", strict=True):
                getattr(view, f"set_{axis}label")(f"{name} [{M}]")
            view.legend(loc="upper left", fontsize=7)
        else:
            view.set_aspect("equal", adjustable="datalim" if k == 0 else "box")
            st.label(view, title if k == 0 else zoom, "xyz"[ix[0]], M, "xyz"[ix[1]], M, legend=k == 0)
    if zoom and markers:
        goal = st.pad3(next(iter(markers.values())))[ix]
        st.zoom_on_goal(fig.axes[1], [p[:, ix] for p, _, _ in paths], goal, float(rng.max()))
    return fig


def base_pose(result: RunResult) -> np.ndarray | None:
    """(x, y, θ) of a planar-root robot along the run, else None."""
    root = result.robot.source.root_joint
    q = result.recording.q
    if root == "planar":
        return q[:, :3]
    if root == "planar_se2":
        return np.column_stack([q[:, 0], q[:, 1], np.arctan2(q[:, 3], q[:, 2])])
    return None


def column(field: str, k: int) -> Values:
    """The values ``rec.<field>[:, [k]]`` (one column, kept 2-D) of a recording."""

    def values(rec: Recording) -> np.ndarray:
        return getattr(rec, field)[:, [k]]

    return values
