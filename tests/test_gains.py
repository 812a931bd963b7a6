"""Gain maps of the predictive and LQ laws: round trips, domains, optimality, and the thesis's printed numbers.

Each ``test_thesis_*`` / ``test_eq_*`` / ``test_table_*`` test is cited by an entry of docs/errata.md.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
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


# ----------------------------------------------------------------------------------- thesis numbers, chapter 2


def test_thesis_sect_2_3_3_gains_omega0_4():
    """zeta = sqrt(2)/2, omega0 = 4: h = 0.35 (Table 2.2), k1 = 15.99, k2 = 5.65 (sect. 2.3.3): right, truncated."""
    hz = horizon_from_natural(4.0, SQRT2 / 2, "velocity")
    g = gains_from_horizon(*hz, "velocity")
    assert truncated(hz.h, 2) == 0.35
    assert g.kp == pytest.approx(16.0, rel=1e-12) and g.kd == pytest.approx(4 * SQRT2, rel=1e-12)
    # the printed 15.99 is 16 - 6e-7 truncated: the thesis's round-off rho = 1.14e-9 (Table 2.2) in eq. 2.38
    g_printed_rho = gains_from_horizon(hz.h, 1.14e-9, "velocity")
    assert truncated(g_printed_rho.kp, 2) == 15.99 and truncated(g_printed_rho.kd, 2) == 5.65


def test_table_2_2_horizons_and_rho():
    """Table 2.2 h column is right (truncated); its rho column is root-finder round-off: the exact rho is 0."""
    printed = {1.0: (1.41, 1.82e-8), 4.0: (0.35, 1.14e-9), 8.0: (0.17, 2.85e-10), 9.0: (0.15, 1.66e-10)}
    for omega0, (h_printed, rho_printed) in printed.items():
        hz = horizon_from_natural(omega0, SQRT2 / 2, "velocity")
        assert truncated(hz.h, 2) == h_printed
        assert hz.rho == 0.0
        # printed rho * omega0^2 ~ 1e-8 ~ sqrt(eps): the error of a numerical root of a double root
        assert 0 < rho_printed * omega0**2 < 2 * math.sqrt(np.finfo(float).eps)
        roots = np.roots([omega0**2, -4 * (SQRT2 / 2) * omega0, 2.0])
        rho_numeric = (2 - (omega0 * roots.real) ** 2) / (4 * omega0**2)
        assert np.all(np.abs(rho_numeric) * omega0**2 < 2 * math.sqrt(np.finfo(float).eps))


def test_eq_2_42_printed_is_wrong():
    """omega0^2 = 2/(h^2 + 4 rho), not 2/(2 h^2 + 4 rho); eq. 2.43 follows from the corrected form."""
    h, rho = 0.1961, 0.0312
    g = gains_from_horizon(h, rho, "velocity")
    assert g.kp == pytest.approx(2 / (h**2 + 4 * rho), rel=1e-12)
    assert abs(g.kp - 2 / (2 * h**2 + 4 * rho)) > 1.0
    omega0 = math.sqrt(g.kp)
    assert rho == pytest.approx((2 - (omega0 * h) ** 2) / (4 * omega0**2), rel=1e-12)  # eq. 2.43 is right


def test_eq_2_44_printed_is_wrong():
    """(omega0 h)^2 - 4 zeta omega0 h + 2 = 0, not omega0^2 - 4 zeta omega0 h + 2 = 0 (not even dimensionless)."""
    zeta = SQRT2 / 2
    for omega0, h_table in ((1.0, 1.41), (4.0, 0.35), (8.0, 0.17), (9.0, 0.15)):
        h_printed_eq = (omega0**2 + 2) / (4 * zeta * omega0)  # the printed equation is linear in h
        assert abs(h_printed_eq - h_table) > 0.1
        h = horizon_from_natural(omega0, zeta, "velocity").h
        assert (omega0 * h) ** 2 - 4 * zeta * omega0 * h + 2 == pytest.approx(0.0, abs=1e-12)
    # time-unit change (s -> ms): the corrected residual is invariant, the printed one is not
    omega0, h = 3.5, horizon_from_natural(3.5, 0.9, "velocity").h
    for c in (1.0, 1000.0):
        assert (omega0 / c * h * c) ** 2 - 4 * 0.9 * omega0 * h + 2 == pytest.approx(0.0, abs=1e-12)
    printed_s = omega0**2 - 4 * 0.9 * omega0 * h + 2
    printed_ms = (omega0 / 1000) ** 2 - 4 * 0.9 * omega0 * h + 2
    assert abs(printed_s - printed_ms) > 10


def test_eq_2_36_and_2_83_expansions_are_right():
    rng = np.random.default_rng(0)
    for th, thd, th_ref, a, h, rho in rng.uniform(-2, 2, size=(50, 6)):
        h, rho = abs(h) + 0.01, abs(rho)
        e = th_ref - (th + thd * h + 0.5 * a * h * h)
        j_vel = e * e + rho * (thd + a * h) ** 2
        j_236 = (
            (rho * h**2 + 0.25 * h**4) * a**2
            + (th * h**2 - th_ref * h**2 + thd * h**3 + 2 * rho * h * thd) * a
            + th_ref**2
            + th**2
            - 2 * th_ref * thd * h
            - 2 * th_ref * th
            + 2 * thd * th * h
            + thd**2 * h**2
            + rho * thd**2
        )
        assert j_236 == pytest.approx(j_vel, rel=1e-9, abs=1e-9)
        d = th_ref - th - thd * h
        j_283 = (0.25 * h**4 + rho * h) * a**2 - d * h**2 * a + d**2
        assert j_283 == pytest.approx(e * e + rho * h * a * a, rel=1e-9, abs=1e-9)


def test_thesis_sect_2_4_2_mpc_gains():
    """h = 0.1961, rho = 0.0312 -> k1 = 12.25, k2 = 6.30 (right); they are omega0 = 3.5, zeta = 0.9."""
    g = gains_from_horizon(0.1961, 0.0312, "velocity")
    assert g.kp == pytest.approx(12.25, abs=0.005) and g.kd == pytest.approx(6.30, abs=0.005)
    nat = natural_from_gains(*g)
    assert nat.omega0 == pytest.approx(3.5, abs=1e-3) and nat.zeta == pytest.approx(0.9, abs=1e-3)
    hz = horizon_from_natural(3.5, 0.9, "velocity")
    assert hz.h == pytest.approx(0.1961, abs=5e-5) and hz.rho == pytest.approx(0.0312, abs=5e-5)


def test_thesis_lq_gains_are_for_q_vel_zero():
    """Sect. 2.4.2 prints LQ k1 = 12.24, k2 = 4.94 at R = 1/150: that is Q = diag(1, 0), not the stated Q = I."""
    r = 1 / 150
    g = lq_gains(1.0, 0.0, r)
    assert truncated(g.kp, 2) == 12.24 and truncated(g.kd, 2) == 4.94
    # eq. 2.53's formulas k1 = R^-1 sqrt(R), k2 = R^-1 sqrt(2 R sqrt(R)) are this case
    assert g == pytest.approx((math.sqrt(r) / r, math.sqrt(2 * r * math.sqrt(r)) / r), rel=1e-12)
    g_identity = lq_gains(1.0, 1.0, r)
    assert g_identity.kd == pytest.approx(13.21, abs=0.01)
    assert g_identity == pytest.approx(lq_gains_care(np.eye(2), r), rel=1e-9)


def test_eq_2_52_riccati_solution():
    """Eq. 2.52's P fails the Riccati equation (2.51) unless R = 1; the corrected P is the CARE solution."""
    for r in (1 / 100, 1 / 150, 1 / 200, 2.0):
        q = np.diag([1.0, 0.0])
        printed = np.array([[SQRT2 * math.sqrt(r), math.sqrt(r)], [math.sqrt(r), math.sqrt(2 * r) * math.sqrt(r)]])
        corrected = np.array([[SQRT2 * r**0.25, math.sqrt(r)], [math.sqrt(r), SQRT2 * r**0.75]])
        assert np.abs(riccati_residual(printed, q, r)).max() > 0.1
        assert np.abs(riccati_residual(corrected, q, r)).max() < 1e-12
        np.testing.assert_allclose(corrected, scipy.linalg.solve_continuous_are(A, B, q, np.array([[r]])), rtol=1e-9)
        # Q = I as stated gives yet another P
        assert np.abs(riccati_residual(corrected, np.eye(2), r)).max() == pytest.approx(1.0)


def test_table_2_2_2_3_all_columns_have_zeta_1_over_sqrt2():
    """Why every column of Tables 2.2/2.3 has the same overshoot: rho = 0 and q_vel = 0 both force zeta = 1/sqrt(2).

    With Q = I (as stated) the LQ damping would change with R, and so would the overshoot.
    """
    for omega0 in (1.0, 4.0, 8.0, 9.0):
        hz = horizon_from_natural(omega0, SQRT2 / 2, "velocity")
        assert natural_from_gains(*gains_from_horizon(*hz, "velocity")).zeta == pytest.approx(ZETA_B, rel=1e-12)
    zetas_identity = []
    for r in (1.0, 1 / 100, 1 / 150, 1 / 200):
        assert natural_from_gains(*lq_gains(1.0, 0.0, r)).zeta == pytest.approx(ZETA_B, rel=1e-12)
        zetas_identity.append(natural_from_gains(*lq_gains(1.0, 1.0, r)).zeta)
    assert max(zetas_identity) - min(zetas_identity) > 0.3


def test_lq_r1_is_mpc_omega0_1():
    """Table 2.3 R = 1 and Table 2.2 omega0 = 1 are the same closed loop (kp = 1, kd = sqrt(2))."""
    mpc = gains_from_horizon(*horizon_from_natural(1.0, SQRT2 / 2, "velocity"), "velocity")
    assert mpc == pytest.approx(lq_gains(1.0, 0.0, 1.0), rel=1e-12)
    assert mpc == pytest.approx((1.0, SQRT2), rel=1e-12)


def test_thesis_sect_2_6_3_numbers():
    """omega0 = 2.79, zeta = 0.999/sqrt(2): h = 0.5064, rho = 6.5021e-5, alpha1 = 7.78, alpha2 = 3.94: all right."""
    hz = horizon_from_natural(2.79, ZETA_CH2, "effort")
    assert hz.h == pytest.approx(0.5064, abs=5e-5)
    assert hz.rho == pytest.approx(6.5021e-5, abs=5e-9)
    g = gains_from_horizon(*hz, "effort")
    assert g.kp == pytest.approx(7.78, abs=0.005) and g.kd == pytest.approx(3.94, abs=0.005)
    assert gains_from_horizon(0.5064, 6.5021e-5, "effort") == pytest.approx((7.78, 3.94), abs=0.005)


def test_eq_2_94_lower_bound():
    """T(+-5%) <= 1.7 s by eq. 2.93 needs omega0 >= 2.7825, not 2.7 (2.79 is fine); ch. 3's 4.8 is conservative."""
    assert settling_time_estimate(2.79, ZETA_CH2) <= 1.7
    assert settling_time_estimate(2.7, ZETA_CH2) > 1.75
    assert settling_time_estimate(2.78, ZETA_CH2) > 1.7 > settling_time_estimate(2.7826, ZETA_CH2)
    assert settling_time_estimate(4.8, ZETA_CH2) <= 1.0 < settling_time_estimate(4.73, ZETA_CH2)


@fast
@given(zeta=st.floats(0.05, 0.95), band=st.floats(0.005, 0.2))
def test_settling_estimate_bounds_the_true_settling_time(zeta, band):
    """Eq. 2.93 is the envelope time: after it the unit-step error stays inside +-band."""
    tau_est = settling_time_estimate(1.0, zeta, band)
    tau = np.linspace(tau_est, tau_est + 60.0, 4001)
    assert np.all(np.abs(step_error(tau, zeta)) <= band * (1 + 1e-9))
    assert settling_time_estimate(5.0, zeta, band) == pytest.approx(tau_est / 5.0, rel=1e-12)


# ----------------------------------------------------------------------------------- thesis numbers, chapter 3-4


def test_thesis_sect_3_4_3_gains():
    """omega0 = 9: h = 0.157 and rho = 1.9e-6 are right; k1 = 72.26, k2 = 12 are not (81, 12.72).

    k1 = 72.26, k2 = 12.01 are what omega0 = 8.5 gives with h, rho rounded to (0.1662, 2.3e-6).
    """
    hz = horizon_from_natural(9.0, ZETA_CH2, "effort")
    assert hz.h == pytest.approx(0.157, abs=5e-4) and hz.rho == pytest.approx(1.9e-6, abs=5e-8)
    g = gains_from_horizon(*hz, "effort")
    assert g.kp == pytest.approx(81.0, rel=1e-12) and g.kd == pytest.approx(12.715, abs=1e-3)
    assert abs(g.kp - 72.26) > 8 and abs(g.kd - 12.0) > 0.7
    assert gains_from_horizon(0.157, 1.9e-6, "effort") == pytest.approx((81.0, 12.71), abs=0.03)
    hz85 = horizon_from_natural(8.5, ZETA_CH2, "effort")
    assert hz85.h == pytest.approx(0.1662, abs=5e-5) and hz85.rho == pytest.approx(2.3e-6, abs=5e-9)
    assert gains_from_horizon(0.1662, 2.3e-6, "effort") == pytest.approx((72.26, 12.01), abs=0.005)


def test_table_4_2_from_table_4_1():
    """Table 4.2's (h, rho) are the velocity-cost inverse of Table 4.1's (kp, kd), truncated to 4 decimals."""
    table = {(21, 9): (0.1311, 0.0195), (25, 10): (0.1171, 0.0165), (17, 7): (0.1839, 0.0209)}
    for (kp, kd), (h_printed, rho_printed) in table.items():
        hz = horizon_from_gains(kp, kd, "velocity")
        assert truncated(hz.h, 4) == h_printed and truncated(hz.rho, 4) == rho_printed
        assert gains_from_horizon(*hz, "velocity") == pytest.approx((kp, kd), rel=1e-12)


def test_eq_4_11_sign():
    """Eq. 4.11's second line must read k2(h^3 + 4 rho h) - 2h^2 - 4 rho = 0: Table 4.2 satisfies that, not +4 rho."""
    for kp, kd in ((21, 9), (25, 10), (17, 7)):
        h, rho = horizon_from_gains(kp, kd, "velocity")
        assert kp * (h**2 + 4 * rho) - 2 == pytest.approx(0.0, abs=1e-12)
        assert kd * (h**3 + 4 * rho * h) - 2 * h**2 - 4 * rho == pytest.approx(0.0, abs=1e-12)
        assert abs(kd * (h**3 + 4 * rho * h) - 2 * h**2 + 4 * rho) > 0.1
        # printed sign: with 4 rho = 2/kp - h^2 it becomes 3 kp h^2 - 2 kd h - 2 = 0, whose only positive root
        # h = (kd + sqrt(kd^2 + 6 kp)) / (3 kp) gives rho < 0: the printed system has no admissible solution
        h_p = (kd + math.sqrt(kd**2 + 6 * kp)) / (3 * kp)
        assert kd * (h_p**3 + (2 / kp - h_p**2) * h_p) - 2 * h_p**2 + (2 / kp - h_p**2) == pytest.approx(0, abs=1e-12)
        assert (2 / kp - h_p**2) / 4 < 0


def test_thesis_sect_4_5_ddmr_gains_use_velocity_cost():
    """h = 0.1483, rho = 1e-4 -> kp = 89.31, kd = 13.36 is eq. 2.38 (velocity); the DDMR's eq. 3.43 gives 81, 12.01."""
    g = gains_from_horizon(0.1483, 1e-4, "velocity")
    assert truncated(g.kp, 2) == 89.31 and truncated(g.kd, 2) == 13.36
    assert gains_from_horizon(0.1483, 1e-4, "effort") == pytest.approx((81.00, 12.01), abs=0.01)


def test_eq_3_42_expansion_typo():
    """Eq. 3.42 prints + v1 h^3 x_cd; the expansion of eq. 3.41 has + v1 h^3 xdot_c."""
    rng = np.random.default_rng(1)
    for x, xd, x_ref, a, h, rho in rng.uniform(-2, 2, size=(50, 6)):
        h, rho = abs(h) + 0.01, abs(rho)
        j = (x_ref - (x + xd * h + 0.5 * a * h * h)) ** 2 + rho * h * a * a

        def j_342(third: float, x=x, xd=xd, x_ref=x_ref, a=a, h=h, rho=rho) -> float:
            return (
                x_ref**2
                - x_ref * a * h**2
                - 2 * h * x_ref * xd
                - 2 * x_ref * x
                + 0.25 * a**2 * h**4
                + a * h**3 * third
                + a * h**2 * x
                + xd**2 * h**2
                + 2 * h * xd * x
                + x**2
                + rho * h * a**2
            )

        assert j_342(xd) == pytest.approx(j, rel=1e-9, abs=1e-9)
        if abs(a * h**3 * (x_ref - xd)) > 1e-3:
            assert j_342(x_ref) != pytest.approx(j, rel=1e-6, abs=1e-6)


# ---------------------------------------------------------------------- Tables 2.2 / 2.3 metric definitions


def test_table_2_2_2_3_settling_and_overshoot_are_in_radians():
    """Hypothesis (docs/errata.md): T(+-5%) is the time to stay within 0.05 rad, D(%) = 100 x overshoot in rad.

    The joints move by pi rad with zeta = 1/sqrt(2) in every column, so both metrics have closed forms.
    """
    zeta, step = ZETA_B, math.pi
    tau = np.linspace(0.0, 30.0, 300_001)
    err = step * step_error(tau, zeta)
    tau_settle_rad = tau[np.nonzero(np.abs(err) > 0.05)[0][-1]]  # band 0.05 rad
    tau_settle_rel = tau[np.nonzero(np.abs(err) > 0.05 * step)[0][-1]]  # band 5 % of the step
    assert tau_settle_rad == pytest.approx(6.195, abs=1e-3)
    assert tau_settle_rel == pytest.approx(2.930, abs=1e-3)
    printed_mpc = {1.0: 6.19, 4.0: 1.55, 8.0: 0.77, 9.0: 0.68}
    printed_lq = {1.0: 6.19, 1 / 100: 1.96, 1 / 150: 1.78, 1 / 200: 1.64}
    omegas = list(printed_mpc) + [math.sqrt(lq_gains(1.0, 0.0, r).kp) for r in printed_lq]
    for omega0, t_printed in zip(omegas, [*printed_mpc.values(), *printed_lq.values()], strict=True):
        assert t_printed == pytest.approx(tau_settle_rad / omega0, abs=0.011)
        assert abs(t_printed - tau_settle_rel / omega0) > 0.1
        assert abs(t_printed - settling_time_estimate(omega0, zeta * (1 - 1e-12))) > 0.1  # not eq. 2.93 either
    overshoot_rad = -err.min()
    assert overshoot_rad == pytest.approx(step * math.exp(-math.pi), rel=1e-9)
    assert 100 * overshoot_rad == pytest.approx(13.58, abs=0.005)  # printed 13.58 (13.56 in some columns)
    assert 100 * overshoot_rad / step == pytest.approx(4.32, abs=0.005)  # what "% of the step" would print
