"""Thesis chapter 2's closed loops: the shipped specs of Tables 2.2 / 2.3 and their variants (g = 10, the typed-in
h, start and goal swapped), run by mmpc's simulator or by :func:`~mmpc.app.reports.ode45.simulink_ode45`, and the
step values (torque extrema, settling, overshoot) of a run under mmpc's or the thesis's definitions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mmpc import metrics
from mmpc.app.build import build_plant_robot, build_settings
from mmpc.app.experiment import run_spec
from mmpc.app.registry import LawReport
from mmpc.app.reports.ode45 import simulink_ode45
from mmpc.app.resources import specs_dir
from mmpc.app.spec import Spec, load_spec
from mmpc.app.tasks.joint import build_controller, joint_task
from mmpc.control.gains import horizon_from_natural
from mmpc.control.protocol import Controller
from mmpc.errors import MmpcError
from mmpc.robot import Robot
from mmpc.sim import ArmPlant, simulate

__all__ = [
    "G_THESIS",
    "OMEGA0S",
    "Q0",
    "Q_GOAL",
    "RS",
    "STOP",
    "STOP_R150",
    "T22",
    "T23",
    "TORQUES",
    "ZETA",
    "Run",
    "chapter2_spec",
    "lq_spec",
    "mpc_spec",
    "run_closed_loop",
    "run_thesis_solver",
    "settling_interpolated",
    "step_values",
    "thesis_run",
]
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
class Run:
    """What a table needs of a run: samples, goal, start, gains."""

    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    q0: np.ndarray
    q_goal: np.ndarray
    kp: float
    kd: float


def chapter2_spec(name: str, overrides: list[str]) -> Spec:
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


Q0, Q_GOAL = "[1.5707963267948966, -1.5707963267948966]", "[-1.5707963267948966, 1.5707963267948966]"


def mpc_spec(omega0: float, thesis: bool = False, duration: float | None = None, dt: float = 1e-3) -> Spec:
    """A Table 2.2 column: ω0 + ζ (exact h, ρ = 0) or, ``thesis``, the typed-in h (4 decimals) and printed ρ."""
    sets = [f"task.duration={duration or 12 / omega0}", f"sim.dt={dt}"]
    if not thesis:
        return chapter2_spec("thesis_2dof_mpc.toml", [f"controller.omega0={omega0}", *sets])
    h = round(horizon_from_natural(omega0, ZETA, "velocity").h, 4)
    return chapter2_spec("thesis_2dof_mpc_97nm.toml", [f"controller.h={h}", f"controller.rho={T22[omega0][1]}", *sets])


def lq_spec(
    r: float, swapped: bool = False, q_vel: float = 0.0, duration: float | None = None, dt: float = 1e-3
) -> Spec:
    """A Table 2.3 column: LQ with weight R, Q = diag(1, q_vel), optionally with start and goal exchanged."""
    sets = [f"controller.r={r!r}", f"controller.q_vel={q_vel}", f"task.duration={duration or 12 * r**0.25}"]
    sets.append(f"sim.dt={dt}")
    return chapter2_spec("thesis_2dof_lq.toml", sets + ([f"task.q0={Q_GOAL}", f"task.q_goal={Q0}"] if swapped else []))


def thesis_run(table: str, column: float, solver: bool = True) -> Run:
    """The thesis's setup of a column of Table ``"2.2"`` (ω0) or ``"2.3"`` (R): g = 10, typed-in h / swapped
    LQ task; integrated by :func:`simulink_ode45` (``solver``) or by mmpc's RK4 at 0.1 ms (nearly continuous)."""
    dt = 1e-3 if solver else 1e-4
    spec = mpc_spec(column, thesis=True, dt=dt) if table == "2.2" else lq_spec(column, swapped=True, dt=dt)
    if not solver:
        return run_closed_loop(spec, G_THESIS)
    return run_thesis_solver(spec, G_THESIS, STOP_R150 if table == "2.3" and column == 1 / 150 else STOP)
