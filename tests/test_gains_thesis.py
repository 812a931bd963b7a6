"""The gain maps against the thesis's printed numbers, chapters 2-4.

Each ``test_thesis_*`` / ``test_eq_*`` / ``test_table_*`` test is cited by an entry of docs/errata.md.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given
from hypothesis import strategies as st
from test_gains import SQRT2, ZETA_B, ZETA_CH2, A, B, fast, riccati_residual, step_error, truncated

from mmpc.control.gains import (
    gains_from_horizon,
    horizon_from_gains,
    horizon_from_natural,
    lq_gains,
    lq_gains_care,
    natural_from_gains,
    settling_time_estimate,
)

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
