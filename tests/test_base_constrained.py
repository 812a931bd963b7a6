"""The constrained MPC on the differential-drive base (fl-cmpc on a base task): limits, tracking, map, errors.

Oracles: the affine map a_cmd → τ against IOLinearization.wheel_torques and against M̄[:, wheels] Γ⁻¹ from the
reduced dynamics; the unconstrained law against the PD of its reported gains (a constant-velocity reference);
the saturated thesis law on the same task (controllers/ddmr_cmpc.toml, first seconds).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from mmpc import load_robot
from mmpc.app.experiment import run_spec
from mmpc.app.registry import CONTROLLERS, load_builtin_kinds
from mmpc.app.spec import load_spec
from mmpc.app.tasks.base import BaseTask, build_base_controller
from mmpc.base import DiffDriveModel
from mmpc.control.base_constrained import BaseConstrainedMPC, wheel_torque_map
from mmpc.control.io_linearization import IOLinearization
from mmpc.errors import ParameterError, SingularityError, SpecError
from mmpc.plan.trajectory import JointSetpoint, StraightLine

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "controllers" / "ddmr_cmpc.toml"
LIMIT = 5.0  # [N m], sim.tau_limit of the spec
BUILT: list[BaseConstrainedMPC] = []


@pytest.fixture(scope="module")
def ddmr() -> DiffDriveModel:
    return DiffDriveModel(load_robot(ROOT / "urdf" / "ddmr.urdf", root_joint="planar"))


@pytest.fixture(scope="module")
def runs():
    """ddmr_cmpc.toml for 3 s with fl-cmpc and with the saturated thesis law (fl-mpc + sim.tau_limit), through the
    real dispatcher (build_base_controller); a spy wrapping fl-cmpc's registered base builder keeps the controller."""
    load_builtin_kinds()
    registered = CONTROLLERS.get("fl-cmpc")
    assert registered is not None and registered.base is not None
    builder = registered.base

    def spy(task, config):
        built = builder(task, config)
        BUILT.append(built.controller)
        return built

    # the registration the spec's [controller] resolves to when it is loaded (inside the block)
    CONTROLLERS.register(dataclasses.replace(registered, base=spy), replace=True)
    try:
        out = {
            kind: run_spec(load_spec(SPEC, ["task.duration=3.0", f"controller.kind='{kind}'"]))
            for kind in ("fl-cmpc", "fl-mpc")
        }
    finally:
        CONTROLLERS.register(registered, replace=True)
    assert len(BUILT) == 1  # fl-cmpc went through the builder, fl-mpc did not
    return out


def test_unclipped_wheel_torques_are_within_the_limit_at_every_step(runs):
    ctrl = BUILT[-1]
    st = ctrl.stats
    assert st.steps >= 3001 and st.torque_qp > 100  # every step (and the reset); the limit binds > 0.1 s
    assert st.tau_excess <= 0.0  # max over the steps of |τ_unclipped| − τ_max: the safety clip never acts
    tau = runs["fl-cmpc"].extras["wheel_tau"]
    assert np.abs(tau).max() <= LIMIT
    assert np.abs(tau).max() > LIMIT - 1e-3  # and it is used
    assert runs["fl-cmpc"].summary["controller"]["kind"] == "fl-cmpc"
    assert runs["fl-cmpc"].summary["controller"]["kp"] == pytest.approx([72.41, 72.41], abs=0.01)


def test_tracks_better_than_the_saturated_thesis_law(runs):
    cm, sat = runs["fl-cmpc"].summary["metrics"], runs["fl-mpc"].summary["metrics"]
    assert sat["max_abs_tau"] == pytest.approx(LIMIT) and max(sat["time_at_tau_limit"]) > 0.5
    assert cm["max_tracking_distance"] < 0.35 < 1.0 < sat["max_tracking_distance"]  # 1.27 m in 3 s, 15.8 m in 62 s
    assert max(cm["tracking_rms"]) < 0.2 * min(sat["tracking_rms"])
    err = np.linalg.norm(runs["fl-cmpc"].extras["tracking_error"], axis=1)
    t = runs["fl-cmpc"].extras["t"]
    assert err[t > 1.5].max() < 0.01  # within 1 cm from 1.5 s on (docs/beyond.md: 1.297 s)


@pytest.mark.parametrize("robot", ["ddmr.urdf", "mmr_6dof.urdf"])
def test_affine_map_matches_the_linearization(robot):
    base = DiffDriveModel(load_robot(ROOT / "urdf" / robot, root_joint="planar"))
    io = IOLinearization(base, 0.1, 0.03)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = base.robot.random_configuration(rng)
        q[:3] = rng.uniform(-2.0, 2.0, 3)
        eta = rng.uniform(-3.0, 3.0, base.n_eta)
        acc = rng.uniform(-1.0, 1.0, base.n_eta - 2) if base.n_eta > 2 else None
        A, b = wheel_torque_map(io, q, eta, acc)
        for a in rng.uniform(-5.0, 5.0, (4, 2)):
            np.testing.assert_allclose(A @ a + b, io.wheel_torques(q, eta, a, acc), rtol=1e-10, atol=1e-10)
        M_bar = base.reduced_dynamics(q, eta).M_bar  # A = M̄[:, wheels] Γ⁻¹ (eq. 3.36-3.37), independent of η
        np.testing.assert_allclose(A, M_bar[:, :2] @ np.linalg.inv(io.decoupling_matrix(q)), rtol=1e-9, atol=1e-9)


def test_unconstrained_law_is_the_pd_of_its_gains(ddmr):
    """With no limit binding and a constant-velocity reference, a₀ = kp e + kd ė with the reported gains."""
    io = IOLinearization(ddmr, 0.1)
    ref = StraightLine([0.0, 0.0], [30.0, 10.0], 20.0)
    ctrl = BaseConstrainedMPC(io, ref, 81.0, 12.7, 20, 0.02, 1e6)
    kp, kd = ctrl.gains
    rng = np.random.default_rng(0)
    for t in (0.5, 3.0):
        q = ddmr.robot.neutral()
        q[:3] = rng.uniform(-0.5, 0.5, 3)
        eta = rng.uniform(-2.0, 2.0, 2)
        ctrl.reset(t, q, eta)
        s = ref.sample(t)
        e, ed = s.pos - io.output(q), s.vel - io.output_velocity(q, eta)
        np.testing.assert_allclose(ctrl.a_cmd, kp * e + kd * ed, rtol=1e-8, atol=1e-9)
        np.testing.assert_allclose(ctrl.tau_unclipped, io.wheel_torques(q, eta, ctrl.a_cmd), rtol=1e-12)
        assert ctrl.stats.unconstrained == 1


def test_one_step_far_off_binds_exactly_at_the_limit(ddmr):
    io = IOLinearization(ddmr, 0.1)
    ctrl = BaseConstrainedMPC(io, JointSetpoint([3.0, -2.0]), 81.0, 12.7, 20, 0.02, [4.0, 6.0])
    q, eta = ddmr.robot.neutral(), np.array([1.0, -2.0])
    ctrl.reset(0.0, q, eta)
    tau = ctrl(0.0, q, eta)
    assert ctrl.stats.torque_qp == 2 and ctrl.last is not None and ctrl.last.ok
    assert np.all(np.abs(tau) <= [4.0, 6.0]) and np.allclose(tau, ctrl.tau_unclipped)
    assert np.any(np.abs(tau) > np.array([4.0, 6.0]) - 1e-3)
    np.testing.assert_allclose(ctrl.y, io.output(q))
    np.testing.assert_allclose(ctrl.y_ref, [3.0, -2.0])


def test_wheel_speed_limit(ddmr):
    """params.wheel_speed_max: |η| stays within it (Γ held over the horizon, so up to its change)."""
    res = run_spec(load_spec(SPEC, ["task.duration=1.5", "controller.params={step_period=0.02, wheel_speed_max=9}"]))
    assert res.summary["controller"]["kind"] == "fl-cmpc"
    assert np.abs(res.recording.w[:, :2]).max() <= 9.0 * 1.01
    assert np.abs(res.extras["wheel_tau"]).max() <= LIMIT


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"horizon_steps": 0}, "horizon_steps"),
        ({"step_period": 0.0}, "step_period"),
        ({"step_period": float("nan")}, "step_period"),
        ({"tau_max": 0.0}, "tau_max"),
        ({"tau_max": [1.0, float("inf")]}, "tau_max"),
        ({"tau_max": [1.0, 2.0, 3.0]}, "tau_max"),
        ({"wheel_speed_max": -1.0}, "wheel_speed_max"),
        ({"blocks": [1, 2]}, "blocks"),
        ({"solver": "cvxopt"}, "solver"),
        ({"kp": -1.0}, "kp"),
    ],
)
def test_bad_parameters_raise_one_line_errors(ddmr, kwargs, match):
    args = dict(kp=81.0, kd=12.7, horizon_steps=20, step_period=0.02, tau_max=5.0)
    with pytest.raises(ParameterError, match=match) as info:
        BaseConstrainedMPC(IOLinearization(ddmr, 0.1), JointSetpoint([1.0, 1.0]), **{**args, **kwargs})
    assert "\n" not in str(info.value)


def test_bad_reference_dimension(ddmr):
    with pytest.raises(ParameterError, match="dimension 3"):
        BaseConstrainedMPC(IOLinearization(ddmr, 0.1), JointSetpoint([1.0, 1.0, 0.0]), 81.0, 12.7, 20, 0.02, 5.0)


@pytest.mark.parametrize(
    ("overrides", "error", "match"),
    [
        (["controller.params={horizon=3}"], SpecError, "unknown fl-cmpc base parameter"),
        (["controller.params={step_period='fast'}"], SpecError, "params.step_period"),
        (["controller.params={step_period=-0.1}"], SpecError, "step_period"),
        (["controller.params={blocks=[1, 2]}"], SpecError, "blocks"),
        (["controller.params={wheel_speed_max=0}"], SpecError, "wheel_speed_max"),
        (["controller.horizon_steps=0"], SpecError, "horizon_steps"),
        (["controller.offset=[0.0, 0.1]"], SingularityError, "wheel axis"),
    ],
)
def test_bad_spec_raises_typed_one_line_errors(ddmr, overrides, error, match):
    with pytest.raises(error, match=match) as info:
        spec = load_spec(SPEC, overrides)
        build_base_controller(BaseTask.for_controller(spec, ddmr, StraightLine([1.0, 1.0], [40.0, 60.0], 60.0)))
    assert "\n" not in str(info.value)
