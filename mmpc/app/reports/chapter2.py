r"""Thesis chapter 2 next to mmpc: Tables 2.2 and 2.3, the sect. 2.4.2 comparison, the sect. 2.6.4 run.

Every column is a nonlinear closed loop on ``urdf/planar_2dof.urdf`` (computed torque, eq. 2.28, with the
predictive law eq. 2.38 or the LQ law eq. 2.53) started from the spec files in ``controllers/``. Values:

* ``mmpc``: the spec as it is (g = 9.81 m/s², exact h = √2/ω0, RK4 1 ms), metrics as mmpc defines them:
  settling into ±5 % of the step, overshoot in % of the step (:mod:`mmpc.metrics`);
* ``thesis def``: the same run, metrics as the thesis apparently computed them (docs/errata.md, "Chapter 2
  tables"): band ±0.05 rad, D(%) = 100 × overshoot in rad;
* ``swapped`` / ``Q = I`` (Table 2.3): start and goal exchanged / the stated Q = I (q_vel = 1), thesis defs;
* ``g=10``: the thesis's constants, found here: g = 10 m/s², h typed in with 4 decimals (Table 2.2),
  Table 2.3 with start and goal swapped; RK4 0.1 ms (close to continuous), thesis defs;
* ``solver``: the same constants integrated like Simulink's ode45 (:func:`simulink_ode45`: Dormand–Prince,
  RelTol = 1e-6, AbsTol "auto", max step = stop time/50, stop time 10 s, 3 s for R = 1/150); extrema over
  the solver's output points, settling by linear interpolation of the last exit from ±0.05 rad.

A value that truncates to the printed digits (the thesis truncates: docs/errata.md) is marked ``=``.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from mmpc import metrics
from mmpc.app.build import LawReport, build_plant_robot, build_settings
from mmpc.app.experiment import run_spec
from mmpc.app.resources import specs_dir
from mmpc.app.spec import Spec, load_spec
from mmpc.app.tasks.joint import build_controller, joint_task
from mmpc.control.gains import horizon_from_natural, settling_time_estimate
from mmpc.control.protocol import Controller
from mmpc.errors import MmpcError
from mmpc.robot import Robot
from mmpc.sim import ArmPlant, simulate

SPECS = specs_dir()
OMEGA0S = (1.0, 4.0, 8.0, 9.0)  # Table 2.2 [rad/s]
RS = (1.0, 1 / 100, 1 / 150, 1 / 200)  # Table 2.3
ZETA = math.sqrt(2) / 2
G_THESIS = 10.0  # [m/s²]: reproduces every t = 0 torque of Tables 2.2 / 2.3 (2 kp π + 2 g)
STOP = 10.0  # [s] Simulink stop time of the thesis's runs (max step 0.2 s) ...
# ... except R = 1/150: a FIT, chosen among the stop times 2–30 s as the only one giving the two printed values it
# reproduces (its τ1min, τ2min), so those two are no evidence for the solver hypothesis (docs/reproduction.md, item 3)
STOP_R150 = 3.0

# Printed values (strings keep the printed digits). Table 2.2: h, rho, tau..., t(±5%), D(%); both joints
# print the same t and D.
T22 = {
    1.0: ("1.41", "1.82e-8", "-26.28", "21.15", "-1.76", "1.21", "6.19", "13.56"),
    4.0: ("0.35", "1.14e-9", "-120.50", "53.66", "-28.53", "19.23", "1.55", "13.58"),
    8.0: ("0.17", "2.85e-10", "-422.01", "170.77", "-115.68", "78.32", "0.77", "13.58"),
    9.0: ("0.15", "1.66e-10", "-529.16", "212.24", "-145.80", "99.21", "0.68", "13.58"),
}
T23 = {
    1.0: ("-21.15", "26.28", "-1.21", "1.76", "6.19", "13.56"),
    1 / 100: ("-39.46", "82.83", "-12.21", "17.80", "1.96", "13.56"),
    1 / 150: ("-44.88", "96.95", "-14.75", "21.48", "1.78", "13.56"),
    1 / 200: ("-49.19", "108.85", "-17.09", "25.03", "1.64", "13.56"),
}
TORQUES = ("tau1_min", "tau1_max", "tau2_min", "tau2_max")


@dataclass(frozen=True)
class Row:
    """One quantity: the printed value (or None) and one value per variant (None: not applicable)."""

    quantity: str
    thesis: str | None
    values: tuple[float | None, ...]


@dataclass(frozen=True)
class Block:
    """One thesis column (an ω0, an R, a controller)."""

    label: str
    rows: tuple[Row, ...]


@dataclass(frozen=True)
class Table:
    """One thesis table: its columns (blocks), the variants compared, and the thesis's claims checked."""

    title: str
    variants: tuple[str, ...]
    blocks: tuple[Block, ...]
    checks: tuple[tuple[str, bool], ...] = ()


def truncates_to(value: float | None, printed: str) -> bool:
    """True when ``value`` truncated (toward zero) to the digits of ``printed`` gives ``printed``."""
    if value is None or not math.isfinite(value):
        return False
    mantissa, _, exp = printed.lower().partition("e")
    scale = 10.0 ** int(exp) if exp else 1.0
    decimals = len(mantissa.partition(".")[2])
    x = value / scale * 10**decimals
    return math.trunc(x + math.copysign(1e-9, x)) == round(float(mantissa) * 10**decimals)


# --- the thesis's solver ------------------------------------------------------------------------------------
_C = (1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0)
_A = (
    (1 / 5,),
    (3 / 40, 9 / 40),
    (44 / 45, -56 / 15, 32 / 9),
    (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
    (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
    (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84),
)
_E = np.array([71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])


def simulink_ode45(
    f: Callable[[float, np.ndarray], np.ndarray],
    t_end: float,
    x0: np.ndarray,
    rtol: float = 1e-6,
    atol: float = 1e-6,
    max_step: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Output points (t, X) of a Dormand–Prince integration with the step control of MATLAB's ``ode45``.

    Initial step :math:`1/\\|f_0 / \\max(|x_0|, a/r)\\|_\\infty \\cdot 0.8 r^{1/5}` (capped by ``max_step``),
    error :math:`h \\|E f / \\max(|x|, |x_{new}|, a_i/r)\\|_\\infty \\le r`, growth ≤ 5×, shrink ≥ 0.1× after a
    first rejection and 0.5× after the next, no growth after a rejection. Simulink's "auto" absolute tolerance
    raises :math:`a_i` to r × the largest |x_i| seen so far. Default max step: Simulink's t_end/50. One output
    per accepted step (refine factor 1). Used only to show how the thesis sampled its tables.
    """
    hmax = t_end / 50 if max_step is None else max_step
    t, x = 0.0, np.asarray(x0, float).copy()
    k = np.zeros((7, x.size))
    k[0] = f(t, x)
    seen = np.abs(x)
    h = min(hmax, t_end)
    rh = np.max(np.abs(k[0]) / np.maximum(np.abs(x), atol / rtol)) / (0.8 * rtol**0.2)
    if h * rh > 1:
        h = 1 / rh
    ts, xs = [t], [x.copy()]
    while t < t_end:
        h = min(hmax, h)
        if 1.1 * h >= t_end - t:
            h = t_end - t
        failed = False
        while True:
            for i in range(5):
                k[i + 1] = f(t + _C[i] * h, x + h * (np.asarray(_A[i]) @ k[: i + 1]))
            x_new = x + h * (np.asarray(_A[5]) @ k[:6])
            k[6] = f(t + h, x_new)
            weight = np.maximum(np.maximum(np.abs(x), np.abs(x_new)), np.maximum(atol / rtol, seen))
            err = h * np.max(np.abs(_E @ k) / weight)
            if err <= rtol:
                break
            h = max(16 * np.spacing(t), h * max(0.1, 0.8 * (rtol / err) ** 0.2) if not failed else 0.5 * h)
            failed = True
        t, x = t + h, x_new
        k[0] = k[6]
        seen = np.maximum(seen, np.abs(x))
        ts.append(t)
        xs.append(x.copy())
        if not failed:
            grow = 1.25 * (err / rtol) ** 0.2
            h = h / grow if grow > 0.2 else 5 * h
    return np.array(ts), np.array(xs)


# --- runs ---------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Run:
    """What a table needs of a run: samples, goal, start, gains."""

    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    q0: np.ndarray
    q_goal: np.ndarray
    kp: float
    kd: float


def _spec(name: str, overrides: list[str]) -> Spec:
    path = SPECS / name
    if not path.is_file():
        raise MmpcError(f"{path}: missing (a shipped spec of mmpc; reinstall the package)")
    return load_spec(path, overrides)


def _with_gravity(robot: Robot, g: float) -> None:
    grav = robot.model.gravity
    grav.linear = grav.linear * (g / np.linalg.norm(grav.linear))
    robot.model.gravity = grav


def _setup(spec: Spec, g: float) -> tuple[Robot, Controller, tuple[float, float], np.ndarray, np.ndarray]:
    """The robot (|gravity| = g), the controller, its first joint's (kp, kd), q0 and q_goal of a spec."""
    task = joint_task(spec)
    _with_gravity(task.robot, g)
    built = build_controller(task)
    return task.robot, built.controller, _first_gains(built.report), task.q0, task.q_goal


def _first_gains(report: LawReport) -> tuple[float, float]:
    if report.kp is None or report.kd is None:
        raise MmpcError(f"{report.kind}: the chapter 2 tables need a controller with kp and kd")
    return report.kp[0], report.kd[0]


def run_closed_loop(spec: Spec, g: float | None = None) -> Run:
    """The spec's closed loop (``run_spec``); with ``g`` the same run on a robot with |gravity| = g [m/s²]."""
    if g is None:
        res = run_spec(spec)
        rec, task, ctrl = res.recording, res.summary["task"], res.summary["controller"]
        q0, q_goal, kp, kd = task["q0"], task["q_goal"], ctrl["kp"][0], ctrl["kd"][0]
    else:
        robot, controller, (kp, kd), q0, q_goal = _setup(spec, g)
        plant = ArmPlant(build_plant_robot(spec, robot))
        rec = simulate(plant, controller, q0, np.zeros(robot.nv), build_settings(spec))
    return Run(rec.t, rec.q, rec.tau, np.asarray(q0), np.asarray(q_goal), kp, kd)


def run_thesis_solver(spec: Spec, g: float, stop: float) -> Run:
    """The spec's controller and plant (Pinocchio, |gravity| = g) integrated by :func:`simulink_ode45`."""
    robot, controller, (kp, kd), q0, q_goal = _setup(spec, g)
    plant = ArmPlant(robot)
    n = robot.nv

    def torque(t: float, x: np.ndarray) -> np.ndarray:
        return np.array(controller(t, x[:n], x[n:]), dtype=float)

    def f(t: float, x: np.ndarray) -> np.ndarray:
        return np.concatenate([x[n:], plant.rates(x[:n], x[n:], torque(t, x))[1]])

    t, x = simulink_ode45(f, stop, np.concatenate([q0, np.zeros(n)]))
    tau = np.array([torque(ti, xi) for ti, xi in zip(t, x, strict=True)])
    return Run(t, x[:, :n], tau, q0, q_goal, kp, kd)


def settling_interpolated(t: np.ndarray, y: np.ndarray, goal: float, band: float) -> float | None:
    """Last exit of |y − goal| from ``band``, linearly interpolated between samples [s]."""
    err = np.abs(y - goal)
    out = np.flatnonzero(err > band)
    if out.size == 0:
        return 0.0
    k = int(out[-1])
    if k == len(t) - 1:
        return None
    return float(t[k] + (err[k] - band) / (err[k] - err[k + 1]) * (t[k + 1] - t[k]))


def step_values(run: Run, definition: str) -> dict[str, float | None]:
    """Torque extrema, settling time and overshoot of joints 1 and 2 under ``definition``.

    ``"mmpc"``: ±5 % of the step, overshoot in % of the step; ``"thesis"``: ±0.05 rad, 100 × overshoot [rad];
    ``"thesis-interp"``: as ``"thesis"`` with the band crossing interpolated (the solver's sparse samples).
    """
    out: dict[str, float | None] = {}
    for j in range(2):
        out[f"tau{j + 1}_min"] = float(run.tau[:, j].min())
        out[f"tau{j + 1}_max"] = float(run.tau[:, j].max())
    rel, absolute = metrics.overshoot(run.q[:, :2], run.q_goal[:2])
    if definition == "mmpc":
        settle = metrics.settling_time(run.t, run.q[:, :2], run.q_goal[:2], 0.05, "relative")
        shoot = rel
    elif definition == "thesis":
        settle = metrics.settling_time(run.t, run.q[:, :2], run.q_goal[:2], 0.05, "absolute")
        shoot = [100 * a for a in absolute]
    else:
        settle = [settling_interpolated(run.t, run.q[:, j], run.q_goal[j], 0.05) for j in range(2)]
        shoot = [100 * a for a in absolute]
    for j in range(2):
        out[f"t{j + 1}"] = settle[j]
        out[f"D{j + 1}"] = shoot[j]
    return out


Column = dict[str, float | None]  # one variant's values by quantity


def _rows(printed: Mapping[str, str | None], columns: list[Column], keys: list[str]) -> tuple[Row, ...]:
    return tuple(Row(k, printed.get(k), tuple(c.get(k) for c in columns)) for k in keys)


def _num(col: Column, key: str) -> float:
    """A value every run has (torque extrema, overshoot, energy)."""
    value = col[key]
    if value is None:
        raise MmpcError(f"chapter 2: the run has no {key}")
    return value


def _time(col: Column, key: str) -> float:
    """A settling time [s]; inf when the run has not settled."""
    value = col[key]
    return math.inf if value is None else value


# --- tables -------------------------------------------------------------------------------------------------
STEP_KEYS = ["kp", "kd", *TORQUES, "t1", "t2", "D1", "D2"]


def _printed_step(values: tuple[str, ...]) -> dict[str, str | None]:
    tau, t, d = values[:4], values[4], values[5]
    return {**dict(zip(TORQUES, tau, strict=True)), "t1": t, "t2": t, "D1": d, "D2": d}


def _roots_rho(omega0: float, normalized: bool) -> float:
    """ρ (eq. 2.43) from numpy.roots of eq. 2.44 corrected, in x = ω0 h (normalized) or in h: the round-off."""
    if normalized:
        h = np.roots([1.0, -4 * ZETA, 2.0]).real.min() / omega0
    else:
        h = np.roots([omega0**2, -4 * ZETA * omega0, 2.0]).real.min()
    return float((2 - (omega0 * h) ** 2) / (4 * omega0**2))


Q0, Q_GOAL = "[1.5707963267948966, -1.5707963267948966]", "[-1.5707963267948966, 1.5707963267948966]"


def mpc_spec(omega0: float, thesis: bool = False, duration: float | None = None, dt: float = 1e-3) -> Spec:
    """A Table 2.2 column: ω0 + ζ (exact h, ρ = 0) or, ``thesis``, the typed-in h (4 decimals) and printed ρ."""
    sets = [f"task.duration={duration or 12 / omega0}", f"sim.dt={dt}"]
    if not thesis:
        return _spec("thesis_2dof_mpc.toml", [f"controller.omega0={omega0}", *sets])
    h = round(horizon_from_natural(omega0, ZETA, "velocity").h, 4)
    return _spec("thesis_2dof_mpc_97nm.toml", [f"controller.h={h}", f"controller.rho={T22[omega0][1]}", *sets])


def lq_spec(
    r: float, swapped: bool = False, q_vel: float = 0.0, duration: float | None = None, dt: float = 1e-3
) -> Spec:
    """A Table 2.3 column: LQ with weight R, Q = diag(1, q_vel), optionally with start and goal exchanged."""
    sets = [f"controller.r={r!r}", f"controller.q_vel={q_vel}", f"task.duration={duration or 12 * r**0.25}"]
    sets.append(f"sim.dt={dt}")
    return _spec("thesis_2dof_lq.toml", sets + ([f"task.q0={Q_GOAL}", f"task.q_goal={Q0}"] if swapped else []))


def thesis_run(table: str, column: float, solver: bool = True) -> Run:
    """The thesis's setup of a column of Table ``"2.2"`` (ω0) or ``"2.3"`` (R): g = 10, typed-in h / swapped
    LQ task; integrated by :func:`simulink_ode45` (``solver``) or by mmpc's RK4 at 0.1 ms (nearly continuous)."""
    dt = 1e-3 if solver else 1e-4
    spec = mpc_spec(column, thesis=True, dt=dt) if table == "2.2" else lq_spec(column, swapped=True, dt=dt)
    if not solver:
        return run_closed_loop(spec, G_THESIS)
    return run_thesis_solver(spec, G_THESIS, STOP_R150 if table == "2.3" and column == 1 / 150 else STOP)


def table_2_2(omega0s: tuple[float, ...] = OMEGA0S) -> Table:
    """Table 2.2: predictive law, velocity cost, ζ = √2/2, ω0 ∈ {1, 4, 8, 9}."""
    blocks = []
    for w in omega0s:
        p, hz = T22[w], horizon_from_natural(w, ZETA, "velocity")
        ours, g10, solver = run_closed_loop(mpc_spec(w)), thesis_run("2.2", w, False), thesis_run("2.2", w)
        runs, defs = (ours, ours, g10, solver), ("mmpc", "thesis", "thesis", "thesis-interp")
        cols = [step_values(run, d) | {"kp": run.kp, "kd": run.kd} for run, d in zip(runs, defs, strict=True)]
        for c in cols[:2]:
            c.update(h=hz.h, rho=hz.rho)
        for c in cols[2:]:
            c.update(h=round(hz.h, 4), rho=float(p[1]), rho_roots_x=_roots_rho(w, True))
            c.update(rho_roots_h=_roots_rho(w, False))
        printed = {"h": p[0], "rho": p[1], "rho_roots_x": p[1], "rho_roots_h": p[1], **_printed_step(p[2:])}
        if w == 4.0:
            printed.update(kp="15.99", kd="5.65")  # sect. 2.3.3
        keys = ["h", "rho", "rho_roots_x", "rho_roots_h", *STEP_KEYS]
        blocks.append(Block(f"omega0 = {w:g} rad/s", _rows(printed, cols, keys)))
    return Table("Table 2.2 (MPC, velocity cost)", ("mmpc", "thesis def", "g=10", "solver"), tuple(blocks))


def table_2_3(rs: tuple[float, ...] = RS) -> Table:
    """Table 2.3: LQ (eq. 2.53), R ∈ {1, 1/100, 1/150, 1/200}; also Q = I and start/goal swapped."""
    blocks, checks = [], []
    for r in rs:
        ours, swapped = run_closed_loop(lq_spec(r)), run_closed_loop(lq_spec(r, swapped=True))
        q_eye = run_closed_loop(lq_spec(r, q_vel=1.0, duration=max(12 * r**0.25, 6.0)))
        runs = (ours, ours, swapped, q_eye, thesis_run("2.3", r, False), thesis_run("2.3", r))
        defs = ("mmpc", "thesis", "thesis", "thesis", "thesis", "thesis-interp")
        cols = [step_values(run, d) | {"kp": run.kp, "kd": run.kd} for run, d in zip(runs, defs, strict=True)]
        printed = _printed_step(T23[r])
        if r == 1 / 150:
            printed.update(kp="12.24", kd="4.94")  # sect. 2.4.2
        label = "R = 1" if r == 1 else f"R = 1/{round(1 / r)}"
        blocks.append(Block(label, _rows(printed, cols, STEP_KEYS)))
        pairs = (("tau1_min", "tau1_max"), ("tau1_max", "tau1_min"), ("tau2_min", "tau2_max"), ("tau2_max", "tau2_min"))
        negated = all(math.isclose(_num(cols[2], a), -_num(cols[0], b), rel_tol=1e-9, abs_tol=1e-9) for a, b in pairs)
        checks.append((f"{label}: swapped torques are the negated unswapped ones", negated))
    variants = ("mmpc", "thesis def", "swapped", "Q = I", "g=10", "solver")
    return Table("Table 2.3 (LQ, Q = diag(1, 0))", variants, tuple(blocks), tuple(checks))


def comparison_2_4_2(window: float = 5.0) -> Table:
    """Sect. 2.4.2: MPC h = 0.1961, ρ = 0.0312 vs LQ R = 1/150, with our PID baseline (gains are ours)."""
    specs = ("thesis_2dof_mpc_97nm.toml", "thesis_2dof_lq.toml", "thesis_2dof_pid.toml")
    runs = [run_closed_loop(_spec(s, [])) for s in specs]
    g10 = [run_closed_loop(_spec(s, [f"task.duration={window}"]), G_THESIS) for s in specs[:2]]
    cols = []
    for i, run in enumerate(runs):
        ours, thesis = step_values(run, "mmpc"), step_values(run, "thesis")
        col: dict[str, float | None] = {"kp": run.kp, "kd": run.kd}
        col["max_abs_tau"] = float(np.abs(run.tau).max())
        col["max_abs_tau_g10"] = float(np.abs(g10[i].tau).max()) if i < 2 else None
        col.update(t1=ours["t1"], t2=ours["t2"], t1_rad=thesis["t1"], t2_rad=thesis["t2"])
        col.update(D1=ours["D1"], D2=ours["D2"], D1_rad=thesis["D1"], D2_rad=thesis["D2"])
        keep = run.t <= window + 1e-12
        col["energy"] = metrics.energy(run.t[keep], run.tau[keep])  # ∫ τᵀτ dt over [0, window]
        cols.append(col)
    keys = ["kp", "kd", "max_abs_tau", "max_abs_tau_g10", "t1", "t2", "t1_rad", "t2_rad"]
    keys += ["D1", "D2", "D1_rad", "D2_rad", "energy"]
    printed = [{"kp": "12.25", "kd": "6.30", "max_abs_tau": "97", "max_abs_tau_g10": "97"}]
    printed.append({"kp": "12.24", "kd": "4.94", "max_abs_tau": "97", "max_abs_tau_g10": "97"})
    printed.append({})
    labels = ("MPC h=0.1961 rho=0.0312", "LQ R=1/150", "PID (our gains)")
    blocks = tuple(Block(lab, _rows(p, [c], keys)) for lab, p, c in zip(labels, printed, cols, strict=True))
    mpc, lq, pid = cols
    checks = (
        ("max|tau| ~ 97 N m, MPC and LQ (within 1 N m)", all(abs(_num(c, "max_abs_tau") - 97) < 1 for c in cols[:2])),
        (
            "MPC overshoot < 0.01 rad ('without overshooting')",
            max(_num(mpc, "D1_rad"), _num(mpc, "D2_rad")) / 100 < 0.01,
        ),
        (
            "MPC overshoot < LQ overshoot",
            max(_num(mpc, "D1"), _num(mpc, "D2")) < min(_num(lq, "D1"), _num(lq, "D2")),
        ),
        (
            f"MPC energy < LQ energy (0-{window:g} s, 'energy consumption lower')",
            _num(mpc, "energy") < _num(lq, "energy"),
        ),
        (
            "MPC and LQ settle faster than PID (0.05 rad band)",
            max(_time(mpc, "t1_rad"), _time(lq, "t1_rad")) < _time(pid, "t1_rad"),
        ),
    )
    return Table(f"Sect. 2.4.2 comparison (energy over 0-{window:g} s)", ("mmpc",), blocks, checks)


def three_dof_2_6_4() -> Table:
    """Sect. 2.6.4: 3-DOF arm, effort cost, ω0 = 2.79, ζ = 0.999/√2: T(±5 %) ≤ 1.7 s and |τ| ≤ 100 N m?"""
    spec = _spec("thesis_3dof_mpc.toml", [])
    law = spec.section("controller")
    res = run_spec(spec)
    m, c = res.summary["metrics"], res.summary["controller"]
    rad = metrics.settling_time(res.recording.t, res.recording.q, res.summary["task"]["q_goal"], 0.05, "absolute")
    col: dict[str, float | None] = {"h": c["h"][0], "rho": c["rho"][0], "kp": c["kp"][0], "kd": c["kd"][0]}
    col["T_eq_2_93"] = settling_time_estimate(law["omega0"], law["zeta"])
    for j in range(3):
        col[f"t{j + 1}"], col[f"t{j + 1}_rad"] = m["settling_time"][j], rad[j]
        col[f"tau{j + 1}_min"], col[f"tau{j + 1}_max"] = m["tau_min"][j], m["tau_max"][j]
    col["max_abs_tau"] = m["max_abs_tau"]
    printed = {"h": "0.5064", "rho": "6.5021e-5", "kp": "7.78", "kd": "3.94", "T_eq_2_93": "1.7"}
    keys = list(col)
    checks = (
        ("settling <= 1.7 s, band 5 % of the step", all(x is not None and x <= 1.7 for x in m["settling_time"])),
        ("settling <= 1.7 s, band 0.05 rad (Tables 2.2/2.3)", all(x is not None and x <= 1.7 for x in rad)),
        ("|tau| <= 100 N m", m["max_abs_tau"] <= 100.0),
    )
    block = Block(f"omega0 = {law['omega0']:g} rad/s", _rows(printed, [col], keys))
    return Table("Sect. 2.6.4 (3-DOF arm)", ("mmpc",), (block,), checks)


def chapter2_tables(
    omega0s: tuple[float, ...] = OMEGA0S, rs: tuple[float, ...] = RS, extras: bool = True
) -> list[Table]:
    """All chapter 2 tables; ``omega0s``/``rs`` select columns, ``extras`` adds sect. 2.4.2 and 2.6.4."""
    for w in omega0s:
        if w not in T22:
            raise MmpcError(f"omega0 = {w} is not a column of Table 2.2 (one of {list(T22)})")
    for r in rs:
        if r not in T23:
            raise MmpcError(f"R = {r} is not a column of Table 2.3 (one of {list(T23)})")
    tables = [table_2_2(omega0s), table_2_3(rs)]
    return [*tables, comparison_2_4_2(), three_dof_2_6_4()] if extras else tables


# --- output -------------------------------------------------------------------------------------------------
def _cell(value: float | None, printed: str | None) -> str:
    if value is None:
        return "-"
    text = f"{value:.4g}" if value != 0 and (abs(value) < 1e-3 or abs(value) >= 1e5) else f"{value:.4f}"
    return text + ("=" if printed is not None and truncates_to(value, printed) else "")


def format_table(table: Table) -> str:
    head = ["quantity", "thesis", *table.variants]
    lines = [table.title, "=" * len(table.title)]
    for block in table.blocks:
        body = [[r.quantity, r.thesis or "-", *(_cell(v, r.thesis) for v in r.values)] for r in block.rows]
        widths = [max(len(x) for x in col) for col in zip(head, *body, strict=True)]
        lines += ["", block.label, "  ".join(h.rjust(w) for h, w in zip(head, widths, strict=True))]
        lines += ["  ".join(x.rjust(w) for x, w in zip(row, widths, strict=True)) for row in body]
    lines += [""] + [f"check: {'yes' if ok else 'NO '}  {text}" for text, ok in table.checks]
    return "\n".join(lines)


def table_json(table: Table) -> dict:
    blocks = {}
    for b in table.blocks:
        blocks[b.label] = {
            r.quantity: {
                "thesis": None if r.thesis is None else float(r.thesis),
                **dict(zip(table.variants, r.values, strict=True)),
                "agrees": [r.thesis is not None and truncates_to(v, r.thesis) for v in r.values],
            }
            for r in b.rows
        }
    return {"title": table.title, "variants": list(table.variants), "columns": blocks, "checks": dict(table.checks)}


LEGEND = re.sub(
    r":\w+:`([^`]*)`|``([^`]*)``", lambda m: m.group(1) or m.group(2), __doc__.split("Values:", 1)[1].strip()
)


def chapter2_report(
    json_output: bool = False,
    omega0s: tuple[float, ...] = OMEGA0S,
    rs: tuple[float, ...] = RS,
    extras: bool = True,
) -> str:
    """The chapter 2 report: plain-text tables (or one JSON object with the same numbers)."""
    tables = chapter2_tables(omega0s, rs, extras)
    if json_output:
        return json.dumps({"chapter": "chapter2", "tables": [table_json(t) for t in tables]})
    return "\n\n".join(["mmpc reproduce chapter2", LEGEND, *(format_table(t) for t in tables)])
