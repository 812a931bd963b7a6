"""The predictive law with integral action (mmpc.control.integral): closed form against a numerical minimisation
of the same cost on an independently integrated prediction, Routh–Hurwitz against the cubic's roots,
conditional integration, and the steady error under a known payload."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

from mmpc.app.resources import shipped_urdf
from mmpc.control import ComputedTorque, gains_from_horizon, predictive_law
from mmpc.control.integral import (
    IntegralComputedTorque,
    PIDLaw,
    integral_gains_from_horizon,
    integral_predictive_law,
    is_hurwitz_pid,
)
from mmpc.errors import ParameterError
from mmpc.plan import JointSetpoint
from mmpc.robot import Robot, load_robot
from mmpc.sim import ArmPlant, SimSettings, simulate

# state x = [z, e, ė] with ż = e, ë = −w: the prediction over h by the matrix exponential (an independent oracle)
_A = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, -1.0], [0.0, 0.0, 0.0, 0.0]])


def _predict(x: np.ndarray, w: float, h: float) -> np.ndarray:
    return (scipy.linalg.expm(_A * h) @ np.append(x, w))[:3]


def test_closed_form_minimises_the_cost() -> None:
    rng = np.random.default_rng(18)
    for _ in range(25):
        h, rho, sigma = rng.uniform(0.05, 1.0), rng.uniform(0.0, 0.5), rng.uniform(0.0, 50.0)
        x = rng.normal(size=3)

        def cost(w: float, x: np.ndarray = x, h: float = h, rho: float = rho, sigma: float = sigma) -> float:
            z, e, ed = _predict(x, w, h)
            return float(e * e + rho * ed * ed + sigma * z * z)

        w_num = scipy.optimize.minimize_scalar(cost, bracket=(-100.0, 100.0), tol=1e-12).x
        g = integral_gains_from_horizon(h, rho, sigma)
        w_law = g.kp * x[1] + g.kd * x[2] + g.ki * x[0]
        assert w_law == pytest.approx(w_num, rel=1e-6, abs=1e-6)


def test_sigma_zero_is_eq_2_38() -> None:
    for h, rho in ((0.1961, 0.0312), (math.sqrt(2) / 4, 0.0), (0.7, 0.3)):
        g, ref = integral_gains_from_horizon(h, rho, 0.0), gains_from_horizon(h, rho, "velocity")
        assert (g.kp, g.kd, g.ki) == (pytest.approx(ref.kp, rel=1e-13), pytest.approx(ref.kd, rel=1e-13), 0.0)


def test_gains_are_hurwitz_on_the_whole_domain() -> None:
    rng = np.random.default_rng(7)
    for _ in range(200):
        h, rho, sigma = 10 ** rng.uniform(-3, 1), rng.choice([0.0, 10 ** rng.uniform(-4, 1)]), 10 ** rng.uniform(-3, 4)
        g = integral_gains_from_horizon(h, rho, sigma)
        assert is_hurwitz_pid(*g)
        assert np.all(np.roots([1.0, g.kd, g.kp, g.ki]).real < 0)


def test_routh_hurwitz_against_roots() -> None:
    rng = np.random.default_rng(3)
    for _ in range(300):
        kp, kd, ki = rng.uniform(0.01, 20.0, 3) * np.array([1.0, 1.0, 10.0])
        assert is_hurwitz_pid(kp, kd, ki) == bool(np.all(np.roots([1.0, kd, kp, ki]).real < 0))
    assert not is_hurwitz_pid(1.0, 1.0, 2.0) and not is_hurwitz_pid(1.0, 1.0, 0.0)


def test_domain_is_checked() -> None:
    for bad in ((0.0, 0.1, 1.0), (0.1, -1.0, 1.0), (0.1, 0.1, -1.0), (math.nan, 0.1, 1.0)):
        with pytest.raises(ParameterError):
            integral_gains_from_horizon(*bad)
    with pytest.raises(ParameterError, match="Routh"):
        PIDLaw.create(1.0, 1.0, 2.0, 1)


def _planar() -> Robot:
    return load_robot(str(shipped_urdf("planar_2dof")), load_visuals=False)


def test_conditional_integration_freezes_while_saturated() -> None:
    robot = _planar()
    law = integral_predictive_law(0.1961, 0.0312, 3.0, 2)
    goal = np.array([1.0, -0.5])
    free = IntegralComputedTorque(robot, law, JointSetpoint(goal, nv=2))
    limited = IntegralComputedTorque(robot, law, JointSetpoint(goal, nv=2), tau_limit=1.0)
    q, v = np.zeros(2), np.zeros(2)
    for c in (free, limited):
        c.reset(0.0, q, v)
        for i in range(11):
            tau = c(1e-3 * i, q, v)
    assert free.z == pytest.approx(10 * 1e-3 * goal, rel=1e-12)  # backward Euler from the second call
    assert np.all(limited.z == 0.0)  # every call saturated: frozen
    assert np.all(np.abs(tau) <= 1.0)
    banded = IntegralComputedTorque(robot, law, JointSetpoint(goal, nv=2), integral_band=[2.0, 0.1])
    banded.reset(0.0, q, v)
    for i in range(11):
        banded(1e-3 * i, q, v)
    assert banded.z == pytest.approx([10e-3 * goal[0], 0.0], rel=1e-12)  # joint 2's |e| = 0.5 > 0.1: frozen


def test_no_steady_error_under_a_known_payload() -> None:
    robot = _planar()
    plant = robot.with_payload(0.5)
    goal = np.array([-0.3, 0.8])
    st = SimSettings(dt=1e-3, duration=12.0)
    h, rho = 0.1961, 0.0312
    ref = JointSetpoint(goal, nv=2)
    ctrl = IntegralComputedTorque(robot, integral_predictive_law(h, rho, 20.0, 2), ref, integral_band=1.0)
    rec = simulate(ArmPlant(plant), ctrl, goal, np.zeros(2), st)
    assert np.abs(rec.q[-1] - goal).max() < 1e-4
    pd = simulate(
        ArmPlant(plant), ComputedTorque(robot, predictive_law(h, rho, "velocity", 2), ref), goal, np.zeros(2), st
    )
    # the thesis law's equilibrium: g_plant(q) = g_model(q) + M_model(q) kp e, solved by fixed-point iteration
    kp = gains_from_horizon(h, rho, "velocity").kp
    e = np.zeros(2)
    for _ in range(50):
        q = goal - e
        e = np.linalg.solve(robot.mass_matrix(q), plant.gravity(q) - robot.gravity(q)) / kp
    assert np.abs(e).max() > 0.01
    assert goal - pd.q[-1] == pytest.approx(e, rel=1e-3, abs=1e-6)
