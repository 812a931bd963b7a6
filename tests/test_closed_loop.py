"""Closed loop: computed torque + outer laws on the real (URDF) dynamics, against analytic oracles."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from mmpc import load_robot
from mmpc.control.computed_torque import ComputedTorque
from mmpc.control.laws import PDLaw
from mmpc.control.lq import lq_law
from mmpc.control.pid import PID
from mmpc.control.predictive import predictive_law
from mmpc.errors import DivergenceError, ParameterError, RecordingError
from mmpc.plan import JointSetpoint, Sample
from mmpc.sim import ArmPlant, SimSettings, load, simulate

URDF = Path(__file__).resolve().parents[1] / "urdf"
Q0 = np.array([np.pi / 2, -np.pi / 2])
QG = np.array([-np.pi / 2, np.pi / 2])


@pytest.fixture(scope="module")
def arm2():
    return load_robot(URDF / "planar_2dof.urdf", load_visuals=False)


def continuous_step(omega0, zeta, t):
    """Unit step response of ω0²/(s² + 2ζω0 s + ω0²), 0 < ζ < 1."""
    wd = omega0 * np.sqrt(1 - zeta**2)
    return 1 - np.exp(-zeta * omega0 * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))


@pytest.mark.parametrize("integrator", ["rk4", "semi_implicit_euler"])
def test_perfect_model_converges_to_the_analytic_response_at_first_order(arm2, integrator):
    """FL on a perfect model is exact at each control instant; with the torque held over a step the
    nonlinear plant drifts by O(dt). So the error to the continuous second-order response halves with dt."""
    law = PDLaw.create([16.0, 9.0], [4.8, 4.2], 2)  # ω0 = 4, 3; ζ = 0.6, 0.7
    errors = []
    for dt in (1e-3, 5e-4, 2.5e-4):
        ctrl = ComputedTorque(arm2, law, JointSetpoint(QG))
        settings = SimSettings(dt=dt, duration=2.0, integrator=integrator)
        rec = simulate(ArmPlant(arm2), ctrl, Q0, np.zeros(2), settings)
        err = 0.0
        for j, (w0, z) in enumerate([(4.0, 0.6), (3.0, 0.7)]):
            exact = Q0[j] + (QG[j] - Q0[j]) * continuous_step(w0, z, rec.t)
            err = max(err, np.abs(rec.q[:, j] - exact).max())
        errors.append(err)
    assert errors[-1] < 5e-3
    for coarse, fine in itertools.pairwise(errors):
        assert 1.7 < coarse / fine < 2.3


def test_predictive_law_converges_to_the_analytic_second_order_response(arm2):
    """ω0 = 4, ζ = 0.6 (cost "velocity" needs ζ ≥ 1/√2; use "effort" with ζ < 1/√2): continuous oracle."""
    from mmpc.control.gains import horizon_from_natural

    hz = horizon_from_natural(4.0, 0.6, "effort")
    law = predictive_law(hz.h, hz.rho, "effort", 2)
    np.testing.assert_allclose(law.kp, 16.0)
    np.testing.assert_allclose(law.kd, 2 * 0.6 * 4.0)
    ctrl = ComputedTorque(arm2, law, JointSetpoint(QG))
    rec = simulate(ArmPlant(arm2), ctrl, Q0, np.zeros(2), SimSettings(dt=1e-4, duration=3.0))
    s = continuous_step(4.0, 0.6, rec.t)
    for j in range(2):
        np.testing.assert_allclose(rec.q[:, j], Q0[j] + (QG[j] - Q0[j]) * s, atol=2e-3)


class Sine:
    """q_ref = a sin(ω t) + c, with exact derivatives."""

    def __init__(self, amp, omega, offset):
        self.amp, self.omega, self.offset = np.asarray(amp), omega, np.asarray(offset)

    def sample(self, t):
        s, c = np.sin(self.omega * t), np.cos(self.omega * t)
        return Sample(self.offset + self.amp * s, self.amp * self.omega * c, -self.amp * self.omega**2 * s)


@pytest.mark.parametrize("cost", ["velocity", "effort"])
def test_predictive_law_tracks_a_time_varying_reference(arm2, cost):
    """The thesis claims its law works "for any desired angle": with the reference's derivatives fed
    forward, the tracking error of a sinusoid decays to the integration error."""
    if cost == "velocity":
        law = predictive_law(0.3, 0.01, cost, 2)
    else:
        law = predictive_law(0.3, 1e-4, cost, 2)
    ref = Sine([0.8, 0.5], 2.0, [0.3, -0.2])
    ctrl = ComputedTorque(arm2, law, ref)
    rec = simulate(ArmPlant(arm2), ctrl, np.array([1.0, 0.5]), np.zeros(2), SimSettings(dt=1e-3, duration=8.0))
    err = np.abs(rec.y_ref - rec.q)
    assert err[: len(rec) // 10].max() > 0.1  # it started far away
    assert err[-1000:].max() < 1e-3


def test_absolute_effort_cost_lags_a_ramp(arm2):
    """The literal thesis cost (∫ a_cmd²) feeds only ff = h³/(h³+4ρ) of ÿ_ref forward: a parabola lags by
    (1 − ff) ÿ_ref / kp more than with the tracking form (the sampling artefacts are common to both)."""

    class Parabola:
        def sample(self, t):
            return Sample(np.array([0.1 * t**2, 0.0]), np.array([0.2 * t, 0.0]), np.array([0.2, 0.0]))

    lags = {}
    for effort_on in ("absolute", "tracking"):
        law = predictive_law(0.3, 0.01, "effort", 2, effort_on=effort_on)
        ctrl = ComputedTorque(arm2, law, Parabola())
        rec = simulate(ArmPlant(arm2), ctrl, np.zeros(2), np.zeros(2), SimSettings(dt=1e-3, duration=8.0))
        lags[effort_on] = rec.y_ref[-1, 0] - rec.q[-1, 0]
    law = predictive_law(0.3, 0.01, "effort", 2, effort_on="absolute")
    assert law.ff[0] < 1.0
    expected = 0.2 * (1 - law.ff[0]) / law.kp[0]
    assert lags["absolute"] - lags["tracking"] == pytest.approx(expected, rel=1e-2)
    assert abs(lags["tracking"]) < 0.1 * expected


def test_lq_law_matches_closed_form(arm2):
    law = lq_law(1.0, 0.0, 1 / 150, 2)
    np.testing.assert_allclose(law.kp, np.sqrt(150.0), rtol=1e-9)
    np.testing.assert_allclose(law.kd, np.sqrt(2 * np.sqrt(150.0)), rtol=1e-9)


def test_torque_saturation_is_respected(arm2):
    law = predictive_law(0.1961, 0.0312, "velocity", 2)
    ctrl = ComputedTorque(arm2, law, JointSetpoint(QG))
    rec = simulate(ArmPlant(arm2), ctrl, Q0, np.zeros(2), SimSettings(dt=1e-3, duration=3.0, tau_limit=40.0))
    assert np.abs(rec.tau).max() <= 40.0 + 1e-12
    assert np.isclose(np.abs(rec.tau).max(), 40.0)


def test_control_period_holds_the_torque(arm2):
    law = PDLaw.create(16.0, 8.0, 2)
    ctrl = ComputedTorque(arm2, law, JointSetpoint(QG))
    rec = simulate(ArmPlant(arm2), ctrl, Q0, np.zeros(2), SimSettings(dt=1e-3, duration=0.1, control_period=5e-3))
    tau = rec.tau[:-1]
    for k in range(0, len(tau) - 5, 5):
        assert np.all(tau[k : k + 5] == tau[k])
    assert not np.all(tau[0] == tau[5])


def test_one_step_delay_shifts_the_torque(arm2):
    law = PDLaw.create(16.0, 8.0, 2)
    s = SimSettings(dt=1e-3, duration=0.05)
    r0 = simulate(ArmPlant(arm2), ComputedTorque(arm2, law, JointSetpoint(QG)), Q0, np.zeros(2), s)
    s1 = SimSettings(dt=1e-3, duration=0.05, delay_steps=1)
    r1 = simulate(ArmPlant(arm2), ComputedTorque(arm2, law, JointSetpoint(QG)), Q0, np.zeros(2), s1)
    np.testing.assert_array_equal(r1.tau[0], 0.0)
    np.testing.assert_allclose(r1.tau[1], r0.tau[0])


def test_noise_is_seeded_and_replayable(arm2):
    law = PDLaw.create(16.0, 8.0, 2)
    s = SimSettings(dt=1e-3, duration=0.2, noise_std=1e-3, noise_seed=7)
    a = simulate(ArmPlant(arm2), ComputedTorque(arm2, law, JointSetpoint(QG)), Q0, np.zeros(2), s)
    b = simulate(ArmPlant(arm2), ComputedTorque(arm2, law, JointSetpoint(QG)), Q0, np.zeros(2), s)
    c = simulate(ArmPlant(arm2), ComputedTorque(arm2, law, JointSetpoint(QG)), Q0, np.zeros(2), SimSettings(0.001, 0.2))
    np.testing.assert_array_equal(a.tau, b.tau)
    assert not np.array_equal(a.tau, c.tau)


def test_model_mismatch_runs_and_leaves_an_error(arm2):
    """The plant carries a 0.5 kg payload the controller does not know about: a steady-state error remains."""
    plant_robot = arm2.with_payload(0.5)
    law = PDLaw.create(16.0, 8.0, 2)
    ctrl = ComputedTorque(arm2, law, JointSetpoint(QG))
    rec = simulate(ArmPlant(plant_robot), ctrl, Q0, np.zeros(2), SimSettings(dt=1e-3, duration=8.0))
    q_end = rec.q[-1]
    # at rest: g(q) = M̂(q) kp e + ĝ(q)  =>  e = M̂⁻¹ (g − ĝ) / kp, with the plant's g and the controller's M̂, ĝ
    expected = np.linalg.solve(arm2.mass_matrix(q_end), plant_robot.gravity(q_end) - arm2.gravity(q_end)) / 16.0
    assert np.abs(expected).max() > 1e-2  # a real error, not round-off
    np.testing.assert_allclose(QG - q_end, expected, rtol=1e-3, atol=1e-6)


def test_pid_without_compensation_settles_near_the_goal(arm2):
    ctrl = PID([400.0, 200.0], [200.0, 100.0], [80.0, 40.0], JointSetpoint(QG), 2)
    rec = simulate(ArmPlant(arm2), ctrl, Q0, np.zeros(2), SimSettings(dt=1e-3, duration=15.0))
    assert np.abs(QG - rec.q[-1]).max() < 1e-2


def test_divergence_stops_with_the_recording_so_far(arm2):
    class Runaway:
        def reset(self, t0, q, w):
            pass

        def __call__(self, t, q, v):
            return np.array([1e6, -1e6])

    with pytest.raises(DivergenceError) as info:
        simulate(ArmPlant(arm2), Runaway(), Q0, np.zeros(2), SimSettings(dt=1e-3, duration=5.0, max_speed=1e3))
    rec = info.value.recording
    assert 0 < len(rec) < 5000
    assert np.all(np.isfinite(rec.q))


def test_custom_controller_protocol(arm2):
    """Any object with reset() and __call__(t, q, w) -> tau runs."""

    class GravityHold:
        def __init__(self, robot):
            self.robot = robot

        def reset(self, t0, q, w):
            pass

        def __call__(self, t, q, v):
            return self.robot.gravity(q) - 5.0 * v

    rec = simulate(ArmPlant(arm2), GravityHold(arm2), Q0, np.zeros(2), SimSettings(dt=1e-3, duration=1.0))
    np.testing.assert_allclose(rec.q[-1], Q0, atol=1e-9)


def test_recording_round_trip(arm2, tmp_path):
    law = PDLaw.create(16.0, 8.0, 2)
    rec = simulate(
        ArmPlant(arm2), ComputedTorque(arm2, law, JointSetpoint(QG)), Q0, np.zeros(2), SimSettings(1e-3, 0.3)
    )
    path = rec.save(tmp_path / "run.npz")
    back = load(path)
    for name in ("t", "q", "w", "a", "tau", "y", "y_ref", "v_ref", "a_cmd", "phase"):
        np.testing.assert_array_equal(getattr(back, name), getattr(rec, name))
    assert back.metadata == rec.metadata
    assert back.phase_names == rec.phase_names


def test_truncated_recording_is_a_typed_error(arm2, tmp_path):
    law = PDLaw.create(16.0, 8.0, 2)
    rec = simulate(
        ArmPlant(arm2), ComputedTorque(arm2, law, JointSetpoint(QG)), Q0, np.zeros(2), SimSettings(1e-3, 0.3)
    )
    path = rec.save(tmp_path / "run.npz")
    data = path.read_bytes()
    bad = tmp_path / "bad.npz"
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(RecordingError, match="truncated or corrupt"):
        load(bad)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"dt": 0.0}, "sim.dt"),
        ({"dt": -1e-3}, "sim.dt"),
        ({"duration": 0.0}, "sim.duration"),
        ({"control_period": 0.0}, "sim.control_period"),
        ({"control_period": 1.5e-3}, "not a multiple"),
        ({"integrator": "euler"}, "sim.integrator"),
        ({"tau_limit": 0.0}, "sim.tau_limit"),
        ({"tau_limit": (10.0, -1.0)}, "sim.tau_limit"),
    ],
)
def test_bad_settings(kwargs, message):
    with pytest.raises(ParameterError, match=message):
        SimSettings(**kwargs)


def test_nan_initial_state_is_rejected(arm2):
    law = PDLaw.create(16.0, 8.0, 2)
    with pytest.raises(ParameterError, match="NaN"):
        simulate(
            ArmPlant(arm2),
            ComputedTorque(arm2, law, JointSetpoint(QG)),
            np.array([np.nan, 0]),
            np.zeros(2),
            SimSettings(),
        )


@pytest.mark.parametrize("integrator", ["rk4", "semi_implicit_euler"])
def test_fused_loop_matches_the_general_loop(arm2, integrator):
    """The fast path (ArmPlant + ComputedTorque + PDLaw + set point) equals the general loop to round-off."""

    class General(ComputedTorque):  # refuses the fast path: simulate takes the general loop
        def fused_terms(self) -> None:
            return None

    law = PDLaw.create(16.0, 8.0, 2)
    s = SimSettings(dt=1e-3, duration=1.0, integrator=integrator, tau_limit=30.0, control_period=2e-3, record_every=3)
    fast = simulate(ArmPlant(arm2), ComputedTorque(arm2, law, JointSetpoint(QG)), Q0, np.zeros(2), s)
    slow = simulate(ArmPlant(arm2), General(arm2, law, JointSetpoint(QG)), Q0, np.zeros(2), s)
    for name in ("t", "q", "w", "a", "tau", "y", "y_ref", "v_ref", "a_cmd", "phase"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), atol=1e-9, err_msg=name)


def test_computed_torque_on_a_robot_with_nq_greater_than_nv():
    """TIAGo with its continuous wheels (nq = nv + 2): a set point needs velocities of size nv."""
    robot = load_robot("tiago_no_hand", load_visuals=False)
    q0 = robot.neutral()
    goal = robot.integrate(q0, np.full(robot.nv, 0.05))
    ctrl = ComputedTorque(robot, PDLaw.create(25.0, 10.0, robot.nv), JointSetpoint(goal, nv=robot.nv))
    rec = simulate(ArmPlant(robot), ctrl, q0, np.zeros(robot.nv), SimSettings(dt=1e-3, duration=2.0))
    np.testing.assert_allclose(robot.difference(rec.q[-1], goal), 0.0, atol=1e-4)  # ω0 = 5, ζ = 1: e^(-10) · 11


# --- the fast path is a capability, not a type --------------------------------------------------------------


class Plain(ComputedTorque):  # a researcher's subclass that overrides nothing: keeps the fast path
    pass


class Halved(ComputedTorque):  # overrides __call__: must run in the general loop, its override honoured
    def __call__(self, t, q, v):
        return 0.5 * super().__call__(t, q, v)


class HalvedByHand:  # the same controller, duck-typed (no capability at all)
    def __init__(self, inner):
        self.inner = inner
        self.y, self.y_ref, self.v_ref, self.a_cmd = inner.y, inner.y_ref, inner.v_ref, inner.a_cmd

    def reset(self, t0, q, w):
        self.inner.reset(t0, q, w)

    def __call__(self, t, q, v):
        return 0.5 * self.inner(t, q, v)


FIELDS = ("t", "q", "w", "a", "tau", "y", "y_ref", "v_ref", "a_cmd", "phase")


@pytest.mark.parametrize("integrator", ["rk4", "semi_implicit_euler"])
def test_a_subclass_that_overrides_nothing_takes_the_fast_path_bit_for_bit(arm2, integrator, monkeypatch):
    from mmpc.sim import closed_loop, loop_kind

    law = PDLaw.create(16.0, 8.0, 2)
    s = SimSettings(dt=1e-3, duration=0.5, integrator=integrator, tau_limit=30.0, control_period=2e-3)
    ran = []
    real_run = closed_loop.FusedArm.run
    monkeypatch.setattr(closed_loop.FusedArm, "run", lambda self, *a: ran.append(type(self)) or real_run(self, *a))
    built_in = simulate(ArmPlant(arm2), ComputedTorque(arm2, law, JointSetpoint(QG)), Q0, np.zeros(2), s)
    sub = Plain(arm2, law, JointSetpoint(QG))
    assert loop_kind(ArmPlant(arm2), sub, s) == loop_kind(
        ArmPlant(arm2), ComputedTorque(arm2, law, JointSetpoint(QG)), s
    )
    assert loop_kind(ArmPlant(arm2), sub, s) != "general"
    mine = simulate(ArmPlant(arm2), sub, Q0, np.zeros(2), s)
    assert len(ran) == 2  # both runs went through the fused loop
    for name in FIELDS:
        assert np.array_equal(getattr(mine, name), getattr(built_in, name)), name


def test_a_subclass_that_overrides_call_runs_in_the_general_loop_and_is_honoured(arm2):
    from mmpc.sim import loop_kind

    law = PDLaw.create(16.0, 8.0, 2)
    s = SimSettings(dt=1e-3, duration=0.5)
    ctrl = Halved(arm2, law, JointSetpoint(QG))
    assert ctrl.fused_terms() is None and loop_kind(ArmPlant(arm2), ctrl, s) == "general"
    halved = simulate(ArmPlant(arm2), ctrl, Q0, np.zeros(2), s)
    by_hand = simulate(ArmPlant(arm2), HalvedByHand(ComputedTorque(arm2, law, JointSetpoint(QG))), Q0, np.zeros(2), s)
    full = simulate(ArmPlant(arm2), ComputedTorque(arm2, law, JointSetpoint(QG)), Q0, np.zeros(2), s)
    for name in FIELDS:
        assert np.array_equal(getattr(halved, name), getattr(by_hand, name)), name
    np.testing.assert_allclose(halved.tau[0], 0.5 * full.tau[0], rtol=1e-12)  # the override acted
    assert np.abs(halved.q[-1] - full.q[-1]).max() > 1e-3


def test_overrides_of_the_law_the_reference_or_the_plant_also_refuse_the_fast_path(arm2):
    from mmpc.sim import loop_kind

    class ZeroLaw(PDLaw):
        def __call__(self, e, e_dot, a_ref, out=None):
            return np.multiply(0.0, e, out=out)

    class Shifted(JointSetpoint):
        def sample(self, t):
            s = super().sample(t)
            return Sample(s.pos + 0.1, s.vel, s.acc)

    class Damped(ArmPlant):
        def rates(self, q, w, tau):
            return super().rates(q, w, tau - 0.5 * w)

    law, s = PDLaw.create(16.0, 8.0, 2), SimSettings(dt=1e-3, duration=0.3)
    zero = ZeroLaw(law.kp, law.kd, law.ff)
    assert zero.pd_gains() is None and Shifted(QG).constant_goal() is None and Damped(arm2).fused_dynamics() is None
    assert (
        JointSetpoint(QG).constant_goal() is not None
        and loop_kind(ArmPlant(arm2), Plain(arm2, law, JointSetpoint(QG)), s) != "general"
    )
    cases = [
        (ArmPlant(arm2), ComputedTorque(arm2, zero, JointSetpoint(QG))),
        (ArmPlant(arm2), ComputedTorque(arm2, law, Shifted(QG))),
        (Damped(arm2), ComputedTorque(arm2, law, JointSetpoint(QG))),
    ]
    for plant, ctrl in cases:
        assert loop_kind(plant, ctrl, s) == "general"
    rec = simulate(*cases[0], Q0, np.zeros(2), s)
    np.testing.assert_allclose(rec.a_cmd, 0.0)  # the law's override ran
    rec = simulate(*cases[1], Q0, np.zeros(2), s)
    np.testing.assert_allclose(rec.y_ref[-1], QG + 0.1)  # the reference's override ran
    free = simulate(ArmPlant(arm2), ComputedTorque(arm2, law, JointSetpoint(QG)), Q0, np.zeros(2), s)
    damped = simulate(*cases[2], Q0, np.zeros(2), s)
    assert np.abs(damped.w[-1] - free.w[-1]).max() > 1e-3  # the plant's override ran


def _forced(settings: SimSettings, integrator: str) -> SimSettings:
    object.__setattr__(settings, "integrator", integrator)  # past the constructor's validation
    return settings


def test_an_unknown_integrator_is_a_parameter_error_in_every_loop(arm2, monkeypatch):
    from mmpc.sim import INTEGRATORS, integrator, loop_kind, simulate_batch

    assert all(name == entry.name for name, entry in INTEGRATORS.items())
    with pytest.raises(ParameterError, match="heun"):
        SimSettings(integrator="heun")
    with pytest.raises(ParameterError, match="heun"):
        integrator("heun")
    law = PDLaw.create(16.0, 8.0, 2)
    for flag in ("0", "1"):  # Python fused loop / native kernel
        monkeypatch.setenv("MMPC_NATIVE", flag)
        s = _forced(SimSettings(dt=1e-3, duration=0.1), "heun")
        fast = ComputedTorque(arm2, law, JointSetpoint(QG))
        general = Halved(arm2, law, JointSetpoint(QG))
        with pytest.raises(ParameterError, match="heun"):
            loop_kind(ArmPlant(arm2), fast, s)
        for ctrl in (fast, general):
            with pytest.raises(ParameterError, match="heun"):
                simulate(ArmPlant(arm2), ctrl, Q0, np.zeros(2), s)
        with pytest.raises(ParameterError, match="heun"):
            simulate_batch(arm2, law.kp[None], law.kd[None], Q0, QG, s)


def test_the_packages_export_their_api_from_one_path():
    import mmpc.control
    import mmpc.sim

    for package in (mmpc.sim, mmpc.control):
        for name in package.__all__:
            assert getattr(package, name) is not None, name
    assert mmpc.control.ComputedTorque is ComputedTorque and mmpc.sim.simulate is simulate
