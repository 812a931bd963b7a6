"""The constrained MPC (fl-cmpc), its QP layer and the time-optimal bound: limits, settling, warm start, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from mmpc import metrics
from mmpc.app.experiment import run_spec
from mmpc.app.spec import Spec, load_spec, validate
from mmpc.app.tasks.joint import build_controller, joint_task
from mmpc.control.constrained import ConstrainedMPC, default_blocks, mpc_weights
from mmpc.control.gains import gains_from_horizon, lq_gains
from mmpc.control.qp import make_solver
from mmpc.errors import MmpcError, ParameterError, PlanningError, SpecError
from mmpc.plan.time_optimal import minimum_time, time_optimal_path
from mmpc.plan.trajectory import JointSetpoint
from mmpc.robot import load_robot
from mmpc.sim import ArmPlant, simulate

ROOT = Path(__file__).resolve().parents[1]
CMPC = ROOT / "controllers" / "thesis_2dof_cmpc.toml"
MPC_97 = ROOT / "controllers" / "thesis_2dof_mpc_97nm.toml"
Q0 = np.array([np.pi / 2, -np.pi / 2])


@pytest.fixture(scope="module")
def planar():
    return load_robot(str(ROOT / "urdf/planar_2dof.urdf"), load_visuals=False)


def run(spec: Spec, **attrs):
    """Closed loop of a joint spec, keeping the controller (run_spec does not return it)."""
    task = joint_task(spec)
    ctrl = build_controller(task).controller
    for key, value in attrs.items():
        setattr(ctrl, key, value)
    rec = simulate(ArmPlant(task.robot), ctrl, task.q0, np.zeros(task.n), task.settings)
    return ctrl, rec, task.q_goal


def settling(rec, goal, band: float = 0.01) -> float:
    ts = metrics.settling_time(rec.t, rec.q, goal, band)
    return max(np.inf if x is None else x for x in ts)


@pytest.fixture(scope="module")
def thesis_task():
    return run(load_spec(CMPC, ["task.duration=1.2"]))


def test_thesis_task_honours_the_limits_unclipped(thesis_task):
    ctrl, rec, _ = thesis_task
    assert ctrl.stats.tau_excess <= 0.0  # the torque before the safety clip
    assert np.abs(rec.tau).max() <= 100.0
    assert ctrl.stats.fallbacks == 0


def test_thesis_task_settles_within_1_15_of_the_time_optimal_bound(thesis_task, planar):
    _, rec, goal = thesis_task
    bound = minimum_time(planar, Q0, -Q0, 100.0, gridpoints=500)
    assert 0.62 < bound < 0.65  # TOPP-RA along the straight joint path (bench/cmpc.py: 0.6356 s)
    t_settle = settling(rec, goal)
    assert t_settle <= 1.15 * bound
    assert np.abs(rec.q[-1] - goal).max() < 5e-3  # the residual tracking error decays at the thesis gains


def test_beats_the_thesis_mpc_at_equal_max_torque():
    mpc = run_spec(load_spec(MPC_97, ["metrics.band=0.01", "task.duration=3.0"])).summary["metrics"]
    tau_star = mpc["max_abs_tau"]  # ≈ 96.6 N m (thesis: "≈ 97 Nm")
    ctrl, rec, goal = run(load_spec(CMPC, ["task.duration=1.2", f"sim.tau_limit={tau_star!r}"]))
    assert np.abs(rec.tau).max() <= tau_star and ctrl.stats.tau_excess <= 0.0
    assert settling(rec, goal) < 0.5 * max(mpc["settling_time"])


def test_run_spec_reports_the_unconstrained_gains():
    summary = run_spec(load_spec(CMPC, ["task.duration=0.05"])).summary
    kp, kd = gains_from_horizon(0.1961, 0.0312, "velocity")
    assert summary["controller"]["kind"] == "fl-cmpc"
    assert summary["controller"]["kp"] == pytest.approx([kp, kp], rel=5e-3)  # discrete LQ: O(Δ) from eq. 2.38
    assert summary["controller"]["kd"] == pytest.approx([kd, kd], rel=5e-3)


def test_weights_invert_the_lq_gains():
    kp, kd = np.array([12.25, 16.0]), np.array([6.3, 6.0])
    w = mpc_weights(kp, kd, 1e-5)  # Δ → 0: the discrete LQ tends to the continuous one
    assert w.kp == pytest.approx(kp, rel=1e-3) and w.kd == pytest.approx(kd, rel=1e-3)
    g = lq_gains(float(w.w_e[0]), float(w.w_v[0]), 1.0)
    assert (g.kp, g.kd) == pytest.approx((12.25, 6.3))
    low = mpc_weights(np.array([16.0]), np.array([5.0]), 1e-4)  # ζ = 0.625 < 1/√2: not LQ-optimal
    assert low.w_v[0] == 0.0 and low.kd[0] == pytest.approx(np.sqrt(2 * 16.0), rel=1e-3)


def test_unconstrained_step_is_the_linear_law(planar):
    ref = JointSetpoint(-Q0)
    ctrl = ConstrainedMPC(planar, ref, 12.25, 6.3, 20, 1e-3, 1e4)
    kp, kd = ctrl.gains
    rng = np.random.default_rng(0)
    for _ in range(3):
        q, v = Q0 + rng.normal(0, 0.1, 2), rng.normal(0, 0.5, 2)
        tau = ctrl(0.5, q, v)
        assert ctrl.last.status == "unconstrained"
        a = kp * (-Q0 - q) - kd * v
        assert ctrl.a_cmd == pytest.approx(a, rel=1e-9, abs=1e-9)
        assert tau == pytest.approx(pin.rnea(planar.model, planar.data, q, v, a))


def test_speed_limit_is_held(planar):
    ctrl = ConstrainedMPC(planar, JointSetpoint(-Q0), 12.25, 6.3, 20, 1e-3, 100.0, v_max=2.0)
    from mmpc.sim import SimSettings

    rec = simulate(ArmPlant(planar), ctrl, Q0, np.zeros(2), SimSettings(dt=1e-3, duration=1.0))
    assert np.abs(rec.w).max() <= 2.0 + 1e-3
    assert ctrl.stats.full_qp > 0 and ctrl.stats.tau_excess <= 0.0


def test_warm_start_saves_iterations():
    spec = load_spec(CMPC, ["task.duration=0.5", "sim.tau_limit=40.0", "controller.params={reference='given'}"])
    warm, _, _ = run(spec)
    cold, _, _ = run(spec, warm_start=False)
    assert warm.stats.torque_qp == cold.stats.torque_qp > 100
    assert warm.stats.iterations < 0.8 * cold.stats.iterations


@pytest.mark.parametrize("name", ["proxsuite", "osqp", "daqp"])
def test_qp_backend_warm_restart_and_solution(name):
    pytest.importorskip(name)
    rng = np.random.default_rng(1)
    A = rng.normal(size=(8, 8))
    H = A @ A.T + np.eye(8)
    C = rng.normal(size=(6, 8))
    g = rng.normal(size=8) * 5
    lo, hi = -np.ones(6), np.ones(6)
    qp = make_solver(name, H, np.ones((6, 8), bool), shortcut=False)
    first = qp.solve(g, C, lo, hi)
    again = qp.solve(g, C, lo, hi, first.x, first.z)
    assert first.ok and again.ok and again.iterations <= max(1, first.iterations // 2)
    assert again.x == pytest.approx(first.x, abs=1e-4)
    cx = C @ first.x
    assert np.all(cx <= hi + 1e-5) and np.all(cx >= lo - 1e-5)
    assert make_solver(name, H, np.ones((6, 8), bool)).solve(g, C, 100 * lo, 100 * hi).status == "unconstrained"


def _arm6(tmp_path: Path, **controller) -> Spec:
    data = {
        "robot": {"urdf": str(ROOT / "urdf/arm_6dof.urdf")},
        "task": {
            "q0": [0.0, -np.pi / 3, np.pi / 7, 3 * np.pi / 4, np.pi / 8, np.pi / 5],
            "q_goal": [0.5321, 0.0, 1.5669, np.pi, np.pi / 4, np.pi / 6],
            "duration": 0.3,
        },
        "controller": {"kind": "fl-cmpc", "omega0": 5.0, "zeta": 0.8, **controller},
        "sim": {"dt": 1e-3},
    }
    return validate(tmp_path / "arm6.toml", data)


def test_arm_6dof_short_run(tmp_path):
    ctrl, rec, goal = run(_arm6(tmp_path, horizon_steps=20))
    assert ctrl.blocks == default_blocks(20) and len(ctrl.blocks) == 6
    assert ctrl.stats.tau_excess <= 0.0
    err = np.abs(rec.q - goal).max(axis=1)
    assert err[-1] < err[0]
    assert np.abs(rec.y_ref[-1] - rec.q[-1]).max() < 0.05  # tracks the time-optimal reference


def test_ur5_short_run():
    spec = load_spec(
        ROOT / "controllers/ur5_mpc.toml",
        ["controller.kind='fl-cmpc'", "controller.horizon_steps=10", "task.duration=0.3"],
    )
    ctrl, rec, goal = run(spec)
    assert ctrl.stats.tau_excess <= 0.0
    assert np.all(np.abs(rec.tau) <= np.array([150.0, 150.0, 150.0, 28.0, 28.0, 28.0]))
    assert np.abs(rec.q[-1] - goal).max() < np.abs(rec.q[0] - goal).max()


@pytest.mark.parametrize(
    "overrides, match",
    [
        (["controller.horizon_steps=0"], "horizon_steps"),
        (["controller.horizon_steps=-3"], "horizon_steps"),
        (["sim.tau_limit=10.0"], "infeasible limits"),
        (["controller.params={torque_margin=1.5}"], "margin"),
        (["controller.params={blocks=[1, 2]}"], "blocks"),
        (["controller.params={horizon=3}"], "unknown fl-cmpc parameter"),
        (["controller.params={solver='cvxopt'}"], "solver"),
        (["controller.params={step_period='fast'}"], "wrong type"),
        (["controller.params={reference='ruckig'}"], "time_optimal"),
    ],
)
def test_bad_parameters_are_one_line_spec_errors(overrides, match):
    with pytest.raises(SpecError, match=match) as info:
        run_spec(load_spec(CMPC, ["task.duration=0.01", *overrides]))
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"horizon_steps": 0}, "horizon_steps"),
        ({"horizon_steps": 2.5}, "horizon_steps"),
        ({"step_period": 0.0}, "step_period"),
        ({"tau_max": [10.0, -1.0]}, "torque limits"),
        ({"tau_min": 150.0}, "torque limits"),
        ({"kp": -1.0}, "must be > 0"),
        ({"blocks": (5, 5)}, "blocks"),
        ({"solver": "nope"}, "solver"),
    ],
)
def test_bad_constructor_arguments_are_parameter_errors(planar, kwargs, match):
    args = {"kp": 12.25, "kd": 6.3, "horizon_steps": 20, "step_period": 1e-3, "tau_max": 100.0} | kwargs
    with pytest.raises(ParameterError, match=match) as info:
        ConstrainedMPC(planar, JointSetpoint(-Q0), **args)
    assert "\n" not in str(info.value) and isinstance(info.value, MmpcError)


def test_time_optimal_path_is_consistent_and_within_its_margin(planar):
    ref = time_optimal_path(planar, Q0, -Q0, 100.0, margin=0.9, gridpoints=200)
    assert ref.duration > minimum_time(planar, Q0, -Q0, 100.0, gridpoints=200)
    ts = np.linspace(0.0, ref.duration, 3001)
    s = ref.sample_many(ts)
    tau = np.array([pin.rnea(planar.model, planar.data, p, v, a) for p, v, a in zip(*s, strict=True)])
    assert np.abs(tau).max() <= 0.9 * 100.0 * 1.01
    assert np.gradient(s.pos[:, 0], ts) == pytest.approx(s.vel[:, 0], abs=0.02)
    assert s.pos[0] == pytest.approx(Q0) and s.pos[-1] == pytest.approx(-Q0, abs=1e-9)
    assert s.vel[0] == pytest.approx([0, 0]) and ref.sample(ref.duration + 1).vel == pytest.approx([0, 0])
    assert np.allclose(s.pos[:, 0] + s.pos[:, 1], 0.0)  # on the straight line
    assert time_optimal_path(planar, Q0, Q0, 100.0).duration == 0.0


def test_time_optimal_infeasible_limits_raise_planning_error(planar):
    with pytest.raises(PlanningError, match="TOPP-RA found no feasible motion") as info:
        minimum_time(planar, Q0, -Q0, 10.0, gridpoints=100)  # gravity alone needs 19.6 N m
    assert "\n" not in str(info.value)
    with pytest.raises(ParameterError, match="margin"):
        time_optimal_path(planar, Q0, -Q0, 100.0, margin=0.0)
