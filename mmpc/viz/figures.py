"""The thesis's figures of a run (``mmpc run SPEC --plots DIR``) and of several controllers on one task.

Each task kind has a *figure set*, a function ``RunResult -> {file stem: Figure}`` registered in
:data:`FIGURE_SETS` (add a kind with ``@register_figures("kind")``); a kind without one gets
:func:`generic_figures`. The sets and the thesis figures they reproduce:

* ``joint`` (chapter 2, Figs 2.8-2.13 for the 2-DOF arm, 2.28-2.34 for the 3-DOF arm, chapter 4 Figs
  4.8-4.19 for a 6-DOF arm): ``ee_path``, ``joint_angles``, ``errors``, ``synthetic_controls``,
  ``torques`` (and ``joint_velocities`` for six joints, Fig. 4.15).
* ``base`` (chapter 3, Figs 3.10-3.20): ``xc``, ``yc`` (each with its zoom), ``xy_path``,
  ``tracking_error``, ``synthetic_controls``, ``wheel_torques``, ``base_motion``.
* ``mobile_manipulator`` (chapter 4, Figs 4.8-4.26): ``xc``, ``yc``, ``xy_path``, ``tracking_error``,
  ``wheel_torques`` (base), ``joint_angles``, ``errors``, ``joint_velocities``, ``synthetic_controls``,
  ``base_synthetic_controls``, ``torques`` (arm), ``ee_path`` (3-D, target N, standoff M); phases shaded.
* anything else: ``outputs`` (y and y_ref per output), ``tracking_error``, ``synthetic_controls``,
  ``torques``, and ``xy_path`` when the output is 2-D.

:func:`write_comparison` overlays several controllers on one task (MPC vs LQ, Figs 2.14-2.18).
Errors are e = y_ref − y (thesis: e = θ_d − θ).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple, TypeVar

import numpy as np
import pinocchio as pin
from matplotlib.figure import Figure

from mmpc import metrics
from mmpc.atomic import check_writable
from mmpc.errors import ParameterError
from mmpc.sim.recording import Recording
from mmpc.viz import style as st
from mmpc.viz.protocol import RunResult
from mmpc.viz.style import M_S2, NM, RAD, RAD_S, RAD_S2, M, S

FigureSet = Callable[[RunResult], dict[str, Figure]]
_Set = TypeVar("_Set", bound=FigureSet)
#: Figure set of each task kind.
FIGURE_SETS: dict[str, FigureSet] = {}
Values = Callable[[Recording], np.ndarray]


def register_figures(kind: str) -> Callable[[_Set], _Set]:
    """Decorator: make ``fn`` the figure set of task ``kind``."""

    def deco(fn: _Set) -> _Set:
        FIGURE_SETS[kind] = fn
        return fn

    return deco


class Numbers(NamedTuple):
    """Thesis figure numbers of a joint-space figure set (None: no counterpart in the thesis)."""

    ee: str | None
    joints: tuple[str, ...]
    errors: tuple[str, ...]
    velocities: tuple[str, ...]
    a_cmd: tuple[str, ...]
    tau: tuple[str, ...]
    ee_zoom: str | None = None


_NONE = Numbers(None, (), (), (), (), ())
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


def _title(number: str | None, text: str) -> str:
    return f"Fig. {number} — {text}" if number else text


def _nth(numbers: Sequence[str], i: int) -> str | None:
    return numbers[i] if i < len(numbers) else None


def _error(rec: Recording) -> np.ndarray:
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


def _grouped(n: int, numbers: Sequence[str], text: str, names: Sequence[str]) -> list[tuple[str | None, list[int]]]:
    """All columns on one axes, or one axes per thesis figure when the thesis splits them (Figs 4.17-4.18)."""
    if len(numbers) <= 1:
        return [(_title(_nth(numbers, 0), text), list(range(n)))]
    size = -(-n // len(numbers))
    groups = [list(range(i, min(n, i + size))) for i in range(0, n, size)]
    return [(_title(_nth(numbers, k), f"{text} {', '.join(names[c] for c in g)}"), g) for k, g in enumerate(groups)]


def _per_column(numbers: Sequence[str], text: Callable[[int], str], cols: Sequence[int]):
    return [(_title(_nth(numbers, k), text(c)), [c]) for k, c in enumerate(cols)]


# --- paths ---------------------------------------------------------------------------------------------
def _chain(robot: Any, q: np.ndarray) -> np.ndarray:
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


def _marker(extras: Mapping[str, Any], *keys: str) -> np.ndarray | None:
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
        paths.append((metrics.ee_path(robot, q), _chain(robot, q[0]), _chain(robot, q[-1])))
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


# --- the figure sets -----------------------------------------------------------------------------------
def _joint_set(runs: Sequence[Run], numbers: Numbers, goal: np.ndarray | None) -> dict[str, Figure]:
    rec = runs[0].result.recording
    n = rec.y.shape[1]
    single = len(runs) == 1
    th = [f"θ{i + 1}" for i in range(n)]
    joints = range(n)
    figs: dict[str, Figure] = {}
    markers = {"goal": runs[0].result.robot.ee_position(goal)} if goal is not None else None
    ee_title = "end effector reaching its objective" if single else "end-effector trajectories"
    zoom = None if single else _title(numbers.ee_zoom, "zoom at the goal")
    figs["ee_path"] = ee_path_figure(runs, _title(numbers.ee, ee_title), markers, zoom=zoom)
    figs["joint_angles"] = time_figure(
        runs,
        lambda r: r.y,
        th,
        RAD,
        _per_column(numbers.joints, lambda c: f"joint {c + 1}: real and desired", joints),
        desired=lambda r: r.y_ref,
    )
    e = [f"e{i + 1}" for i in range(n)]
    v = [f"v{i + 1}" for i in range(n)]
    tau = [f"τ{i + 1}" for i in range(n)]
    if single:
        panels_e = _grouped(n, numbers.errors, "errors in the joint angles", e)
        panels_v = _grouped(n, numbers.a_cmd, "synthetic controls", v)
        panels_t = _grouped(rec.tau.shape[1], numbers.tau, "torques", tau)
    else:
        panels_e = _per_column(numbers.errors, lambda c: f"error e{c + 1} in joint {c + 1}", joints)
        panels_v = _per_column(numbers.a_cmd, lambda c: f"synthetic control v{c + 1}", joints)
        panels_t = _per_column(numbers.tau, lambda c: f"torque τ{c + 1}", range(rec.tau.shape[1]))
    figs["errors"] = time_figure(runs, _error, e, RAD, panels_e)
    if rec.a_cmd.shape[1]:
        figs["synthetic_controls"] = time_figure(runs, lambda r: r.a_cmd, v, RAD_S2, panels_v)
    figs["torques"] = time_figure(runs, lambda r: r.tau, tau, NM, panels_t)
    if numbers.velocities:
        w = [f"w{i + 1}" for i in range(rec.w.shape[1])]
        panels_w = _grouped(rec.w.shape[1], numbers.velocities, "angular velocities", w)
        figs["joint_velocities"] = time_figure(runs, lambda r: r.w, w, RAD_S, panels_w)
    return figs


def _joint_layout(result: RunResult) -> bool:
    """Whether the controller recorded y and y_ref per joint (the joint set's layout)."""
    rec = result.recording
    return rec.y.shape[1] == rec.q.shape[1] and rec.y.shape[1] > 0 and rec.y_ref.shape == rec.y.shape


@register_figures("joint")
def joint_figures(result: RunResult) -> dict[str, Figure]:
    """Chapter 2 (and 4.8-4.19): ee path, joint angles vs desired, errors, synthetic controls, torques.

    A controller that records no per-joint y/y_ref (a custom one: none, or a task-space y) gets the end-effector
    path, the joint angles from the state, what it records (generic set) and the torques (:func:`figure_notes`).
    """
    if not _joint_layout(result):
        rec = result.recording
        run = [Run("run", result, None)]
        figs = {"ee_path": ee_path_figure(run, "end-effector path", None)}
        names = [f"q{i + 1}" for i in range(rec.q.shape[1])]
        figs["joint_angles"] = time_figure(run, lambda r: r.q, names, RAD, [("joint angles", range(len(names)))])
        return {**figs, **generic_figures(result)}
    numbers = JOINT_NUMBERS.get(result.recording.y.shape[1], _NONE)
    goal = result.extras.get("q_goal")
    return _joint_set([Run("run", result, None)], numbers, None if goal is None else np.asarray(goal))


def _output_info(result: RunResult, default_unit: str) -> tuple[list[str], list[str]]:
    """Output names and units: ``recording.metadata["outputs"]`` / ``["output_units"]`` when present."""
    meta = result.recording.metadata
    n = result.recording.y.shape[1]
    names = list(meta.get("outputs", [f"y{i + 1}" for i in range(n)]))[:n]
    units = list(meta.get("output_units", [default_unit] * n))[:n]
    return names, units


def _generic_set(runs: Sequence[Run], unit: str) -> dict[str, Figure]:
    rec = runs[0].result.recording
    names, units = _output_info(runs[0].result, unit)
    one = units[0] if units and len(set(units)) == 1 else unit
    ny, nu, na = rec.y.shape[1], rec.tau.shape[1], rec.a_cmd.shape[1]
    same_ref = rec.y_ref.shape == rec.y.shape
    single = len(runs) == 1

    def panels(title: str, n: int, names: Sequence[str]) -> list[tuple[str | None, Sequence[int]]]:
        return [(title, range(n))] if single else [(f"{title}: {names[c]}", [c]) for c in range(n)]

    figs: dict[str, Figure] = {}
    if ny:
        per = [(f"{names[c]}: real and desired" if same_ref else names[c], [c]) for c in range(ny)]
        desired = (lambda r: r.y_ref) if same_ref else None
        figs["outputs"] = time_figure(runs, lambda r: r.y, names, one, per, desired)
    if ny and same_ref:
        e = [f"e_{nm}" for nm in names]
        figs["tracking_error"] = time_figure(runs, _error, e, one, panels("tracking error y_ref − y", ny, e))
    if na:
        v = [f"v{i + 1}" for i in range(na)]
        figs["synthetic_controls"] = time_figure(
            runs, lambda r: r.a_cmd, v, f"{one}/s²", panels("synthetic controls", na, v)
        )
    tau = [f"τ{i + 1}" for i in range(nu)]
    figs["torques"] = time_figure(runs, lambda r: r.tau, tau, NM, panels("actuation", nu, tau))
    if ny == 2 and single:
        ref = rec.y_ref if same_ref else None
        figs["xy_path"] = st.path_figure(rec.t, rec.y, ref, ("path: real and desired", None))
    return figs


@register_figures("generic")
def generic_figures(result: RunResult, unit: str = "m or rad") -> dict[str, Figure]:
    """Any kind: each output vs its reference, tracking error, synthetic controls, torques, 2-D path."""
    return _generic_set([Run("run", result, None)], unit)


def _column(field: str, k: int) -> Values:
    """The values ``rec.<field>[:, [k]]`` (one column, kept 2-D) of a recording."""

    def values(rec: Recording) -> np.ndarray:
        return getattr(rec, field)[:, [k]]

    return values


def _planar_set(
    result: RunResult,
    col: int,
    numbers: Mapping[str, tuple[str | None, str | None]],
    markers: Mapping[str, np.ndarray] | None = None,
) -> dict[str, Figure]:
    """x_c and y_c vs desired (with zooms when numbered), path and tracking error of C = y[:, col:col + 2]."""
    rec = result.recording
    run = [Run("run", result, None)]
    sl = slice(col, col + 2)
    t0, t1 = st.zoom_window(rec.t, _error(rec)[:, sl])
    figs: dict[str, Figure] = {}
    for c, (stem, nm) in enumerate((("xc", "x_c"), ("yc", "y_c"))):
        a, b = numbers[stem]
        panels = [(_title(a, f"{nm}: desired and real"), [0])]
        panels += [(_title(b, f"{nm}: zoom on the transient"), [0])] if b else []
        k = col + c
        fig = time_figure(run, _column("y", k), [nm], M, panels, _column("y_ref", k))
        if b:
            st.zoom_time(fig.axes[1], rec.t, np.column_stack([rec.y[:, k], rec.y_ref[:, k]]), t0, t1)
        figs[stem] = fig
    a, b = numbers["xy_path"]
    titles = (_title(a, "desired and real trajectory of C"), _title(b, "zoom") if b else None)
    pose = base_pose(result)
    figs["xy_path"] = st.path_figure(rec.t, rec.y[:, sl], rec.y_ref[:, sl], titles, markers, pose)
    title = _title(numbers["tracking_error"][0], "trajectory tracking error of C")
    figs["tracking_error"] = time_figure(run, lambda r: _error(r)[:, sl], ["e_x", "e_y"], M, [(title, [0, 1])])
    return figs


@register_figures("base")
def base_figures(result: RunResult) -> dict[str, Figure]:
    """Chapter 3, Figs 3.10-3.20: x_c, y_c vs desired (with zooms), path, tracking error, v, wheel torques."""
    rec = result.recording
    if rec.y.shape[1] != 2 or rec.y_ref.shape[1] != 2:
        return generic_figures(result, M)
    run = [Run("run", result, None)]
    ex = result.extras
    marks = {k: v for k, v in (("P_init", ex.get("p_start")), ("P_des", ex.get("p_goal"))) if v is not None}
    numbers = {
        "xc": ("3.10", "3.11"),
        "yc": ("3.12", "3.13"),
        "xy_path": ("3.14", "3.15"),
        "tracking_error": ("3.17", None),
    }
    figs = _planar_set(result, 0, numbers, marks)
    if rec.a_cmd.shape[1]:
        v = [f"v{i + 1}" for i in range(rec.a_cmd.shape[1])]
        panels = [(_title("3.18", "synthetic controls"), range(len(v)))]
        figs["synthetic_controls"] = time_figure(run, lambda r: r.a_cmd, v, M_S2, panels)
    tau = ["τ_R", "τ_L"] + [f"τ{i + 1}" for i in range(rec.tau.shape[1] - 2)]
    figs["wheel_torques"] = time_figure(
        run, lambda r: r.tau, tau, NM, [(_title("3.19", "wheel torques"), range(len(tau)))]
    )
    st.limit_lines(figs["wheel_torques"], ex.get("tau_limit"))
    pose = base_pose(result)
    if pose is not None:
        title = (_title("3.20", "base motion: axle midpoint A and heading"), None)
        figs["base_motion"] = st.path_figure(rec.t, pose[:, :2], rec.y_ref, title, marks, pose=pose)
    return figs


@register_figures("mobile_manipulator")
def mobile_manipulator_figures(result: RunResult) -> dict[str, Figure]:
    """Chapter 4, Figs 4.8-4.26: y = [x_c, y_c, arm joints], tau and eta = [τ_R, τ_L, arm...] (mm_task).

    Target N and standoff M from ``result.extras["target"]``, ``["standoff"]``. Any other layout gets the
    generic set (plus the 3-D end-effector path).
    """
    rec = result.recording
    run = [Run("run", result, None)]
    ex = result.extras
    target = _marker(ex, "target", "N")
    standoff = _marker(ex, "standoff", "M")
    marks = {k: v for k, v in (("target N", target), ("standoff M", standoff)) if v is not None}
    pose = base_pose(result)
    ground = None if pose is None else pose[:, :2]
    ee = ee_path_figure(run, _title("4.19", "end-effector path to the target"), marks, True, ground=ground)
    n = rec.y.shape[1] - 2
    if n < 1 or rec.y_ref.shape != rec.y.shape or rec.tau.shape[1] != n + 2 or rec.w.shape[1] != n + 2:
        return {**generic_figures(result), "ee_path": ee}
    numbers = {"xc": ("4.20", None), "yc": ("4.21", None), "xy_path": ("4.22", None), "tracking_error": ("4.23", None)}
    figs = _planar_set(result, 0, numbers, {k: v[:2] for k, v in marks.items()})
    nums = JOINT_NUMBERS[6] if n == 6 else _NONE
    th, e, w, v, tau = ([f"{s}{k + 1}" for k in range(n)] for s in ("θ", "e", "w", "v", "τ"))
    panels = _per_column(nums.joints, lambda c: f"arm joint {c + 1}: desired and real", range(n))
    figs["joint_angles"] = time_figure(run, lambda r: r.y[:, 2:], th, RAD, panels, lambda r: r.y_ref[:, 2:])
    arm_err = lambda r: _error(r)[:, 2:]  # noqa: E731
    figs["errors"] = time_figure(run, arm_err, e, RAD, _grouped(n, nums.errors, "articulation errors", e))
    panels = _grouped(n, nums.velocities, "angular velocities", w)
    figs["joint_velocities"] = time_figure(run, lambda r: r.w[:, 2:], w, RAD_S, panels)
    if rec.a_cmd.shape[1] == n + 2:
        panels = _grouped(n, nums.a_cmd, "arm synthetic controls", v)
        figs["synthetic_controls"] = time_figure(run, lambda r: r.a_cmd[:, 2:], v, RAD_S2, panels)
        panels = [("base synthetic controls", [0, 1])]
        figs["base_synthetic_controls"] = time_figure(run, lambda r: r.a_cmd[:, :2], ["v_x", "v_y"], M_S2, panels)
    figs["torques"] = time_figure(run, lambda r: r.tau[:, 2:], tau, NM, _grouped(n, nums.tau, "arm torques", tau))
    panels = [(_title("4.24", "right wheel torque τ_R"), [0]), (_title("4.25", "left wheel torque τ_L"), [1])]
    figs["wheel_torques"] = time_figure(run, lambda r: r.tau[:, :2], ["τ_R", "τ_L"], NM, panels)
    figs["ee_path"] = ee
    return figs


def figure_notes(result: RunResult) -> list[str]:
    """What the figure set of ``result`` skips because the controller does not record it (one line each)."""
    rec = result.recording
    kind = result.summary.get("task", {}).get("kind", "generic")
    notes = []
    if kind == "joint" and not _joint_layout(result):
        what = "no y/y_ref" if not rec.y.shape[1] else f"a {rec.y.shape[1]}-output y (not one per joint)"
        notes.append(f"the controller records {what}: joint references and errors not drawn (joint angles from q)")
    elif not rec.y.shape[1]:
        notes.append("the controller records no y/y_ref: outputs and tracking errors not drawn")
    elif rec.y_ref.shape != rec.y.shape:
        notes.append("the controller records no y_ref matching y: references and tracking errors not drawn")
    custom = ":" in str(result.summary.get("controller", {}).get("kind", ""))
    if custom and not rec.a_cmd.shape[1]:
        notes.append("the controller records no a_cmd: synthetic controls not drawn")
    return notes


# --- writing -------------------------------------------------------------------------------------------
def build_figures(result: RunResult) -> dict[str, Figure]:
    """The figure set of ``result``'s task kind: {file stem: Figure} (not saved)."""
    kind = result.summary.get("task", {}).get("kind", "generic")
    with st.style():
        return FIGURE_SETS.get(kind, generic_figures)(result)


def build_comparison(results: Mapping[str, RunResult]) -> dict[str, Figure]:
    """Overlays of several runs of one task, one style per run (keys are the legend labels)."""
    if not results:
        raise ParameterError("write_comparison needs at least one result")
    runs = [Run(label, res, st.controller_style(i)) for i, (label, res) in enumerate(results.items())]
    shapes = {(r.result.recording.y.shape[1], r.result.recording.tau.shape[1]) for r in runs}
    if len(shapes) != 1:
        raise ParameterError(f"results to compare have different output/actuator sizes: {sorted(shapes)}")
    first = runs[0].result
    with st.style():
        if first.summary.get("task", {}).get("kind") == "joint":
            numbers = COMPARISON_NUMBERS.get(first.recording.y.shape[1], _NONE)
            goal = first.extras.get("q_goal")
            return _joint_set(runs, numbers, None if goal is None else np.asarray(goal))
        return _generic_set(runs, "m or rad")


def _write(figs: Mapping[str, Figure], out_dir: Path, formats: Sequence[str]) -> list[Path]:
    bad = [f for f in formats if f not in st.FORMATS]
    if bad or not formats:
        raise ParameterError(f"figure formats {list(formats)}: choose among {', '.join(st.FORMATS)}")
    out_dir = Path(out_dir)
    check_writable(out_dir, "dir", "the figures")
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    with st.style():
        for stem, fig in figs.items():
            st.freeze_layout(fig)
            for fmt in formats:
                written.append(st.save(fig, out_dir / f"{stem}.{fmt}"))
    return written


def write_figures(result: RunResult, out_dir: Path, formats: Sequence[str] = ("png", "svg")) -> list[Path]:
    """Write the thesis figure set of ``result`` to ``out_dir`` (created); returns the files written."""
    return _write(build_figures(result), out_dir, formats)


def write_comparison(
    results: Mapping[str, RunResult], out_dir: Path, formats: Sequence[str] = ("png", "svg")
) -> list[Path]:
    """Write overlays of ``results`` (label -> RunResult, e.g. {"MPC": ..., "LQ": ...}) to ``out_dir``."""
    return _write(build_comparison(results), out_dir, formats)
