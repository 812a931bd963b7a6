"""Gain maps of the predictive and LQ laws: round trips, domains, optimality (the thesis's printed numbers:
tests/test_gains_thesis.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mmpc.control.gains import (
    COSTS,
    Gains,
    Horizon,
    SecondOrder,
    gains_from_horizon,
    gains_from_natural,
    horizon_from_gains,
    horizon_from_natural,
    lq_gains,
    lq_gains_care,
    natural_from_gains,
    settling_time_estimate,
)
from mmpc.errors import ParameterError

SQRT2 = math.sqrt(2.0)
ZETA_B = 1.0 / SQRT2  # boundary damping: rho = 0 for both costs
ZETA_CH2 = 0.999 / SQRT2  # sect. 2.6.2 / 3.4.2 choice
A = np.array([[0.0, 1.0], [0.0, 0.0]])
B = np.array([[0.0], [1.0]])

fast = settings(max_examples=150, deadline=None, derandomize=True, database=None)

h_st = st.floats(1e-3, 10.0)
ratio_st = st.one_of(st.just(0.0), st.floats(0.0, 100.0))  # rho / h^2 (velocity) or rho / h^3 (effort)
omega_st = st.floats(1e-2, 1e3)
zeta_vel_st = st.one_of(st.just(ZETA_B), st.just(SQRT2 / 2.0), st.floats(ZETA_B, 50.0))
zeta_eff_st = st.one_of(st.just(ZETA_B), st.just(SQRT2 / 2.0), st.floats(1e-6, ZETA_B))


def _rho(h: float, ratio: float, cost: str) -> float:
    return ratio * h**2 if cost == "velocity" else ratio * h**3


def truncated(x: float, decimals: int) -> float:
    """The thesis prints most numbers truncated, not rounded (e.g. h = 0.1768 -> 0.17)."""
    return math.floor(x * 10**decimals + 1e-9) / 10**decimals


def step_error(tau: np.ndarray, zeta: float) -> np.ndarray:
    """Unit-step error 1 - y of omega0^2/(p^2 + 2 zeta omega0 p + omega0^2) at normalized time tau = omega0 t."""
    wd = math.sqrt(1.0 - zeta**2)
    return np.exp(-zeta * tau) * (np.cos(wd * tau) + zeta / wd * np.sin(wd * tau))


def riccati_residual(P: np.ndarray, Q: np.ndarray, R: float) -> np.ndarray:
    return A.T @ P + P @ A - P @ B @ B.T @ P / R + Q


# ---------------------------------------------------------------------------------------------- round trips


@fast
@given(h=h_st, ratio=ratio_st, cost=st.sampled_from(COSTS))
def test_horizon_gains_roundtrip(h, ratio, cost):
    rho = _rho(h, ratio, cost)
    g = gains_from_horizon(h, rho, cost)
    assert g.kp > 0 and g.kd > 0
    back = horizon_from_gains(g.kp, g.kd, cost)
    assert back.h == pytest.approx(h, rel=1e-7)
    # velocity: rho has a square-root sensitivity at the boundary, so compare it on the scale of h^2 + 4 rho
    scale = h**2 + 4 * rho if cost == "velocity" else h**3 + 4 * rho
    assert back.rho == pytest.approx(rho, rel=1e-7, abs=1e-7 * scale)
    assert back.rho >= 0.0


@fast
@given(omega0=omega_st, zeta=zeta_vel_st)
def test_natural_horizon_roundtrip_velocity(omega0, zeta):
    _natural_roundtrip(omega0, zeta, "velocity")


@fast
@given(omega0=omega_st, zeta=zeta_eff_st)
def test_natural_horizon_roundtrip_effort(omega0, zeta):
    _natural_roundtrip(omega0, zeta, "effort")


def _natural_roundtrip(omega0: float, zeta: float, cost: str) -> None:
    hz = horizon_from_natural(omega0, zeta, cost)
    assert hz.h > 0 and hz.rho >= 0
    g = gains_from_horizon(hz.h, hz.rho, cost)
    assert g.kp == pytest.approx(omega0**2, rel=1e-9)
    assert g.kd == pytest.approx(2 * zeta * omega0, rel=1e-9)
    nat = natural_from_gains(*g)
    assert nat.omega0 == pytest.approx(omega0, rel=1e-9)
    assert nat.zeta == pytest.approx(zeta, rel=1e-9)
    via_gains = horizon_from_gains(*gains_from_natural(omega0, zeta), cost)
    assert via_gains.h == pytest.approx(hz.h, rel=1e-7)
    assert via_gains.rho == pytest.approx(hz.rho, rel=1e-6, abs=1e-7 * hz.h**2)


@fast
@given(omega0=omega_st, zeta=st.floats(0.0, 50.0))
def test_natural_gains_roundtrip(omega0, zeta):
    g = gains_from_natural(omega0, zeta)
    nat = natural_from_gains(g.kp, g.kd)
    assert nat.omega0 == pytest.approx(omega0, rel=1e-12)
    assert nat.zeta == pytest.approx(zeta, rel=1e-12, abs=1e-300)
    assert gains_from_natural(*nat) == pytest.approx(g, rel=1e-12)


@fast
@given(omega0=omega_st, zeta=st.floats(ZETA_B * (1 + 1e-9), 50.0))
def test_velocity_root_with_rho_nonnegative_is_unique(omega0, zeta):
    """x^2 - 4 zeta x + 2 = 0 (x = omega0 h): roots multiply to 2, only the smaller one has rho >= 0."""
    hz = horizon_from_natural(omega0, zeta, "velocity")
    other = 2.0 / (omega0**2 * hz.h)  # x_other = 2 / x
    assert (omega0 * other) ** 2 - 4 * zeta * omega0 * other + 2 == pytest.approx(0.0, abs=1e-6 * (omega0 * other) ** 2)
    assert (2 - (omega0 * other) ** 2) / (4 * omega0**2) < 0 <= hz.rho


@fast
@given(
    h=h_st,
    ratio=ratio_st,
    cost=st.sampled_from(COSTS),
    q=st.floats(-3.0, 3.0),
    v=st.floats(-3.0, 3.0),
    q_ref=st.floats(-3.0, 3.0),
)
def test_gains_minimize_the_predicted_cost(h, ratio, cost, q, v, q_ref):
    """a_cmd = kp (q_ref - q) - kd v is the minimizer of eq. 2.34 / 2.81 under the prediction model eq. 2.33."""
    rho = _rho(h, ratio, cost)

    def cost_of(a: float) -> float:
        e = q_ref - (q + v * h + 0.5 * a * h * h)
        if cost == "velocity":
            return e * e + rho * (v + a * h) ** 2
        return e * e + rho * h * a * a

    # J is an exact quadratic in a: recover its minimizer from three samples on the scale of a (1/h^2)
    s = 1.0 / (h * h)
    j0, jp, jm = cost_of(0.0), cost_of(s), cost_of(-s)
    a_star = -s * (jp - jm) / 2.0 / (jp + jm - 2 * j0)
    g = gains_from_horizon(h, rho, cost)
    a_law = g.kp * (q_ref - q) - g.kd * v
    assert a_law == pytest.approx(a_star, rel=1e-6, abs=1e-6 * (1 + abs(a_star)))


def test_types_numpy_in_python_out():
    g = gains_from_horizon(np.float32(0.2), np.float64(0.01), "velocity")
    assert isinstance(g, Gains) and all(type(x) is float for x in g)
    hz = horizon_from_natural(np.float64(3.0), np.float64(0.6), "effort")
    assert isinstance(hz, Horizon) and all(type(x) is float for x in hz)
    nat = natural_from_gains(np.int64(4), np.float64(2.0))
    assert isinstance(nat, SecondOrder) and all(type(x) is float for x in nat)
    assert all(type(x) is float for x in lq_gains(np.float64(1.0), 0, np.float64(0.01)))
    assert all(type(x) is float for x in lq_gains_care(np.eye(2), np.float64(0.5)))
    assert type(settling_time_estimate(np.float64(2.0), np.float64(0.5))) is float
    with pytest.raises(AttributeError):
        g.kp = 1.0  # type: ignore[misc]


def test_boundary_zeta_gives_rho_exactly_zero():
    for zeta in (ZETA_B, SQRT2 / 2.0):  # they differ by one ulp; both are the boundary
        for cost in COSTS:
            hz = horizon_from_natural(4.0, zeta, cost)
            assert hz.rho == 0.0
            assert hz.h == pytest.approx(SQRT2 / 4.0, rel=1e-15)
    assert horizon_from_gains(16.0, 4 * SQRT2, "velocity").rho == 0.0
    assert horizon_from_gains(16.0, 4 * SQRT2, "effort").rho == 0.0


# ------------------------------------------------------------------------------------------------ invalid input

NAN, INF = float("nan"), float("inf")
INVALID = [
    (gains_from_horizon, (0.0, 0.1, "velocity"), "h"),
    (gains_from_horizon, (-1.0, 0.1, "effort"), "h"),
    (gains_from_horizon, (NAN, 0.1, "effort"), "h"),
    (gains_from_horizon, (INF, 0.1, "effort"), "h"),
    (gains_from_horizon, (0.1, -1e-9, "velocity"), "rho"),
    (gains_from_horizon, (0.1, NAN, "velocity"), "rho"),
    (gains_from_horizon, (0.1, 0.1, "speed"), "cost"),
    (gains_from_horizon, (0.1, 0.1, None), "cost"),
    (gains_from_horizon, ("0.1", 0.1, "effort"), "h"),
    (gains_from_horizon, (True, 0.1, "effort"), "h"),
    (horizon_from_natural, (0.0, 0.8, "velocity"), "omega0"),
    (horizon_from_natural, (-2.0, 0.8, "velocity"), "omega0"),
    (horizon_from_natural, (INF, 0.8, "velocity"), "omega0"),
    (horizon_from_natural, (2.0, 0.7, "velocity"), "zeta"),
    (horizon_from_natural, (2.0, ZETA_B * (1 - 1e-9), "velocity"), "zeta"),
    (horizon_from_natural, (2.0, -1.0, "velocity"), "zeta"),
    (horizon_from_natural, (2.0, 0.0, "effort"), "zeta"),
    (horizon_from_natural, (2.0, -0.1, "effort"), "zeta"),
    (horizon_from_natural, (2.0, 0.71, "effort"), "zeta"),
    (horizon_from_natural, (2.0, ZETA_B * (1 + 1e-9), "effort"), "zeta"),
    (horizon_from_natural, (2.0, NAN, "effort"), "zeta"),
    (horizon_from_natural, (2.0, 0.5, "Effort"), "cost"),
    (horizon_from_gains, (0.0, 1.0, "effort"), "kp"),
    (horizon_from_gains, (-1.0, 1.0, "effort"), "kp"),
    (horizon_from_gains, (1.0, 0.0, "effort"), "kd"),
    (horizon_from_gains, (1.0, 0.0, "velocity"), "kd"),
    (horizon_from_gains, (1.0, NAN, "velocity"), "kd"),
    (horizon_from_gains, (21.0, 6.0, "velocity"), "kd"),  # kd^2 = 36 < 2 kp = 42
    (horizon_from_gains, (21.0, 9.0, "effort"), "kd"),  # Table 4.1 gains: kd^2 = 81 > 42
    (horizon_from_gains, (21.0, 9.0, "mpc"), "cost"),
    (natural_from_gains, (0.0, 1.0), "kp"),
    (natural_from_gains, (1.0, -1.0), "kd"),
    (natural_from_gains, (INF, 1.0), "kp"),
    (gains_from_natural, (0.0, 0.5), "omega0"),
    (gains_from_natural, (1.0, -0.5), "zeta"),
    (gains_from_natural, (1.0, NAN), "zeta"),
    (lq_gains, (0.0, 1.0, 1.0), "q_pos"),
    (lq_gains, (1.0, -1.0, 1.0), "q_vel"),
    (lq_gains, (1.0, 1.0, 0.0), "r"),
    (lq_gains, (1.0, 1.0, INF), "r"),
    (lq_gains_care, (np.eye(3), 1.0), "Q"),
    (lq_gains_care, (np.array([[1.0, 0.5], [0.0, 1.0]]), 1.0), "Q"),
    (lq_gains_care, (np.array([[1.0, 2.0], [2.0, 1.0]]), 1.0), "Q"),
    (lq_gains_care, (np.diag([0.0, 1.0]), 1.0), "Q[0, 0]"),
    (lq_gains_care, (np.array([[1.0, NAN], [NAN, 1.0]]), 1.0), "Q"),
    (lq_gains_care, (np.eye(2), 0.0), "R"),
    (lq_gains_care, (np.eye(2), np.ones(2)), "R"),
    (settling_time_estimate, (0.0, 0.5), "omega0"),
    (settling_time_estimate, (1.0, 1.0), "zeta"),
    (settling_time_estimate, (1.0, 0.0), "zeta"),
    (settling_time_estimate, (1.0, 0.5, 0.0), "band"),
    (settling_time_estimate, (1.0, 0.5, 1.5), "band"),
]


@pytest.mark.parametrize(("fn", "args", "name"), INVALID, ids=lambda x: getattr(x, "__name__", None))
def test_invalid_input_raises_parameter_error(fn, args, name):
    with pytest.raises(ParameterError) as info:
        fn(*args)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(name)
    assert isinstance(info.value, ValueError)  # ParameterError is also a ValueError


@fast
@given(omega0=omega_st, zeta=st.floats(1e-6, ZETA_B * (1 - 1e-9)))
def test_velocity_rejects_every_zeta_below_boundary(omega0, zeta):
    with pytest.raises(ParameterError, match="zeta"):
        horizon_from_natural(omega0, zeta, "velocity")


@fast
@given(omega0=omega_st, zeta=st.floats(ZETA_B * (1 + 1e-9), 50.0))
def test_effort_rejects_every_zeta_above_boundary(omega0, zeta):
    with pytest.raises(ParameterError, match="zeta"):
        horizon_from_natural(omega0, zeta, "effort")
    with pytest.raises(ParameterError, match="kd"):
        horizon_from_gains(*gains_from_natural(omega0, zeta), "effort")


# ---------------------------------------------------------------------------------------------------- LQ


@fast
@given(q_pos=st.floats(1e-3, 1e3), q_vel=st.one_of(st.just(0.0), st.floats(0.0, 1e3)), r=st.floats(1e-4, 1e2))
def test_lq_closed_form_equals_care(q_pos, q_vel, r):
    closed = lq_gains(q_pos, q_vel, r)
    care = lq_gains_care(np.diag([q_pos, q_vel]), r)
    assert closed == pytest.approx(care, rel=1e-6)
    # the closed loop z' = (A - B K) z is asymptotically stable, with zeta >= 1/sqrt(2)
    eig = np.linalg.eigvals(A - B @ np.array([[closed.kp, closed.kd]]))
    assert np.all(eig.real < 0)
    assert natural_from_gains(*closed).zeta >= ZETA_B * (1 - 1e-12)


def test_lq_care_with_cross_term_is_stable():
    rng = np.random.default_rng(7)
    for _ in range(20):
        L = rng.normal(size=(2, 2))
        Q = L @ L.T + np.diag([0.1, 0.0])
        g = lq_gains_care(Q, float(rng.uniform(0.01, 10.0)))
        assert np.all(np.linalg.eigvals(A - B @ np.array([[g.kp, g.kd]])).real < 0)
