"""The generalized-momentum observer (mmpc.control.observer): its discrete first-order response against the exact
recursion, its sign and limit against Pinocchio's RNEA on the plant's and the controller's models, the rejection
of a payload, the fl-dob / fl-mpci kinds from a spec and in the robustness study."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from mmpc.app.resources import shipped_spec, shipped_urdf
from mmpc.app.robustness import run_study
from mmpc.app.spec import load_spec
from mmpc.app.tasks.joint import build_controller, joint_task
from mmpc.control import ComputedTorque, predictive_law
from mmpc.control.laws import saturate
from mmpc.control.observer import DisturbanceObserverComputedTorque, MomentumObserver
from mmpc.errors import ParameterError
from mmpc.plan import JointSetpoint
from mmpc.robot import Robot, load_robot
from mmpc.sim import ArmPlant, SimSettings, simulate

H, RHO = 0.1961, 0.0312


def _planar() -> Robot:
    return load_robot(str(shipped_urdf("planar_2dof")), load_visuals=False)


def test_first_order_recursion_at_rest() -> None:
    robot = _planar()
    q, v, u = np.array([0.4, -1.1]), np.zeros(2), np.array([3.0, -2.0])
    gain, period = np.array([5.0, 40.0]), 1e-3
    obs = MomentumObserver(robot, gain)
    obs.reset(0.0, q, v)
    d = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q) - u  # τ_d with ṗ = 0
    for k in range(1, 201):
        obs.applied(u)
        r = obs.update(k * period, q, v)
        assert r == pytest.approx((1.0 - (1.0 - gain * period) ** k) * d, rel=1e-9, abs=1e-12)
    with pytest.raises(ParameterError):
        MomentumObserver(robot, 0.0)


class _Logged:
    """The controller, logging (t, r) at every call."""

    def __init__(self, inner: DisturbanceObserverComputedTorque) -> None:
        self.inner, self.log = inner, []  # type: list[tuple[float, np.ndarray]]

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        self.inner.reset(t0, q, w)

    def __call__(self, t: float, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        tau = self.inner(t, q, w)
        self.log.append((t, self.inner.disturbance.copy()))
        return tau


def test_payload_is_estimated_with_bandwidth_k_and_rejected() -> None:
    robot = _planar()
    plant = robot.with_payload(0.7)
    goal = np.array([-0.3, 0.8])
    gain = 4.0
    ctrl = _Logged(
        DisturbanceObserverComputedTorque(robot, predictive_law(H, RHO, "velocity", 2), JointSetpoint(goal, nv=2), gain)
    )
    rec = simulate(ArmPlant(plant), ctrl, goal, np.zeros(2), SimSettings(dt=1e-3, duration=10.0))
    # the oracle, in this module's sign convention: τ_d = RNEA_controller − RNEA_plant at rest
    dc, dp = robot.model.createData(), plant.model.createData()
    zero = np.zeros(2)
    d = pin.rnea(robot.model, dc, goal, zero, zero) - pin.rnea(plant.model, dp, goal, zero, zero)
    assert np.abs(d).max() > 1.0
    r = np.array([x[1] for x in ctrl.log])
    assert r[-1] == pytest.approx(d, rel=1e-4)
    assert np.abs(rec.q[-1] - goal).max() < 1e-5
    # the thesis law alone keeps the error M⁻¹ (g_plant − g_model) / kp (fixed point), over 1e-2 rad here
    pd = simulate(
        ArmPlant(plant),
        ComputedTorque(robot, predictive_law(H, RHO, "velocity", 2), JointSetpoint(goal, nv=2)),
        goal,
        zero,
        SimSettings(dt=1e-3, duration=6.0),
    )
    kp = float(predictive_law(H, RHO, "velocity", 2).kp[0])
    e = np.zeros(2)
    for _ in range(50):
        qe = goal - e
        e = np.linalg.solve(robot.mass_matrix(qe), plant.gravity(qe) - robot.gravity(qe)) / kp
    assert np.abs(e).max() > 0.01
    assert goal - pd.q[-1] == pytest.approx(e, rel=1e-3, abs=1e-6)


def test_observer_is_a_first_order_filter_of_the_model_error_on_a_moving_arm() -> None:
    """On a moving arm with scaled inertias and a payload, r is τ_d(t) = RNEA_model − RNEA_plant (at the recorded
    q, v and the plant's acceleration) through ṙ = K (τ_d − r)."""
    robot = _planar()
    plant = robot.with_scaled_inertias(np.array([1.2, 0.85])).with_payload(0.3)
    gain, dt = 10.0, 1e-3
    law = predictive_law(H, RHO, "velocity", 2)
    ctrl = _Logged(DisturbanceObserverComputedTorque(robot, law, JointSetpoint(np.array([0.5, 0.5]), nv=2), gain))
    rec = simulate(ArmPlant(plant), ctrl, np.zeros(2), np.zeros(2), SimSettings(dt=dt, duration=1.5))
    dc, dp = robot.model.createData(), plant.model.createData()
    a = np.gradient(rec.w, dt, axis=0)
    d = np.array(
        [
            pin.rnea(robot.model, dc, q, v, x) - pin.rnea(plant.model, dp, q, v, x)
            for q, v, x in zip(rec.q, rec.w, a, strict=True)
        ]
    )
    r_oracle = np.zeros(2)
    for k in range(1, 1200):
        r_oracle = r_oracle + gain * dt * (0.5 * (d[k - 1] + d[k]) - r_oracle)
        if k % 100 == 0:
            assert ctrl.log[k][0] == pytest.approx(rec.t[k])
            assert ctrl.log[k][1] == pytest.approx(r_oracle, rel=0.03, abs=0.02 * np.abs(d).max())
    assert np.abs(d[:1200]).max() > 1.0


def test_kinds_from_the_spec_and_the_study() -> None:
    spec = load_spec(shipped_spec("thesis_2dof_robust"))
    assert spec.controller.kind == "fl-dob"
    built = build_controller(joint_task(spec))
    assert isinstance(built.controller, DisturbanceObserverComputedTorque)
    assert built.controller.observer.gain.tolist() == [5.0, 5.0]
    assert built.report.kp == pytest.approx([12.25, 12.25], rel=1e-3)
    short = load_spec(shipped_spec("thesis_2dof_robust"), ["task.duration=3.0"])
    study = run_study(short, 3, seed=0, jobs=1)
    labels = [c.label for c in study.controllers]
    assert labels[:2] == ["fl-dob (spec)", "fl-mpc"] and "fl-mpci" in labels
    rows = {c.label: c for c in study.controllers}
    # the same thesis loop: identical nominal runs but for the observer's noise-free r ≈ 0
    assert rows["fl-dob (spec)"].kp == rows["fl-mpc"].kp
    assert rows["fl-dob (spec)"].final_error_worst < 0.03 < 0.1 < rows["fl-mpc"].final_error_median


def test_momentum_is_m_v_against_rnea_and_saturate_is_clip() -> None:
    # p = M(q) v from crba's upper triangle mirrored (the step's fast form) against RNEA: rnea(q, 0, v) = M v + g
    robot = load_robot(str(shipped_urdf("arm_6dof")), load_visuals=False)
    obs = MomentumObserver(robot, 50.0)
    rng = np.random.default_rng(3)
    data = robot.model.createData()
    for _ in range(5):
        q, v = rng.uniform(-2.0, 2.0, 6), rng.uniform(-1.0, 1.0, 6)
        oracle = pin.rnea(robot.model, data, q, np.zeros(6), v) - pin.computeGeneralizedGravity(robot.model, data, q)
        assert np.allclose(obs.momentum(q, v), oracle, rtol=1e-12, atol=1e-12)
        m = pin.crba(robot.model, data, q)  # the previous form (two np.triu per step): the same numbers to the bit
        assert np.array_equal(obs.momentum(q, v), (np.triu(m) + np.triu(m, 1).T) @ v)
    lim = np.array([1.0, 2.0, 3.0])
    for tau in (np.array([-5.0, 1.5, 3.0]), np.array([0.5, -2.5, np.nan])):
        assert np.array_equal(saturate(tau, lim), np.clip(tau, -lim, lim), equal_nan=True)


def _six_dof_sample(gain: float) -> tuple[bool, bool, float]:
    """Sample 15 of seed 0 (payload 0.88 kg: the plant's inertia up to 4.1 x the model's along one direction) with
    controllers/thesis_6dof_robust.toml at observer gain ``gain``: (settled in the band at the end, within the
    100 N m, the largest |error| / band over the joints at the end)."""
    import dataclasses

    from mmpc import metrics
    from mmpc.app.robustness_samples import StudyConfig, draw_perturbation, plant_of, sample_task

    spec = load_spec(shipped_spec("thesis_6dof_robust"), [f"controller.observer_gain={gain}"])
    t = sample_task(spec, StudyConfig())
    jt = t.task
    p = draw_perturbation(0, 15, jt.robot.model.njoints - 1, t.config)
    settings = dataclasses.replace(
        jt.settings, noise_std=t.config.noise_std, noise_seed=p.noise_seed, delay_steps=t.config.delay_steps
    )
    rec = simulate(ArmPlant(plant_of(jt.robot, p)), build_controller(jt).controller, jt.q0, jt.v0, settings)
    band = metrics.relative_tolerance(jt.q_goal - jt.q0, jt.band)
    ratio = float((np.abs(jt.q_goal - rec.q[-1]) / band).max())
    return ratio <= 1.0, bool(np.abs(rec.tau).max() <= 100.0 + 1e-9), ratio


def test_six_dof_robust_spec_needs_the_observer_pole_above_the_loop() -> None:
    # docs/robustness.md: at K = 5 /s the loop mu s^3 + (K + kd) s^2 + (kd K + kp) s + kp K with mu ~ 4 still rings
    # at t = 3 s (out of the band); at the spec's K = 50 /s it settles, the torque saturated at the URDF's 100 N m
    settled, within, ratio = _six_dof_sample(50.0)
    assert settled and within, ratio
    settled_low, within_low, ratio_low = _six_dof_sample(5.0)
    assert within_low and not settled_low and ratio_low > 3.0
    # the closed form's prediction for this sample's mu and the joint-3 gains (kp = 25, kd = 10)
    mu, kp, kd = 4.1, 25.0, 10.0
    slow = [-np.roots([mu, k + kd, kd * k + kp, kp * k]).real.max() for k in (5.0, 50.0)]
    assert slow[0] < 1.0 < 3.0 < slow[1]
