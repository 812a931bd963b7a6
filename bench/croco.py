"""crocoddyl (box-FDDP) on the arm tasks: the minimum time by bisection on the horizon, and a receding-horizon MPC
peer of fl-cmpc. Bench only (``import crocoddyl`` is optional: :func:`available`).

Both use the robot's Pinocchio model (``DifferentialActionModelFreeFwdDynamics``, full actuation, RK4 nodes),
torque limits as box-FDDP's control bounds (hard), the speed limits as a quadratic barrier on the state (soft).
"""

from __future__ import annotations

import math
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
    constrained: bool = False,
) -> Any:
    """The MPC / bisection problem. ``constrained``: torque and speed limits as hard constraints of each node
    (mim-solvers' CSQP), instead of box-FDDP's control bounds and a speed barrier cost. One thread (fl-cmpc's
    share of the machine; the solve's CPU time is then its thread's)."""
    import crocoddyl

    state = crocoddyl.StateMultibody(model)
    act = crocoddyl.ActuationModelFull(state)
    nu, nq = model.nv, model.nq

    def costs(terminal: bool) -> Any:
        c = crocoddyl.CostModelSum(state, nu)
        # the distance to the goal: position and speed at the horizon's end, position only along it (a running
        # speed term in rad/s would make the MPC prefer a slow approach)
        weights = np.concatenate([np.ones(nq), np.full(model.nv, 1.0 if terminal else 0.0)])
        goal = crocoddyl.CostModelResidual(
            state,
            crocoddyl.ActivationModelWeightedQuad(weights),
            crocoddyl.ResidualModelState(state, x_goal, nu),
        )
        c.addCost("goal", goal, w_term if terminal else w_run)
        lim = np.concatenate([np.full(nq, 1e3), v_max])
        if not constrained:
            barrier = crocoddyl.ActivationModelQuadraticBarrier(crocoddyl.ActivationBounds(-lim, lim))
            speed = crocoddyl.CostModelResidual(state, barrier, crocoddyl.ResidualModelState(state, nu))
            c.addCost("speed", speed, 1e4)
        if not terminal:
            c.addCost("effort", crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelControl(state, nu)), 1e-5)
        return c

    def node(terminal: bool) -> Any:
        if constrained:
            lim = np.concatenate([np.full(nq, 1e3), v_max])
            cons = crocoddyl.ConstraintModelManager(state, nu)
            speed = crocoddyl.ResidualModelState(state, nu)
            cons.addConstraint("speed", crocoddyl.ConstraintModelResidual(state, speed, -lim, lim))
            if not terminal:
                torque = crocoddyl.ResidualModelControl(state, nu)
                cons.addConstraint("torque", crocoddyl.ConstraintModelResidual(state, torque, -tau, tau))
            dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, act, costs(terminal), cons)
        else:
            dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, act, costs(terminal))
        iam = crocoddyl.IntegratedActionModelRK(dam, crocoddyl.RKType.four, 0.0 if terminal else dt)
        iam.u_lb, iam.u_ub = -tau, tau
        return iam

    problem = crocoddyl.ShootingProblem(x0, [node(False) for _ in range(N)], node(True))
    problem.nthreads = 1
    return problem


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
    """Receding-horizon box-FDDP (``solver="box-fddp"``) or mim-solvers' CSQP (``"csqp"``, hard torque and speed
    constraints): horizon ``horizon`` [s] of ``nodes`` RK4 nodes, re-solved at every call (the simulator's control
    period) with at most ``iterations`` iterations, warm-started with the previous solution shifted by one node;
    applies u₀. ``solve_times`` / ``solve_cpu``: per call [s] (wall; the process's CPU time)."""

    def __init__(
        self,
        robot: Any,
        q_goal: np.ndarray,
        tau: float | np.ndarray,
        v_max: np.ndarray,
        horizon: float = 0.5,
        nodes: int = 50,
        iterations: int = 10,
        solver: str = "box-fddp",
    ) -> None:
        import crocoddyl

        if solver not in ("box-fddp", "csqp"):
            raise ValueError(f"CrocoMPC solver {solver!r}: 'box-fddp' or 'csqp'")

        n = robot.nv
        self.n, self.iterations = n, iterations
        self.tau = np.broadcast_to(np.asarray(tau, float), (n,)).copy()
        xg = np.concatenate([q_goal, np.zeros(n)])
        csqp = solver == "csqp"
        self.problem = _problem(robot.model, xg.copy(), xg, nodes, horizon / nodes, self.tau, v_max, 1.0, 1e3, csqp)
        if csqp:
            import mim_solvers  # after crocoddyl (its bindings register crocoddyl's types)

            self.solver = mim_solvers.SolverCSQP(self.problem)
        else:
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
        if self.xs is None or self.us is None:
            xs, us = [x] * (N + 1), [np.zeros(self.n)] * N
        else:  # shifted by one node (the period is one node: 0.5 s / 50 = 10 ms)
            xs, us = [x, *self.xs[2:], self.xs[-1]], [*self.us[1:], self.us[-1]]
        w, c = time.perf_counter(), time.process_time()
        self.solver.solve(xs, us, self.iterations, False)
        self.solve_times.append(time.perf_counter() - w)
        self.solve_cpu.append(time.process_time() - c)
        self.iters.append(self.solver.iter)
        self.xs, self.us = [np.asarray(z) for z in self.solver.xs], [np.asarray(z) for z in self.solver.us]
        return np.clip(self.us[0], -self.tau, self.tau)


# --- the peer venv: crocoddyl runs in .venv-peer (pin 4.0.0, the Pinocchio its wheel was built against) -------
# mmpc needs pin 4.1 (its native kernel), the crocoddyl 3.2.1 wheel pin 4.0: the MPC runs in a subprocess of the
# peer venv (``python bench/croco.py serve``), one JSON line per message on stdin/stdout, the plant in the main
# process (mmpc's simulator). This module imports neither mmpc nor crocoddyl at the top, so both venvs read it.

PEER_VERSIONS = {"pin": "4.0.0", "crocoddyl": "3.2.1", "mim-solvers": "0.3.0"}


class _Robot:
    """What :func:`_problem` / :class:`CrocoMPC` read of a robot, from a URDF in the peer venv."""

    def __init__(self, urdf: str) -> None:
        import pinocchio as pin

        self.model = pin.buildModelFromUrdf(urdf)
        self.nv = self.model.nv


def serve() -> None:
    """The peer side: ``{"urdf", "q_goal", "tau", "v_max", "horizon", "nodes", "iterations", "solver"}`` first
    (answered with the versions), then ``{"check": [x, u]}`` (crocoddyl's forward dynamics, for the caller's ABA
    oracle), ``{"reset": true}`` and ``{"q", "v"}`` (one solve: ``tau``, its CPU and wall time, iterations)."""
    import json
    import sys

    import crocoddyl
    import pinocchio as pin

    cfg = json.loads(sys.stdin.readline())
    robot = _Robot(cfg["urdf"])
    mpc = CrocoMPC(
        robot,
        np.asarray(cfg["q_goal"]),
        np.asarray(cfg["tau"]),
        np.asarray(cfg["v_max"]),
        cfg["horizon"],
        cfg["nodes"],
        cfg["iterations"],
        cfg["solver"],
    )
    out = sys.stdout

    def send(msg: dict[str, Any]) -> None:
        out.write(json.dumps(msg) + "\n")
        out.flush()

    versions = {"pin": pin.__version__, "crocoddyl": crocoddyl.__version__}
    if cfg["solver"] == "csqp":
        from importlib.metadata import version

        versions["mim_solvers"] = version("mim-solvers")
    send(versions)
    state = crocoddyl.StateMultibody(robot.model)
    dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(
        state, crocoddyl.ActuationModelFull(state), crocoddyl.CostModelSum(state, robot.nv)
    )
    dd = dam.createData()
    for line in sys.stdin:
        msg = json.loads(line)
        if "check" in msg:
            x, u = (np.asarray(z, float) for z in msg["check"])
            dam.calc(dd, x, u)
            send({"xout": np.asarray(dd.xout).tolist()})
        elif "reset" in msg:
            mpc.reset(0.0, np.zeros(robot.nv), np.zeros(robot.nv))
            send({})
        else:
            tau = mpc(0.0, np.asarray(msg["q"], float), np.asarray(msg["v"], float))
            send({"tau": tau.tolist(), "cpu": mpc.solve_cpu[-1], "wall": mpc.solve_times[-1], "iter": mpc.iters[-1]})


def peer_python(root: Any) -> str | None:
    """The peer venv's interpreter (``$MMPC_PEER_PYTHON``, else ``<root>/.venv-peer/bin/python``), or None."""
    import os
    from pathlib import Path

    p = os.environ.get("MMPC_PEER_PYTHON") or str(Path(root) / ".venv-peer" / "bin" / "python")
    return p if Path(p).exists() else None


class PeerMPC:
    """:class:`CrocoMPC` in the peer venv, as an mmpc controller called at every plant step (dt): it re-solves at
    every ``period`` and applies each solution after ``delay`` — None: at once; "measured": the peer's CPU time
    of that solve, rounded up to dt (the semantics of ``sim.compute_delay = "measured"``: a solve longer than the
    period skips the next ones until its command is out). The solve times are measured in the peer process (its
    thread CPU time and wall time around ``solver.solve``); the JSON exchange is outside them."""

    def __init__(
        self,
        python: str,
        urdf: str,
        q_goal: np.ndarray,
        tau: float | np.ndarray,
        v_max: np.ndarray,
        *,
        dt: float = 1e-3,
        period: float = 1e-2,
        delay: str | None = None,
        horizon: float = 0.5,
        nodes: int = 50,
        iterations: int = 10,
        solver: str = "box-fddp",
    ) -> None:
        import json
        import subprocess

        self._json, self.python = json, python
        n = len(q_goal)
        self.proc = subprocess.Popen(
            [python, __file__, "serve"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )
        cfg = {
            "urdf": urdf,
            "q_goal": list(map(float, q_goal)),
            "tau": np.broadcast_to(np.asarray(tau, float), (n,)).tolist(),
            "v_max": list(map(float, v_max)),
            "horizon": horizon,
            "nodes": nodes,
            "iterations": iterations,
            "solver": solver,
        }
        self.versions = self._ask(cfg)
        self.dt, self.every, self.delay = dt, round(period / dt), delay
        if delay not in (None, "measured"):
            raise ValueError(f"PeerMPC delay {delay!r}: None or 'measured'")
        self.solve_cpu: list[float] = []
        self.solve_times: list[float] = []
        self.iters: list[int] = []
        self.reset(0.0, np.zeros(n), np.zeros(n))

    def _ask(self, msg: dict[str, Any]) -> dict[str, Any]:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(self._json.dumps(msg) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"the crocoddyl peer ({self.python}) exited with {self.proc.wait()}")
        return dict(self._json.loads(line))

    def forward_dynamics(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """crocoddyl's ``xout`` at (x, u) in the peer (for the ABA oracle)."""
        return np.asarray(self._ask({"check": [list(map(float, x)), list(map(float, u))]})["xout"])

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        self._ask({"reset": True})
        self.k = 0
        self.applied = np.zeros(len(q))
        self.pending: list[tuple[int, np.ndarray]] = []
        self.busy_until = -1
        self.solve_cpu, self.solve_times, self.iters = [], [], []

    def __call__(self, t: float, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        k, self.k = self.k, self.k + 1
        if k % self.every == 0 and k >= self.busy_until:
            r = self._ask({"q": list(map(float, q)), "v": list(map(float, w))})
            self.solve_cpu.append(r["cpu"])
            self.solve_times.append(r["wall"])
            self.iters.append(r["iter"])
            steps = 0 if self.delay is None else math.ceil(r["cpu"] / self.dt - 1e-9)
            self.pending.append((k + steps, np.asarray(r["tau"], float)))
            self.busy_until = k + steps
        while self.pending and self.pending[0][0] <= k:
            self.applied = self.pending.pop(0)[1]
        return self.applied

    def close(self) -> None:
        if self.proc.poll() is None and self.proc.stdin is not None:
            self.proc.stdin.close()
        self.proc.wait(timeout=10)


if __name__ == "__main__":
    import sys

    if sys.argv[1:] == ["serve"]:
        serve()
    else:
        sys.exit("usage: python bench/croco.py serve  (the crocoddyl peer, driven by bench/near_limit.py peer)")
