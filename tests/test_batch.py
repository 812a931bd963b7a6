"""Batched closed loop: agrees with the single-trajectory simulator, is batch-independent, flags divergence."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mmpc import load_robot, metrics
from mmpc.control.computed_torque import ComputedTorque
from mmpc.control.laws import PDLaw
from mmpc.errors import ParameterError
from mmpc.plan import JointSetpoint
from mmpc.plan.trajectory import StraightLine
from mmpc.sim import ArmPlant, SimSettings, simulate
from mmpc.sim.batch import BatchMetrics, simulate_batch

URDF = Path(__file__).resolve().parents[1] / "urdf"
Q0 = np.array([np.pi / 4, np.pi / 3, 0.0])
QG = np.array([-np.pi / 2, np.pi / 4, np.pi / 6])


@pytest.fixture(scope="module")
def arm3():
    return load_robot(URDF / "arm_3dof.urdf", load_visuals=False)


def random_gains(rng, batch, n=3):
    kp = rng.uniform(4.0, 40.0, (batch, n))
    zeta = rng.uniform(0.5, 1.2, (batch, n))
    return kp, 2.0 * zeta * np.sqrt(kp)


def single(robot, kp, kd, settings, target=QG, plant=None):
    ref = JointSetpoint(target) if isinstance(target, np.ndarray) else target
    ctrl = ComputedTorque(robot, PDLaw.create(kp, kd, robot.nv), ref)
    return simulate(ArmPlant(plant or robot), ctrl, Q0, np.zeros(robot.nv), settings)


def assert_matches_recording(res: BatchMetrics, b: int, rec, goal=QG, atol=1e-9):
    """Final state, torque extrema, settling, Σe², energy of candidate b equal the recording's metrics."""
    m = metrics.step_metrics(rec.t, rec.q, goal, rec.tau)
    np.testing.assert_allclose(res.q[b], rec.q[-1], rtol=0, atol=atol)
    np.testing.assert_allclose(res.v[b], rec.w[-1], rtol=0, atol=atol)
    np.testing.assert_allclose(res.tau_max[b], m["tau_max"], rtol=1e-12, atol=atol)
    np.testing.assert_allclose(res.tau_min[b], m["tau_min"], rtol=1e-12, atol=atol)
    assert res.max_abs_tau[b] == pytest.approx(m["max_abs_tau"], rel=1e-12)
    settling = np.array([np.nan if s is None else s for s in m["settling_time"]])
    np.testing.assert_allclose(res.settling_time[b], settling, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.overshoot[b], m["overshoot_abs"], rtol=1e-9, atol=1e-12)
    assert res.energy[b] == pytest.approx(m["energy"], rel=1e-10)
    np.testing.assert_allclose(res.sum_e2[b], np.sum((rec.y_ref - rec.q) ** 2, axis=0), rtol=1e-10)
    np.testing.assert_allclose(res.sum_edot2[b], np.sum((rec.v_ref - rec.w) ** 2, axis=0), rtol=1e-10)


@pytest.mark.parametrize("integrator", ["rk4", "semi_implicit_euler"])
def test_batch_of_one_equals_the_single_path(arm3, integrator):
    settings = SimSettings(dt=1e-3, duration=1.5, integrator=integrator)
    kp, kd = np.array([[7.78, 7.78, 7.78]]), np.array([[3.94, 3.94, 3.94]])
    res = simulate_batch(arm3, kp, kd, Q0, QG, settings)
    assert res.size == 1 and not res.diverged[0]
    assert_matches_recording(res, 0, single(arm3, kp[0], kd[0], settings))
    assert res.fitness[0] == pytest.approx(res.sum_e2[0].sum() + res.sum_edot2[0].sum())


@pytest.mark.parametrize("integrator", ["rk4", "semi_implicit_euler"])
def test_batch_of_37_equals_the_single_path(arm3, integrator):
    rng = np.random.default_rng(37)
    kp, kd = random_gains(rng, 37)
    settings = SimSettings(dt=2e-3, duration=0.6, integrator=integrator, control_period=4e-3)
    res = simulate_batch(arm3, kp, kd, Q0, QG, settings)
    assert res.size == 37 and not res.diverged.any()
    for b in (0, 11, 23, 36):
        assert_matches_recording(res, b, single(arm3, kp[b], kd[b], settings))


def test_exact_identity_shortcut_is_round_off(arm3):
    rng = np.random.default_rng(1)
    kp, kd = random_gains(rng, 5)
    for integrator in ("rk4", "semi_implicit_euler"):
        settings = SimSettings(dt=1e-3, duration=1.0, integrator=integrator)
        fast = simulate_batch(arm3, kp, kd, Q0, QG, settings)
        full = simulate_batch(arm3, kp, kd, Q0, QG, settings, exact_identity=False)
        np.testing.assert_allclose(fast.q, full.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(fast.tau_max, full.tau_max, rtol=1e-12, atol=1e-12)


def test_saturation_matches_the_single_path(arm3):
    """With a torque limit that binds, saturated candidates get ABA, the others the identity: still exact."""
    kp = np.array([[30.0, 30.0, 30.0], [4.0, 4.0, 4.0]])
    kd = 2.0 * 0.9 * np.sqrt(kp)
    settings = SimSettings(dt=1e-3, duration=1.0, integrator="semi_implicit_euler", tau_limit=(40.0, 30.0, 30.0))
    res = simulate_batch(arm3, kp, kd, Q0, QG, settings)
    assert res.tau_min[0, 0] == pytest.approx(-40.0)  # candidate 0 saturates joint 1
    for b in range(2):
        assert_matches_recording(res, b, single(arm3, kp[b], kd[b], settings))


def test_results_do_not_depend_on_the_batch(arm3):
    """Bit-identical per candidate whatever batch it runs in: what makes serial == parallel possible."""
    rng = np.random.default_rng(2)
    kp, kd = random_gains(rng, 9)
    settings = SimSettings(dt=1e-3, duration=0.5, integrator="rk4")
    whole = simulate_batch(arm3, kp, kd, Q0, QG, settings)
    parts = BatchMetrics.concatenate(
        [simulate_batch(arm3, kp[a:b], kd[a:b], Q0, QG, settings) for a, b in ((0, 4), (4, 9))]
    )
    for name in ("q", "v", "tau_min", "tau_max", "settling_time", "sum_e2", "sum_edot2", "energy"):
        assert np.array_equal(getattr(whole, name), getattr(parts, name), equal_nan=True), name


def test_divergent_candidates_are_flagged_and_the_rest_is_untouched(arm3):
    rng = np.random.default_rng(3)
    kp, kd = random_gains(rng, 6)
    kp_bad, kd_bad = kp.copy(), kd.copy()
    kp_bad[[1, 4]] = 5.0e7  # kp dt² ≫ 4: the discrete loop is unstable
    settings = SimSettings(dt=1e-3, duration=0.5, integrator="semi_implicit_euler", max_speed=1e3)
    res = simulate_batch(arm3, kp_bad, kd_bad, Q0, QG, settings)
    assert res.diverged.tolist() == [False, True, False, False, True, False]
    assert np.all(np.isfinite(res.t_diverged[[1, 4]])) and np.all(np.isnan(res.t_diverged[[0, 2, 3, 5]]))
    assert np.all(np.isinf(res.fitness[[1, 4]])) and np.all(np.isnan(res.tau_max[[1, 4]]))
    good = [0, 2, 3, 5]
    ref = simulate_batch(arm3, kp[good], kd[good], Q0, QG, settings)
    assert np.array_equal(res.q[good], ref.q) and np.array_equal(res.tau_max[good], ref.tau_max)
    assert np.all(np.isfinite(res.q))


def test_perturbed_plants(arm3):
    """One plant model for all (payload), or one per candidate; the controller keeps the nominal model."""
    kp, kd = np.full((2, 3), 16.0), np.full((2, 3), 6.0)
    settings = SimSettings(dt=1e-3, duration=0.8, integrator="rk4")
    heavy = arm3.with_payload(0.5)
    res = simulate_batch(arm3, kp, kd, Q0, QG, settings, plant=heavy)
    rec = single(arm3, kp[0], kd[0], settings, plant=heavy)
    assert_matches_recording(res, 0, rec)
    plants = [arm3.with_payload(0.5), arm3.with_scaled_inertias(1.3)]
    each = simulate_batch(arm3, kp, kd, Q0, QG, settings, plant=plants)
    assert_matches_recording(each, 1, single(arm3, kp[1], kd[1], settings, plant=plants[1]))
    np.testing.assert_allclose(each.q[0], res.q[0], atol=1e-9)
    with pytest.raises(ParameterError, match="plant models"):
        simulate_batch(arm3, kp, kd, Q0, QG, settings, plant=plants[:1])


def test_reference_tracking_and_recorded_trajectories(arm3):
    ref = StraightLine(Q0, QG, 0.5, profile="quintic")
    kp, kd = np.array([[25.0, 25.0, 25.0]]), np.array([[10.0, 10.0, 10.0]])
    settings = SimSettings(dt=1e-3, duration=0.8)
    res = simulate_batch(arm3, kp, kd, Q0, ref, settings, record=True)
    rec = single(arm3, kp[0], kd[0], settings, target=ref)
    assert_matches_recording(res, 0, rec)
    traj = res.trajectory
    assert traj.q.shape == (rec.t.size, 1, 3)
    np.testing.assert_allclose(traj.t, rec.t, atol=1e-12)
    np.testing.assert_allclose(traj.q[:, 0], rec.q, atol=1e-9)
    np.testing.assert_allclose(traj.tau[:, 0], rec.tau, atol=1e-9)


def test_memory_is_independent_of_the_run_length(arm3):
    kp, kd = np.full((4, 3), 9.0), np.full((4, 3), 5.0)
    res = simulate_batch(arm3, kp, kd, Q0, QG, SimSettings(dt=1e-3, duration=0.7))
    assert res.trajectory is None
    sizes = [getattr(res, k).size for k in ("q", "tau_min", "settling_time", "sum_e2", "energy")]
    assert max(sizes) == 4 * 3


def test_bad_inputs_raise(arm3):
    settings = SimSettings(dt=1e-3, duration=0.1)
    kp = np.full((2, 3), 9.0)
    with pytest.raises(ParameterError, match="shape"):
        simulate_batch(arm3, kp, np.full((2, 2), 1.0), Q0, QG, settings)
    with pytest.raises(ParameterError, match="different batch sizes"):
        simulate_batch(arm3, kp, np.full((3, 3), 1.0), Q0, QG, settings)
    with pytest.raises(ParameterError, match="delay"):
        simulate_batch(arm3, kp, kp, Q0, QG, SimSettings(dt=1e-3, duration=0.1, delay_steps=1))
    with pytest.raises(ParameterError, match="NaN"):
        simulate_batch(arm3, kp, kp, np.array([np.nan, 0, 0]), QG, settings)
