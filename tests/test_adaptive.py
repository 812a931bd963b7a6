"""Slotine–Li adaptive computed torque (mmpc.control.adaptive), the Fourier excitation (mmpc.plan.excitation) and the
``fl-adaptive`` / ``reference = "fourier"`` spec keys, each against an independent oracle."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from mmpc.app.experiment import run_spec
from mmpc.app.spec import load_spec
from mmpc.control.adaptive import (
    AdaptiveComputedTorque,
    ConsistencyProjection,
    body_parameters,
    parameters_from_pseudo_inertia,
    pseudo_inertia,
    slotine_li_regressor,
)
from mmpc.errors import ParameterError, SpecError
from mmpc.plan.excitation import FourierExcitation
from mmpc.robot import load_robot
from mmpc.sim import ArmPlant, SimSettings, simulate

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
ARM2 = ROOT / "urdf" / "planar_2dof.urdf"
ARM6 = ROOT / "urdf" / "arm_6dof.urdf"


def _all_parameters(model: pin.Model) -> np.ndarray:
    return np.concatenate([body_parameters(model, j) for j in range(1, model.njoints)])


@pytest.mark.parametrize("source", [ARM6, "panda"])
def test_regressor_times_parameters_is_rnea(source):
    robot = load_robot(source, load_visuals=False)
    model, rng = robot.model, np.random.default_rng(0)
    pi = _all_parameters(model)
    for _ in range(5):
        q = pin.randomConfiguration(model)
        v, a = rng.normal(size=model.nv), rng.normal(size=model.nv)
        y = pin.computeJointTorqueRegressor(model, model.createData(), q, v, a)
        np.testing.assert_allclose(y @ pi, pin.rnea(model, model.createData(), q, v, a), atol=1e-10)


@pytest.mark.parametrize("source", [ARM6, "panda"])
def test_slotine_li_regressor_is_m_a_plus_christoffel_c_v_r_plus_g(source):
    """Y_SL π == M a_r + C(q, v) v_r + g with M, C, g from crba / computeCoriolisMatrix / gravity."""
    robot = load_robot(source, load_visuals=False)
    model, rng = robot.model, np.random.default_rng(1)
    pi = _all_parameters(model)
    for _ in range(5):
        q = pin.randomConfiguration(model)
        v, v_r, a_r = (rng.normal(size=model.nv) for _ in range(3))
        d = model.createData()
        m = pin.crba(model, d, q)
        m = np.triu(m) + np.triu(m, 1).T
        c = pin.computeCoriolisMatrix(model, d, q, v)
        g = pin.computeGeneralizedGravity(model, d, q)
        y = slotine_li_regressor(model, model.createData(), q, v, v_r, a_r)
        np.testing.assert_allclose(y @ pi, m @ a_r + c @ v_r + g, atol=1e-9)


def test_pseudo_inertia_round_trip_and_consistency():
    box = pin.Inertia.FromBox(2.0, 0.1, 0.2, 0.3)
    box = pin.Inertia(box.mass, np.array([0.05, -0.02, 0.1]), box.inertia)  # shifted: a real rigid body
    p = np.asarray(box.toDynamicParameters())
    j = pseudo_inertia(p)
    np.testing.assert_allclose(parameters_from_pseudo_inertia(j), p, atol=1e-14)
    assert np.linalg.eigvalsh(j).min() > 0  # a real body: J positive definite
    assert j[3, 3] == pytest.approx(2.0)
    # the second moment Σ = ∫ r rᵀ dm of a box of sides (a, b, c) about its centre is m diag(a², b², c²)/12
    centred = pseudo_inertia(np.asarray(pin.Inertia.FromBox(2.0, 0.1, 0.2, 0.3).toDynamicParameters()))
    np.testing.assert_allclose(np.diag(centred[:3, :3]), 2.0 * np.array([0.01, 0.04, 0.09]) / 12.0, rtol=1e-12)


def test_projection_is_the_metric_projection_onto_consistent_parameters():
    proj, rng = ConsistencyProjection(0.2), np.random.default_rng(2)
    consistent = []
    for _ in range(20):  # random real bodies: J = Σ_i m_i [r_i; 1][r_i; 1]ᵀ
        pts, masses = rng.normal(scale=0.2, size=(5, 3)), rng.uniform(0.1, 1.0, 5)
        jv = sum(m * np.outer(np.r_[r, 1.0], np.r_[r, 1.0]) for m, r in zip(masses, pts, strict=True))
        consistent.append(parameters_from_pseudo_inertia(jv))
    for y in consistent:
        np.testing.assert_allclose(proj(y), y)  # already consistent: unchanged
    for _ in range(50):
        x = rng.normal(size=10)
        px = proj(x)
        assert np.linalg.eigvalsh(proj.normalised(px)).min() >= -1e-12
        np.testing.assert_allclose(proj(px), px, atol=1e-12)  # idempotent
        for y in consistent:  # the variational inequality that characterises the projection onto a convex set
            assert (x - px) @ proj.metric @ (y - px) <= 1e-10
            # hence non-expansive towards every consistent point: the Lyapunov function cannot grow
            assert (px - y) @ proj.metric @ (px - y) <= (x - y) @ proj.metric @ (x - y) + 1e-12


def test_fourier_excitation_derivatives_and_ends():
    q0, qg = np.array([0.1, -0.3, 0.5]), np.array([0.6, 0.2, -0.4])
    ref = FourierExcitation(q0, qg, 4.0, [0.5, 0.3, 0.2], 2.0, 3)
    ts = np.linspace(0.01, 3.99, 57)
    s, h = ref.sample_many(ts), 1e-6
    sp, sm = ref.sample_many(ts + h), ref.sample_many(ts - h)
    np.testing.assert_allclose(s.vel, (sp.pos - sm.pos) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(s.acc, (sp.vel - sm.vel) / (2 * h), atol=1e-5)
    for t, pos in ((0.0, q0), (4.0, qg)):
        x = ref.sample(t)
        np.testing.assert_allclose(x.pos, pos, atol=1e-12)
        np.testing.assert_allclose(x.vel, 0.0, atol=1e-12)
        np.testing.assert_allclose(x.acc, 0.0, atol=1e-12)
    with pytest.raises(ParameterError, match="excitation_harmonics"):
        FourierExcitation(q0, qg, 4.0, 0.1, 2.0, 0)


def _run(payload: float, gamma: float, duration: float = 4.0, robot=None, amplitude: float = 0.6, **kw):
    robot = load_robot(ARM2, load_visuals=False) if robot is None else robot
    q0, qg = np.array([0.3, -0.5]), np.array([-0.4, 0.8])
    ref = FourierExcitation(q0, qg, duration, amplitude, duration / 2, 3)
    ctrl = AdaptiveComputedTorque(robot, ref, 4.0, 4.0, gamma, length=1.0, **kw)  # links 1 m long
    settings = SimSettings(dt=1e-3, duration=duration + 1.0, integrator="rk4")
    rec = simulate(ArmPlant(robot.with_payload(payload)), ctrl, q0, np.zeros(2), settings)
    return robot, ref, ctrl, rec


def _lyapunov(robot, payload, ref, ctrl, rec):
    """V = ½ sᵀ M s + ½ π̃ᵀ Γ⁻¹ π̃ on the true plant at every controller call, and ∫ sᵀ K_D s dt."""
    plant = robot.with_payload(payload)
    true, w = body_parameters(plant.model, 2), ctrl.projection.metric / ctrl.gamma
    est = ctrl.estimates
    np.testing.assert_array_equal(ctrl.estimate_times, rec.t)  # one per call, one call per recorded sample
    vs, dissipation, d = [], [], plant.model.createData()
    for i in range(len(rec)):
        q, v, x = rec.q[i], rec.w[i], ref.sample(rec.t[i])
        s = (x.vel - v) + ctrl.lam * (x.pos - q)
        m = pin.crba(plant.model, d, q)
        m = np.triu(m) + np.triu(m, 1).T
        err = true - est[i]
        vs.append(0.5 * s @ m @ s + 0.5 * err @ w @ err)
        dissipation.append(s @ ctrl.damping(q) @ s)
    return np.array(vs), float(np.sum(dissipation[:-1]) * (rec.t[1] - rec.t[0]))


def _boxed_arm():
    """The 2-DOF arm with link 2 a solid body (inside the consistent set, not on its boundary as a point mass)."""
    robot = load_robot(ARM2, load_visuals=False)
    robot.model.inertias[2] = pin.Inertia(1.0, np.array([0.0, 0.0, 1.0]), np.diag([0.05, 0.05, 0.01]))
    robot.data = robot.model.createData()
    return robot


def test_lyapunov_identity_of_the_gradient_law():
    """Without the projection, V(T) − V(0) = −∫ sᵀ K_D s dt (true plant: payload 0.5 kg on the adapted body)."""
    robot = _boxed_arm()
    _, ref, ctrl, rec = _run(0.5, 5.0, 3.0, robot, amplitude=0.4, project=False)
    vs, dissipated = _lyapunov(robot, 0.5, ref, ctrl, rec)
    assert vs[-1] < 0.5 * vs[0]
    assert abs((vs[-1] - vs[0]) + dissipated) < 0.03 * vs[0]


def test_projection_only_removes_lyapunov_energy():
    """With the projection, V(T) − V(0) <= −∫ sᵀ K_D s dt (it is non-expansive towards the true parameters)."""
    robot = _boxed_arm()
    _, ref, ctrl, rec = _run(0.5, 5.0, 3.0, robot, amplitude=0.4)
    vs, dissipated = _lyapunov(robot, 0.5, ref, ctrl, rec)
    assert vs[-1] - vs[0] <= -dissipated + 0.03 * vs[0]
    assert vs[-1] < 0.5 * vs[0]


def test_payload_estimate_converges_and_stays_consistent():
    _robot, ref, ctrl, rec = _run(0.7, 20.0)
    assert ctrl.mass_estimate[0] == pytest.approx(1.0 + 0.7, rel=0.02)  # the body's 1 kg + the payload
    assert np.all(ctrl.estimates[:, 0] >= 0)
    for p in ctrl.estimates[::200]:
        assert np.linalg.eigvalsh(pseudo_inertia(p)).min() >= -1e-12
    assert np.abs(rec.q[-1] - ref.goal).max() < 1e-3
    # no adaptation: the same run keeps the model's mass and misses the goal by the gravity error
    _, _, fixed, rec0 = _run(0.7, 0.0)
    assert fixed.mass_estimate[0] == 1.0
    assert np.abs(rec0.q[-1] - ref.goal).max() > 10 * np.abs(rec.q[-1] - ref.goal).max()


def test_bad_arguments():
    robot = load_robot(ARM2, load_visuals=False)
    ref = FourierExcitation([0, 0], [1, 1], 1.0, 0.1, 1.0)
    with pytest.raises(ParameterError, match="bodies"):
        AdaptiveComputedTorque(robot, ref, 1.0, 1.0, 1.0, bodies=[3])
    with pytest.raises(ParameterError, match="gamma"):
        AdaptiveComputedTorque(robot, ref, 1.0, 1.0, -1.0)
    with pytest.raises(ParameterError, match="lambda"):
        AdaptiveComputedTorque(robot, ref, 0.0, 1.0, 1.0)
    with pytest.raises(ParameterError, match="length"):
        ConsistencyProjection(0.0)


SPEC = ROOT / "controllers" / "thesis_6dof_adaptive.toml"


def test_spec_errors(tmp_path):
    with pytest.raises(SpecError, match="excitation_time: applies to reference = 'fourier'"):
        run_spec(load_spec(SPEC, ["task.reference='step'"]))
    with pytest.raises(SpecError, match="bodies: joint 'nope' does not exist"):
        run_spec(load_spec(SPEC, ["controller.bodies=['nope']"]))
    with pytest.raises(SpecError, match="exactly one of omega0, lam"):
        load_spec(SPEC, ["controller.lam=3.0"])
    lone = tmp_path / "lone.toml"
    lone.write_text(SPEC.read_text().replace("omega0 = 5.0", "lam = 5.0"))
    with pytest.raises(SpecError, match="'lam' and 'k_s' go together"):
        load_spec(lone)
