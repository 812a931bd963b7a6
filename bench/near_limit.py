"""Near the true physical limit (issue #19, docs/near_limit.md): the three bounds of the thesis 2-DOF move and
fl-cmpc against them, with and without the controller's computing time.

Sections (all by default):

* ``bounds``: |τ| ≤ 100 N m, |v| ≤ 20 rad/s: the straight-path minimum time (TOPP-RA), the free-path minimum time
  (casadi + ipopt, :func:`mmpc.plan.min_time_reference`) against the number of intervals, the same transcription
  solved by scipy's SLSQP (the alternative measured), crocoddyl box-FDDP's bisection on the horizon when its
  dynamics agree with Pinocchio's.
* ``cmpc``: ``controllers/thesis_2dof_cmpc_fast.toml`` without computing delay, with a measured one (CPU time,
  with and without the MPC's prediction over it), with the wall time, and with fixed latencies: settling into
  1 %, / the free-path bound, max |τ|, max |v|, per-step solve time (median, worst).
* ``solvers``: the fast spec with each QP backend of :mod:`mmpc.control.qp` (ProxQP, OSQP, DAQP), the rest the
  same, in this run: settling, max |τ|, max |v|, QP steps, iterations, fallbacks, the per-step solve time (CPU:
  median, p99, worst) and the worst QP step's ratio to ProxQP's.
* ``horizon``: fl-cmpc with N = 20 … 800 steps of 1 ms (move blocking), against the braking time at the torque
  limit: QP size, solve time, settling, max |v|.
* ``arms``: the 6-DOF thesis arm and Panda under their URDF limits: straight-path and free-path bounds (solve
  time), and their shipped specs (``controllers/thesis_6dof_cmpc_fast.toml``, ``panda_cmpc_fast.toml``) against
  the free-path bound, with and without the measured computing delay.
* ``peer``: crocoddyl box-FDDP and mim-solvers CSQP as receding-horizon MPC (0.5 s, re-solved every 10 ms, warm
  start), with and without their computing delay, next to fl-cmpc, on the same plant in this run (fl-cmpc's CPU:
  its whole controller call; the peers': their solve). They run in the
  peer venv (``make bench-peer``: pin 4.0.0 + crocoddyl 3.2.1 + mim-solvers 0.3.0, bench/croco.py ``PeerMPC``);
  skipped with the reason when it is missing or its dynamics differ from ``pin.aba``.

    .venv/bin/python bench/near_limit.py [bounds cmpc solvers horizon arms peer] [--solver daqp]

``--solver`` sets the fast spec's QP backend (``controller.params.solver``) of the ``cmpc`` and ``peer``
sections (default: the spec's).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from mmpc import metrics
from mmpc.app.spec import load_spec
from mmpc.app.tasks.joint import build_controller, joint_task
from mmpc.errors import ControllerError, DivergenceError
from mmpc.plan import min_time_reference
from mmpc.plan.time_optimal import minimum_time
from mmpc.robot import load_robot
from mmpc.sim import ArmPlant, SimSettings, simulate

sys.path.insert(0, str(Path(__file__).resolve().parent))
import croco

ROOT = Path(__file__).resolve().parents[1]
Q0 = np.array([np.pi / 2, -np.pi / 2])
QG = -Q0
TAU, VMAX = 100.0, 20.0
FAST = ROOT / "controllers" / "thesis_2dof_cmpc_fast.toml"
SOLVER: list[str] = []  # --solver: the override of the fast spec's QP backend, if any


def fast_spec(solver: str | None = None):
    """The fast spec, its QP backend set to ``solver`` (else to --solver's, else the spec's own)."""
    name = solver or (SOLVER[0] if SOLVER else None)
    spec = load_spec(FAST)
    if name is None:
        return spec
    params = {**spec.controller.config.params, "solver": name}
    toml = ", ".join(f"{k} = {str(v).lower() if isinstance(v, bool) else repr(v)}" for k, v in params.items())
    return load_spec(FAST, [f"controller.params={{{toml}}}"])


def load() -> str:
    return "load average " + " ".join(f"{x:.1f}" for x in os.getloadavg()) + f" on {os.cpu_count()} cores"


def robot2():
    return load_robot(str(ROOT / "urdf/planar_2dof.urdf"), load_visuals=False)


# --- the alternative solver: SLSQP on the same transcription ------------------------------------------------
def slsqp_min_time(robot, N: int) -> tuple[float, float, str]:
    """The transcription of mmpc/plan/min_time.py (T, q_k, v_k, a_k; torque bounded at both interval ends) by
    scipy's SLSQP with exact first derivatives. Returns (T, wall time [s], message)."""
    from scipy.optimize import minimize

    model, data, n = robot.model, robot.model.createData(), robot.nv
    from mmpc.plan.time_optimal import time_optimal_path

    ref = time_optimal_path(robot, Q0, QG, TAU, v_max=VMAX, gridpoints=200)
    T0 = ref.duration
    s = ref.sample_many(np.linspace(0, T0, N + 1))
    A0 = np.diff(s.vel, axis=0) / (T0 / N)
    nq = n * (N + 1)

    def split(z):
        return (
            z[0],
            z[1 : 1 + nq].reshape(N + 1, n),
            z[1 + nq : 1 + 2 * nq].reshape(N + 1, n),
            z[1 + 2 * nq :].reshape(N, n),
        )

    def eq(z):
        T, Q, V, A = split(z)
        h = T / N
        return np.concatenate(
            [(Q[1:] - Q[:-1] - h * V[:-1] - 0.5 * h * h * A).ravel(), (V[1:] - V[:-1] - h * A).ravel()]
        )

    def eq_jac(z):
        T, _, V, A = split(z)
        h = T / N
        J = np.zeros((2 * N * n, z.size))
        for k in range(N):
            for j in range(n):
                r = k * n + j
                J[r, 0] = -(V[k, j] + h * A[k, j]) / N
                J[r, 1 + (k + 1) * n + j], J[r, 1 + k * n + j] = 1.0, -1.0
                J[r, 1 + nq + k * n + j] = -h
                J[r, 1 + 2 * nq + k * n + j] = -0.5 * h * h
                r2 = N * n + r
                J[r2, 0] = -A[k, j] / N
                J[r2, 1 + nq + (k + 1) * n + j], J[r2, 1 + nq + k * n + j] = 1.0, -1.0
                J[r2, 1 + 2 * nq + k * n + j] = -h
        return J

    def ineq(z):
        _, Q, V, A = split(z)
        t = [pin.rnea(model, data, Q[k + e], V[k + e], A[k]) for e in (0, 1) for k in range(N)]
        t = np.concatenate(t)
        return np.concatenate([TAU - t, TAU + t])

    def ineq_jac(z):
        _, Q, V, A = split(z)
        J = np.zeros((2 * N * n, z.size))
        for e in (0, 1):
            for k in range(N):
                dq, dv, da = pin.computeRNEADerivatives(model, data, Q[k + e], V[k + e], A[k])
                r = slice((e * N + k) * n, (e * N + k + 1) * n)
                J[r, 1 + (k + e) * n : 1 + (k + e + 1) * n] = dq
                J[r, 1 + nq + (k + e) * n : 1 + nq + (k + e + 1) * n] = dv
                J[r, 1 + 2 * nq + k * n : 1 + 2 * nq + (k + 1) * n] = np.triu(da) + np.triu(da, 1).T
        return np.vstack([-J, J])

    z0 = np.concatenate([[T0], s.pos.ravel(), s.vel.ravel(), A0.ravel()])
    bounds = [(1e-3, None)] + [(None, None)] * nq + [(-VMAX, VMAX)] * nq + [(None, None)] * (n * N)
    for k, val in ((0, Q0), (N, QG)):
        for j in range(n):
            bounds[1 + k * n + j] = (val[j], val[j])
            bounds[1 + nq + k * n + j] = (0.0, 0.0)
    grad = np.zeros(z0.size)
    grad[0] = 1.0
    start = time.perf_counter()
    res = minimize(
        lambda z: z[0],
        z0,
        jac=lambda z: grad,
        bounds=bounds,
        method="SLSQP",
        constraints=[{"type": "eq", "fun": eq, "jac": eq_jac}, {"type": "ineq", "fun": ineq, "jac": ineq_jac}],
        options={"maxiter": 500, "ftol": 1e-10},
    )
    return float(res.x[0]), time.perf_counter() - start, str(res.message)


def section_bounds(intervals: list[int], slsqp: list[int]) -> float:
    robot = robot2()
    print(f"## Bounds: (π/2, −π/2) → (−π/2, π/2), |τ| ≤ {TAU:g} N m, |v| ≤ {VMAX:g} rad/s ({load()})")
    straight = minimum_time(robot, Q0, QG, TAU, v_max=VMAX)
    print(f"  straight joint path (TOPP-RA, grid 1000): {straight:.4f} s")
    print("  free path, casadi + ipopt (mmpc.plan.min_time_reference):")
    print("  | intervals | T_min [s] | ipopt iterations | solves | wall [s] | plant: max dev [rad] | final [rad] |")
    print("  |---|---|---|---|---|---|---|")
    best = np.inf
    for N in intervals:
        t0 = time.perf_counter()
        ref = min_time_reference(robot, Q0, QG, TAU, intervals=N)
        wall = time.perf_counter() - t0
        sol, chk = ref.solution, ref.check
        print(
            f"  | {N} | {ref.duration:.4f} | {sol.iterations} | {sol.solves} | {wall:.1f} | {chk.tracking_error:.2e} "
            f"| {chk.final_error:.2e} |"
        )
        best = ref.duration if N == 60 or not np.isfinite(best) else best
    for N in slsqp:
        T, wall, msg = slsqp_min_time(robot, N)
        print(f"  SLSQP, same transcription, {N} intervals: T = {T:.4f} s in {wall:.1f} s ({msg})")
    why = croco.unavailable(robot)
    if why:
        print(f"  crocoddyl box-FDDP bisection: skipped: {why}")
    else:
        T, wall, solves = croco.min_time_bisection(robot, Q0, QG, TAU, np.full(2, VMAX), lo=0.3, hi=0.8)
        print(f"  crocoddyl box-FDDP, bisection on the horizon (60 nodes): {T:.4f} s, {solves} solves, {wall:.1f} s")
    print(f"  free path / straight path (60 intervals): {best / straight:.3f}")
    return best


def _settle(rec, goal) -> float:
    ts = metrics.settling_time(rec.t, rec.q, goal, 0.01)
    return max(x if x is not None else np.inf for x in ts)


def run_cmpc(task, compute_delay, delay: float):
    """The fast spec's task (its min-time reference computed once) with another computing delay and prediction."""
    ctrl = build_controller(task).controller
    ctrl.record_times, ctrl.delay = True, delay
    settings = dataclasses.replace(task.settings, compute_delay=compute_delay)
    rec = simulate(ArmPlant(task.plant_robot), ctrl, task.q0, task.v0, settings)
    return ctrl, rec


def section_cmpc(bound: float | None, wall: bool = False) -> None:
    if bound is None:
        bound = min_time_reference(robot2(), Q0, QG, TAU).duration
    print(f"\n## fl-cmpc on the free-path reference (controllers/thesis_2dof_cmpc_fast.toml; {load()})")
    print(f"free-path minimum time {bound:.4f} s; settling into 1 % of the step; solve: per step, CPU [µs]")
    print("| computing delay | MPC predicts over | settling [s] | / bound | max abs tau | max abs v | median / worst |")
    print("|---|---|---|---|---|---|---|")
    cases = [
        ("none", None, 0.0),
        ("measured (CPU)", "measured", 1e-3),
        ("measured (CPU)", "measured", 0.0),
        ("fixed 2 ms", 2e-3, 2e-3),
        ("fixed 2 ms", 2e-3, 0.0),
        ("fixed 5 ms", 5e-3, 5e-3),
        ("fixed 5 ms", 5e-3, 0.0),
    ]
    if wall:
        cases.insert(3, ("measured (wall)", "measured_wall", 1e-3))
    spec = fast_spec()
    print(f"QP solver {(spec.controller.config.params or {}).get('solver', 'the default')}")
    task = joint_task(spec)
    for label, compute_delay, delay in cases:
        pred = f"{1e3 * delay:g} ms"
        ctrl, rec = run_cmpc(task, compute_delay, delay)
        ts = _settle(rec, QG)
        cpu = 1e6 * np.asarray(ctrl.stats.solve_cpu)
        print(
            f"| {label} | {pred} | {ts:.3f} | {ts / bound:.3f} | {np.abs(rec.tau).max():.2f} "
            f"| {np.abs(rec.w).max():.2f} | {np.median(cpu):.0f} / {cpu.max():.0f} |"
        )


def section_solvers(bound: float | None, solvers: list[str]) -> None:
    """The fast spec with each QP backend (the rest the same), without and with the measured computing delay."""
    from mmpc.control.qp import SOLVERS

    if bound is None:
        bound = min_time_reference(robot2(), Q0, QG, TAU).duration
    print(f"\n## fl-cmpc's QP backend (controllers/thesis_2dof_cmpc_fast.toml; {load()})")
    print(
        f"free-path minimum time {bound:.4f} s; settling into 1 % of the step; per step, CPU [µs]: the solve "
        "(Stats.solve_cpu: the kernel step and the QPs, or _solve on the Python path) and the whole call"
    )
    print(
        "| solver | computing delay | settling [s] | max abs tau | max abs v | QP steps | iterations | fallbacks "
        "| solve: median / p99 / worst | worst QP step / ProxQP's | call: median / p99 / worst |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    worst: dict[tuple[str, str], float] = {}
    for name in solvers:
        if name not in SOLVERS:
            raise SystemExit(f"bench/near_limit.py: solver {name!r} is not one of {', '.join(SOLVERS)}")
        task = joint_task(fast_spec(name))
        for label, compute_delay, delay in (("none", None, 0.0), ("measured", "measured", 1e-3)):
            ctrl, rec = run_cmpc(task, compute_delay, delay)
            cpu = 1e6 * np.asarray(ctrl.stats.solve_cpu)
            call = 1e6 * np.asarray(ctrl.stats.step_cpu)
            qp = cpu[np.asarray(ctrl.stats.active, dtype=bool)]
            worst[name, label] = float(qp.max()) if qp.size else 0.0
            ref = worst.get(("proxsuite", label))
            ratio = f"{worst[name, label] / ref:.2f}" if ref else "–"
            st = ctrl.stats
            print(
                f"| {name} | {label} | {_settle(rec, QG):.3f} | {np.abs(rec.tau).max():.2f} "
                f"| {np.abs(rec.w).max():.2f} "
                f"| {st.torque_qp + st.full_qp} | {st.iterations} | {st.fallbacks} "
                f"| {np.median(cpu):.0f} / {np.percentile(cpu, 99):.0f} / {cpu.max():.0f} | {ratio} "
                f"| {np.median(call):.0f} / {np.percentile(call, 99):.0f} / {call.max():.0f} |"
            )


def section_horizon() -> None:
    """fl-cmpc's speed and position rows over longer horizons (move blocking keeps the QP small): QP size, solve
    time and the closed loop, against the braking time at the torque limit."""
    robot = robot2()
    spec = load_spec(FAST)
    task = joint_task(spec)
    path = np.linspace(Q0, QG, 50)
    a_brake = min(float(np.min((TAU - np.abs(robot.gravity(q))) / np.diag(robot.mass_matrix(q)))) for q in path)
    print(f"\n## fl-cmpc: state rows over the horizon ({load()})")
    print(f"braking from 20 rad/s at the torque limit: ≈ {VMAX / a_brake:.2f} s (a ≈ {a_brake:.0f} rad/s² worst case)")
    print("| N (Δ = 1 ms) | NΔ [s] | blocks | variables | rows | settling [s] | max abs v | QP steps | CPU [µs] |")
    print("|---|---|---|---|---|---|---|---|---|")
    for N in (20, 50, 100, 200, 400, 800):
        sec = dataclasses.replace(spec.controller, config=dataclasses.replace(spec.controller.config, horizon_steps=N))
        ctrl = build_controller(task, sec).controller
        ctrl.record_times, ctrl.delay = True, 0.0
        settings = dataclasses.replace(task.settings, compute_delay=None)
        rec = simulate(ArmPlant(task.plant_robot), ctrl, task.q0, task.v0, settings)
        cpu = 1e6 * np.asarray(ctrl.stats.solve_cpu)
        nz = ctrl.n * len(ctrl.blocks)
        state = int(np.isfinite(ctrl.v_max).any()) + int((np.isfinite(ctrl.q_min) | np.isfinite(ctrl.q_max)).any())
        rows = nz * (1 + state)  # torque rows per block, then speed and position at the block ends
        print(
            f"| {N} | {N * 1e-3:g} | {len(ctrl.blocks)} | {nz} | {rows} | {_settle(rec, QG):.3f} "
            f"| {np.abs(rec.w).max():.2f} | {ctrl.stats.torque_qp + ctrl.stats.full_qp} "
            f"| {np.median(cpu):.0f} / {cpu.max():.0f} |"
        )


def _row(label: str, rec, cpu_us: np.ndarray, wall_us: np.ndarray, bound: float) -> str:
    ts = _settle(rec, QG)
    return (
        f"| {label} | {ts:.3f} | {ts / bound:.3f} | {np.abs(rec.tau).max():.2f} | {np.abs(rec.w).max():.2f} "
        f"| {np.median(cpu_us):.0f} / {cpu_us.max():.0f} | {np.median(wall_us):.0f} / {wall_us.max():.0f} |"
    )


def section_peer(bound: float | None) -> None:
    """fl-cmpc (the fast spec) and crocoddyl box-FDDP MPC in the peer venv (bench/croco.py PeerMPC) on the same
    plant (RK4, 1 ms, |τ| ≤ 100 N m), without and with their measured computing delay, in this one run."""
    robot = robot2()
    print(f"\n## Trajectory-optimization MPC peer ({load()})")
    python = croco.peer_python(ROOT)
    if python is None:
        print("skipped: no peer venv (make bench-peer creates .venv-peer; or set MMPC_PEER_PYTHON)")
        return
    spec = fast_spec()
    task = joint_task(spec)
    if bound is None:
        bound = min_time_reference(robot, Q0, QG, TAU).duration
    print(f"free-path minimum time {bound:.4f} s; settling into 1 % of the step; solve per call, µs")
    print(
        f"fl-cmpc's QP solver {(spec.controller.config.params or {}).get('solver', 'the default')}; its CPU: the "
        f"whole controller call (kernel step: {build_controller(task).controller.native}); the peers': their solve"
    )
    print(
        "| controller, computing delay | settling [s] | / bound | max abs tau | max abs v | CPU median / worst "
        "| wall median / worst |"
    )
    print("|---|---|---|---|---|---|---|")
    worst_fl = 0.0
    for label, compute_delay, delay in (("fl-cmpc, none", None, 0.0), ("fl-cmpc, measured", "measured", 1e-3)):
        ctrl, rec = run_cmpc(task, compute_delay, delay)
        cpu = 1e6 * np.asarray(ctrl.stats.step_cpu)  # the whole controller call (the peer's: its solve only)
        wall = 1e6 * np.asarray(ctrl.stats.step_times)
        worst_fl = max(worst_fl, float(cpu.max()))
        print(_row(label, rec, cpu, wall, bound))
    urdf = str(ROOT / "urdf/planar_2dof.urdf")
    medians = []
    for solver, delay in (("box-fddp", None), ("box-fddp", "measured"), ("csqp", None), ("csqp", "measured")):
        peer = croco.PeerMPC(python, urdf, QG, TAU, np.full(2, VMAX), dt=1e-3, period=1e-2, delay=delay, solver=solver)
        try:
            rng = np.random.default_rng(1)
            err = 0.0
            for _ in range(10):
                x, u = rng.normal(size=4), 50.0 * rng.normal(size=2)
                want = pin.aba(robot.model, robot.model.createData(), x[:2], x[2:], u)
                err = max(err, float(np.abs(peer.forward_dynamics(x, u) - want).max()))
            if not err < 1e-9:
                print(f"skipped: the peer's forward dynamics differ from pin.aba here by {err:.3g} ({peer.versions})")
                return
            st = SimSettings(dt=1e-3, duration=2.0, integrator="rk4", tau_limit=TAU)
            try:
                rec = simulate(ArmPlant(robot), peer, Q0, np.zeros(2), st)
            except (ControllerError, DivergenceError) as exc:  # the closed loop failed: that is the result
                cpu = 1e6 * np.asarray(peer.solve_cpu)
                print(
                    f"| {solver}, {delay or 'none'}: failed | – | – | – | – | {np.median(cpu):.0f} / {cpu.max():.0f} "
                    f"| – | ({len(cpu)} solves; {exc})"
                )
                continue
        finally:
            peer.close()
        cpu, wall = 1e6 * np.asarray(peer.solve_cpu), 1e6 * np.asarray(peer.solve_times)
        medians.append((f"{solver}, {delay or 'none'}", float(np.median(cpu))))
        v = peer.versions
        name = f"mim-solvers {v['mim_solvers']} CSQP" if solver == "csqp" else "box-FDDP"
        label = f"crocoddyl {v['crocoddyl']} {name} (pin {v['pin']}), {delay or 'none'}"
        print(_row(label, rec, cpu, wall, bound) + f" ({len(cpu)} solves, |xout − aba| {err:.1e})")
    print(
        f"fl-cmpc worst call (CPU, both runs) {worst_fl:.0f} µs; each peer's median solve (CPU) / that: "
        + ", ".join(f"{k} {m / worst_fl:.1f}×" for k, m in medians)
        + " (target ≥ 20×)"
    )


TURNTABLE = (
    '<robot name="t"><link name="base"/><joint name="j" type="revolute"><parent link="base"/><child link="arm"/>'
    '<axis xyz="0 0 1"/><limit lower="-10" upper="1" effort="5" velocity="4"/></joint><link name="arm">'
    '<inertial><origin xyz="0.5 0 0"/><mass value="2"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/>'
    "</inertial></link></robot>"
)


def section_brake() -> None:
    """A turntable (I = 0.5 kg m², |τ| ≤ 5 N m: 10 rad/s² of deceleration; |v| ≤ 4 rad/s, q ≤ 1 rad) sent to 0.999 rad
    from −8 rad: braking from 4 rad/s takes 0.4 s and 0.8 rad. fl-cmpc (kp = 400, kd = 40, Δ = 1 ms) with a
    longer horizon against N = 20 with the viability rows (brake_acceleration)."""
    import tempfile

    from mmpc.control.constrained import ConstrainedMPC
    from mmpc.plan.trajectory import JointSetpoint

    path = Path(tempfile.mkdtemp()) / "turntable.urdf"
    path.write_text(TURNTABLE)
    robot = load_robot(str(path), load_visuals=False)
    print(f"\n## Position limits over the braking horizon (turntable to its limit; {load()})")
    print(
        "| N | brake_acceleration [rad/s²] | QP variables | QP rows | max q − q_max [rad] | max abs v | fallbacks "
        "| settling [s] | solve CPU median / worst [µs] |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for N, brake in ((20, None), (100, None), (400, None), (800, None), (20, 10.0), (20, 8.0), (20, 5.0)):
        ctrl = ConstrainedMPC(
            robot, JointSetpoint([0.999]), 400.0, 40.0, N, 1e-3, 5.0, brake_acceleration=brake, record_times=True
        )
        rec = simulate(ArmPlant(robot), ctrl, [-8.0], [0.0], SimSettings(dt=1e-3, duration=5.0, integrator="rk4"))
        cpu = 1e6 * np.asarray(ctrl.stats.solve_cpu)
        st = metrics.settling_time(rec.t, rec.q, np.array([0.999]), 0.01)[0]
        print(
            f"| {N} | {brake or '–'} | {ctrl._C.shape[1]} | {ctrl._C.shape[0]} | {rec.q[:, 0].max() - 1.0:+.4f} | "
            f"{np.abs(rec.w).max():.3f} | {ctrl.stats.fallbacks} | {st if st is not None else 'no'} | "
            f"{np.median(cpu):.0f} / {cpu.max():.0f} |"
        )


ARMS = {"thesis 6-DOF": "thesis_6dof_cmpc_fast.toml", "Panda": "panda_cmpc_fast.toml"}


def section_arms(names: list[str]) -> None:
    """The 6-DOF thesis arm and Panda (fingers locked) under their URDF limits: straight-path bound (TOPP-RA),
    free-path bound (60 intervals, 100 % of the limits, symbolic RNEA + exact Hessian), and the shipped spec
    (reference at 95 %, fl-cmpc, measured computing delay) against the free-path bound."""
    print(f"\n## The 6-DOF thesis arm and Panda (URDF limits; {load()})")
    print("| arm | straight path [s] | free path [s] | ipopt iterations / solves | CPU [s] | wall [s] |")
    print("|---|---|---|---|---|---|")
    rows = []
    for name in names:
        spec = load_spec(ROOT / "controllers" / ARMS[name])
        task = joint_task(spec)
        robot, q0, qg = task.robot, np.asarray(task.q0), np.asarray(spec.task.q_goal)
        tau, vm = robot.model.effortLimit.copy(), robot.model.velocityLimit.copy()
        straight = minimum_time(robot, q0, qg, tau, v_max=vm, gridpoints=1000)
        c0, w0 = time.process_time(), time.perf_counter()
        free = min_time_reference(robot, q0, qg, tau)
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        sol = free.solution
        assert sol is not None
        print(
            f"| {name} | {straight:.4f} | {free.duration:.4f} | {sol.iterations} / {sol.solves} | {cpu:.1f} "
            f"| {wall:.1f} |"
        )
        rows.append((name, task, free.duration))
    print("\nfl-cmpc, the shipped spec (reference at 95 % of the limits, 60 intervals), settling into 1 % of the step:")
    print(
        "| arm | computing delay | settling [s] | / free-path bound | max abs tau / limit | max abs v / limit "
        "| solve CPU median / p99 / worst [µs] |"
    )
    print("|---|---|---|---|---|---|---|")
    for name, task, bound in rows:
        robot = task.robot
        for cd, delay in ((None, 0.0), ("measured", 1e-3)):
            ctrl, rec = run_cmpc(task, cd, delay)
            cpu = 1e6 * np.asarray(ctrl.stats.solve_cpu)
            t_ratio = np.max(np.abs(rec.tau) / robot.model.effortLimit)
            v_ratio = np.max(np.abs(rec.w) / robot.model.velocityLimit)
            st = _settle(rec, np.asarray(task.q_goal))
            print(
                f"| {name} | {cd or 'none'} | {st:.3f} | {st / bound:.3f} | {t_ratio:.4f} | {v_ratio:.4f} | "
                f"{np.median(cpu):.0f} / {np.percentile(cpu, 99):.0f} / {cpu.max():.0f} |"
            )


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("sections", nargs="*", default=["bounds", "cmpc", "peer"])
    p.add_argument("--arms", nargs="*", default=list(ARMS), help=f"arms: of {list(ARMS)}")
    p.add_argument("--intervals", type=int, nargs="*", default=[30, 60, 120], help="bounds: transcriptions")
    p.add_argument("--wall", action="store_true", help="cmpc: also the measured wall time (slow on a loaded machine)")
    p.add_argument("--slsqp", type=int, nargs="*", default=[30, 60], help="bounds: SLSQP transcriptions")
    p.add_argument("--solver", help="cmpc, peer: the fast spec's QP solver (default: the spec's)")
    p.add_argument(
        "--solvers", nargs="*", default=["proxsuite", "osqp", "daqp"], help="solvers: the QP backends compared"
    )
    args = p.parse_args(argv)
    SOLVER[:] = [args.solver] if args.solver else []
    bound = None
    for s in args.sections:
        if s == "bounds":
            bound = section_bounds(args.intervals, args.slsqp)
        elif s == "cmpc":
            section_cmpc(bound, args.wall)
        elif s == "solvers":
            section_solvers(bound, args.solvers)
        elif s == "horizon":
            section_horizon()
        elif s == "peer":
            section_peer(bound)
        elif s == "brake":
            section_brake()
        elif s == "arms":
            section_arms(args.arms)
        else:
            p.error(f"unknown section {s!r}")


if __name__ == "__main__":
    main()
