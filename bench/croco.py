"""crocoddyl (box-FDDP) on the arm tasks: the minimum time by bisection on the horizon, and a receding-horizon MPC
peer of fl-cmpc. Bench only (``import crocoddyl`` is optional: :func:`available`).

Both use the robot's Pinocchio model (``DifferentialActionModelFreeFwdDynamics``, full actuation, RK4 nodes),
torque limits as box-FDDP's control bounds (hard), the speed limits as a quadratic barrier on the state (soft).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np


def unavailable(robot: Any) -> str | None:
    """Why crocoddyl cannot run on ``robot`` here, or None: not installed, or its forward dynamics differ from
    ``pin.aba`` (a libcrocoddyl built against another Pinocchio than the ``pin`` wheel reads the model's memory
    with another layout)."""
    try:
        import crocoddyl
    except ImportError:
        return "crocoddyl is not installed (pip install mmpc[trajopt])"
    import pinocchio as pin

    n = robot.nv
    state = crocoddyl.StateMultibody(robot.model)
    dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(
        state, crocoddyl.ActuationModelFull(state), crocoddyl.CostModelSum(state, n)
    )
    data = dam.createData()
    rng = np.random.default_rng(0)
    x, u = rng.normal(size=2 * n), rng.normal(size=n)
    dam.calc(data, x, u)
    want = pin.aba(robot.model, robot.model.createData(), x[:n], x[n:], u)
    err = float(np.abs(np.asarray(data.xout) - want).max())
    if not err < 1e-9 * max(1.0, float(np.abs(want).max())):
        return (
            f"crocoddyl {crocoddyl.__version__}'s forward dynamics differ from pin.aba (pin {pin.__version__}) by "
            f"{err:.3g} at a random state: libcrocoddyl was built against another Pinocchio"
        )
    return None


def _problem(
    model: Any,
    x0: np.ndarray,
    x_goal: np.ndarray,
    N: int,
    dt: float,
    tau: np.ndarray,
    v_max: np.ndarray,
    w_run: float,
    w_term: float,
) -> Any:
    import crocoddyl

    state = crocoddyl.StateMultibody(model)
    act = crocoddyl.ActuationModelFull(state)
    nu, nq = model.nv, model.nq

    def costs(terminal: bool) -> Any:
        c = crocoddyl.CostModelSum(state, nu)
        goal = crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelState(state, x_goal, nu))
        c.addCost("goal", goal, w_term if terminal else w_run)
        lim = np.concatenate([np.full(nq, 1e3), v_max])
        barrier = crocoddyl.ActivationModelQuadraticBarrier(crocoddyl.ActivationBounds(-lim, lim))
        c.addCost("speed", crocoddyl.CostModelResidual(state, barrier, crocoddyl.ResidualModelState(state, nu)), 1e4)
        if not terminal:
            c.addCost("effort", crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelControl(state, nu)), 1e-5)
        return c

    def node(terminal: bool) -> Any:
        dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, act, costs(terminal))
        iam = crocoddyl.IntegratedActionModelRK(dam, crocoddyl.RKType.four, 0.0 if terminal else dt)
        iam.u_lb, iam.u_ub = -tau, tau
        return iam

    return crocoddyl.ShootingProblem(x0, [node(False) for _ in range(N)], node(True))


def min_time_bisection(
    robot: Any,
    q0: np.ndarray,
    qg: np.ndarray,
    tau: float | np.ndarray,
    v_max: np.ndarray,
    N: int = 60,
    lo: float = 0.2,
    hi: float = 1.0,
    tol: float = 1e-3,
    goal_tol: float = 1e-2,
) -> tuple[float, float, int]:
    """Bisection on T: feasible when box-FDDP reaches the goal (|x(T) - x_goal| <= goal_tol) within the speed limits
    (1 %). Returns (T, wall time [s], solves)."""
    import crocoddyl

    n = robot.nv
    tau = np.broadcast_to(np.asarray(tau, float), (n,)).copy()
    x0, xg = np.concatenate([q0, np.zeros(n)]), np.concatenate([qg, np.zeros(n)])
    start, solves = time.perf_counter(), 0

    def feasible(T: float) -> bool:
        nonlocal solves
        solves += 1
        problem = _problem(robot.model, x0, xg, N, T / N, tau, v_max, 1e-3, 1e4)
        solver = crocoddyl.SolverBoxFDDP(problem)
        xs = [x0 + (xg - x0) * k / N for k in range(N + 1)]
        solver.solve(xs, [np.zeros(n)] * N, 300)
        x_end = np.asarray(solver.xs[-1])
        v = np.abs(np.asarray(solver.xs)[:, n:])
        return bool(np.abs(x_end - xg).max() <= goal_tol and np.all(v <= 1.01 * v_max))

    if not feasible(hi):
        return float("nan"), time.perf_counter() - start, solves
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return hi, time.perf_counter() - start, solves


class CrocoMPC:
    """Receding-horizon box-FDDP: horizon ``horizon`` [s] of ``nodes`` RK4 nodes, re-solved at every call (the
    simulator's control period), warm-started with the previous solution shifted by one node; applies u₀.
    ``solve_times`` / ``solve_cpu``: per call [s]."""

    def __init__(
        self,
        robot: Any,
        q_goal: np.ndarray,
        tau: float | np.ndarray,
        v_max: np.ndarray,
        horizon: float = 0.5,
        nodes: int = 50,
        iterations: int = 10,
    ) -> None:
        import crocoddyl

        n = robot.nv
        self.n, self.iterations = n, iterations
        self.tau = np.broadcast_to(np.asarray(tau, float), (n,)).copy()
        xg = np.concatenate([q_goal, np.zeros(n)])
        self.problem = _problem(robot.model, xg.copy(), xg, nodes, horizon / nodes, self.tau, v_max, 1.0, 1e3)
        self.solver = crocoddyl.SolverBoxFDDP(self.problem)
        self.xs: list[np.ndarray] | None = None
        self.us: list[np.ndarray] | None = None
        self.solve_times: list[float] = []
        self.solve_cpu: list[float] = []
        self.iters: list[int] = []

    def reset(self, t0: float, q: np.ndarray, v: np.ndarray) -> None:
        self.xs = self.us = None
        self.solve_times, self.solve_cpu, self.iters = [], [], []

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        x = np.concatenate([q, v])
        self.problem.x0 = x
        N = self.problem.T
        if self.xs is None:
            xs, us = [x] * (N + 1), [np.zeros(self.n)] * N
        else:
            xs, us = [x, *self.xs[2:], self.xs[-1]], [*self.us[1:], self.us[-1]]
        w, c = time.perf_counter(), time.thread_time()
        self.solver.solve(xs, us, self.iterations, False)
        self.solve_times.append(time.perf_counter() - w)
        self.solve_cpu.append(time.thread_time() - c)
        self.iters.append(self.solver.iter)
        self.xs, self.us = [np.asarray(z) for z in self.solver.xs], [np.asarray(z) for z in self.solver.us]
        return np.clip(self.us[0], -self.tau, self.tau)
