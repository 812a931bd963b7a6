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

:func:`write_comparison` overlays several controllers on one task (MPC vs LQ, Figs 2.14-2.18). The building blocks
(figure numbers, time-series and end-effector-path figures, the signals) are in :mod:`mmpc.viz.panels`.
Errors are e = y_ref − y (thesis: e = θ_d − θ).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TypeVar

import numpy as np
from matplotlib.figure import Figure

from mmpc.atomic import check_writable
from mmpc.errors import ParameterError
from mmpc.viz import style as st
from mmpc.viz.panels import (
    COMPARISON_NUMBERS,
    JOINT_NUMBERS,
    NO_NUMBERS,
    Numbers,
    Run,
    base_pose,
    column,
    ee_path_figure,
    grouped,
    marker,
    per_column,
    time_figure,
    titled,
    tracking_error,
)
from mmpc.viz.protocol import RunResult
from mmpc.viz.style import M_S2, NM, RAD, RAD_S, RAD_S2, M

FigureSet = Callable[[RunResult], dict[str, Figure]]
_Set = TypeVar("_Set", bound=FigureSet)
#: Figure set of each task kind.
FIGURE_SETS: dict[str, FigureSet] = {}


def register_figures(kind: str) -> Callable[[_Set], _Set]:
    """Decorator: make ``fn`` the figure set of task ``kind``."""

    def deco(fn: _Set) -> _Set:
        FIGURE_SETS[kind] = fn
        return fn

    return deco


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
    zoom = None if single else titled(numbers.ee_zoom, "zoom at the goal")
    figs["ee_path"] = ee_path_figure(runs, titled(numbers.ee, ee_title), markers, zoom=zoom)
    figs["joint_angles"] = time_figure(
        runs,
        lambda r: r.y,
        th,
        RAD,
        per_column(numbers.joints, lambda c: f"joint {c + 1}: real and desired", joints),
        desired=lambda r: r.y_ref,
    )
    e = [f"e{i + 1}" for i in range(n)]
    v = [f"v{i + 1}" for i in range(n)]
    tau = [f"τ{i + 1}" for i in range(n)]
    if single:
        panels_e = grouped(n, numbers.errors, "errors in the joint angles", e)
        panels_v = grouped(n, numbers.a_cmd, "synthetic controls", v)
        panels_t = grouped(rec.tau.shape[1], numbers.tau, "torques", tau)
    else:
        panels_e = per_column(numbers.errors, lambda c: f"error e{c + 1} in joint {c + 1}", joints)
        panels_v = per_column(numbers.a_cmd, lambda c: f"synthetic control v{c + 1}", joints)
        panels_t = per_column(numbers.tau, lambda c: f"torque τ{c + 1}", range(rec.tau.shape[1]))
    figs["errors"] = time_figure(runs, tracking_error, e, RAD, panels_e)
    if rec.a_cmd.shape[1]:
        figs["synthetic_controls"] = time_figure(runs, lambda r: r.a_cmd, v, RAD_S2, panels_v)
    figs["torques"] = time_figure(runs, lambda r: r.tau, tau, NM, panels_t)
    if numbers.velocities:
        w = [f"w{i + 1}" for i in range(rec.w.shape[1])]
        panels_w = grouped(rec.w.shape[1], numbers.velocities, "angular velocities", w)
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
    numbers = JOINT_NUMBERS.get(result.recording.y.shape[1], NO_NUMBERS)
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
        figs["tracking_error"] = time_figure(runs, tracking_error, e, one, panels("tracking error y_ref − y", ny, e))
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
    t0, t1 = st.zoom_window(rec.t, tracking_error(rec)[:, sl])
    figs: dict[str, Figure] = {}
    for c, (stem, nm) in enumerate((("xc", "x_c"), ("yc", "y_c"))):
        a, b = numbers[stem]
        panels = [(titled(a, f"{nm}: desired and real"), [0])]
        panels += [(titled(b, f"{nm}: zoom on the transient"), [0])] if b else []
        k = col + c
        fig = time_figure(run, column("y", k), [nm], M, panels, column("y_ref", k))
        if b:
            st.zoom_time(fig.axes[1], rec.t, np.column_stack([rec.y[:, k], rec.y_ref[:, k]]), t0, t1)
        figs[stem] = fig
    a, b = numbers["xy_path"]
    titles = (titled(a, "desired and real trajectory of C"), titled(b, "zoom") if b else None)
    pose = base_pose(result)
    figs["xy_path"] = st.path_figure(rec.t, rec.y[:, sl], rec.y_ref[:, sl], titles, markers, pose)
    title = titled(numbers["tracking_error"][0], "trajectory tracking error of C")
    figs["tracking_error"] = time_figure(run, lambda r: tracking_error(r)[:, sl], ["e_x", "e_y"], M, [(title, [0, 1])])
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
        panels = [(titled("3.18", "synthetic controls"), range(len(v)))]
        figs["synthetic_controls"] = time_figure(run, lambda r: r.a_cmd, v, M_S2, panels)
    tau = ["τ_R", "τ_L"] + [f"τ{i + 1}" for i in range(rec.tau.shape[1] - 2)]
    figs["wheel_torques"] = time_figure(
        run, lambda r: r.tau, tau, NM, [(titled("3.19", "wheel torques"), range(len(tau)))]
    )
    st.limit_lines(figs["wheel_torques"], ex.get("tau_limit"))
    pose = base_pose(result)
    if pose is not None:
        title = (titled("3.20", "base motion: axle midpoint A and heading"), None)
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
    target = marker(ex, "target", "N")
    standoff = marker(ex, "standoff", "M")
    marks = {k: v for k, v in (("target N", target), ("standoff M", standoff)) if v is not None}
    pose = base_pose(result)
    ground = None if pose is None else pose[:, :2]
    ee = ee_path_figure(run, titled("4.19", "end-effector path to the target"), marks, True, ground=ground)
    n = rec.y.shape[1] - 2
    if n < 1 or rec.y_ref.shape != rec.y.shape or rec.tau.shape[1] != n + 2 or rec.w.shape[1] != n + 2:
        return {**generic_figures(result), "ee_path": ee}
    numbers = {"xc": ("4.20", None), "yc": ("4.21", None), "xy_path": ("4.22", None), "tracking_error": ("4.23", None)}
    figs = _planar_set(result, 0, numbers, {k: v[:2] for k, v in marks.items()})
    nums = JOINT_NUMBERS[6] if n == 6 else NO_NUMBERS
    th, e, w, v, tau = ([f"{s}{k + 1}" for k in range(n)] for s in ("θ", "e", "w", "v", "τ"))
    panels = per_column(nums.joints, lambda c: f"arm joint {c + 1}: desired and real", range(n))
    figs["joint_angles"] = time_figure(run, lambda r: r.y[:, 2:], th, RAD, panels, lambda r: r.y_ref[:, 2:])
    arm_err = lambda r: tracking_error(r)[:, 2:]  # noqa: E731
    figs["errors"] = time_figure(run, arm_err, e, RAD, grouped(n, nums.errors, "articulation errors", e))
    panels = grouped(n, nums.velocities, "angular velocities", w)
    figs["joint_velocities"] = time_figure(run, lambda r: r.w[:, 2:], w, RAD_S, panels)
    if rec.a_cmd.shape[1] == n + 2:
        panels = grouped(n, nums.a_cmd, "arm synthetic controls", v)
        figs["synthetic_controls"] = time_figure(run, lambda r: r.a_cmd[:, 2:], v, RAD_S2, panels)
        panels = [("base synthetic controls", [0, 1])]
        figs["base_synthetic_controls"] = time_figure(run, lambda r: r.a_cmd[:, :2], ["v_x", "v_y"], M_S2, panels)
    figs["torques"] = time_figure(run, lambda r: r.tau[:, 2:], tau, NM, grouped(n, nums.tau, "arm torques", tau))
    panels = [(titled("4.24", "right wheel torque τ_R"), [0]), (titled("4.25", "left wheel torque τ_L"), [1])]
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
            numbers = COMPARISON_NUMBERS.get(first.recording.y.shape[1], NO_NUMBERS)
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
