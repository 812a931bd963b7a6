"""`mmpc reproduce chapter2`: the claims of docs/reproduction.md "Chapter 2" that are cheap to check."""

from __future__ import annotations

import importlib
import json
import math

import numpy as np
import pytest

from mmpc.app import reproduce as reproduce_module
from mmpc.app.reports import chapter2 as ch2
from mmpc.app.reports import chapter2_runs as runs
from mmpc.app.reports import chapter2_tables as tables
from mmpc.app.reports import ode45
from mmpc.app.reproduce import reproduce
from mmpc.errors import MmpcError


def test_truncates_to_reads_the_printed_digits():
    assert tables.truncates_to(-120.5045, "-120.50")
    assert tables.truncates_to(108.8577, "108.85")
    assert not tables.truncates_to(108.8577, "108.86")  # the thesis truncates, it does not round
    assert tables.truncates_to(1.1406e-9, "1.14e-9")
    assert not tables.truncates_to(None, "1.0")
    assert not tables.truncates_to(-0.5, "0.5")


def test_simulink_ode45_integrates_an_oscillator():
    """x'' = -x from (1, 0): the emulated solver is a correct integrator (error ~ its tolerance)."""
    t, x = ode45.simulink_ode45(lambda t, x: np.array([x[1], -x[0]]), 10.0, np.array([1.0, 0.0]))
    assert t[-1] == pytest.approx(10.0)
    assert np.all(np.diff(t) > 0) and np.diff(t).max() <= 10.0 / 50 + 1e-12
    assert np.abs(x[:, 0] - np.cos(t)).max() < 1e-4


@pytest.mark.parametrize("omega0", runs.OMEGA0S)
def test_t0_torque_needs_g_10_and_h_with_4_decimals(omega0):
    """τ1(0) = −(2 kp π + 2 g) (M(θ0)·[−π, π] + G(θ0)): only g = 10 with the typed-in h gives the printed τ1min."""
    printed = runs.T22[omega0][2]
    h4 = round(math.sqrt(2) / omega0, 4)
    assert tables.truncates_to(-(2 * math.pi * 2 / h4**2 + 2 * 10.0), printed)  # g = 10, h with 4 decimals
    assert not tables.truncates_to(-(2 * math.pi * omega0**2 + 2 * 9.81), printed)  # mmpc's g and exact h
    run = runs.run_closed_loop(runs.mpc_spec(omega0, thesis=True, duration=0.01), runs.G_THESIS)
    assert run.tau[0, 0] == pytest.approx(-(2 * run.kp * math.pi + 2 * runs.G_THESIS), abs=1e-9)
    assert tables.truncates_to(run.tau[0, 0], printed)


def test_thesis_solver_reproduces_every_printed_torque():
    """All 32 torque extrema of Tables 2.2 and 2.3 to the printed digits (g = 10, the solver's output points).

    Fitted, hence no evidence: RelTol/AbsTol (scanned on early-transient τ2 extrema) and R = 1/150's stop time
    (chosen for its τ1min, τ2min, which the common 10 s stop misses: checked below). The other values are the test.
    """
    for table, printed in (("2.2", {w: v[2:6] for w, v in runs.T22.items()}), ("2.3", runs.T23)):
        for column, values in printed.items():
            run = runs.thesis_run(table, column)
            got = runs.step_values(run, "thesis-interp")
            for key, text in zip(runs.TORQUES, values[:4], strict=True):
                assert tables.truncates_to(got[key], text), (table, column, key, got[key], text)
    common_stop = runs.run_thesis_solver(runs.lq_spec(1 / 150, swapped=True), runs.G_THESIS, runs.STOP)
    common = runs.step_values(common_stop, "thesis")
    printed = dict(zip(runs.TORQUES, runs.T23[1 / 150][:4], strict=True))
    assert [k for k in runs.TORQUES if not tables.truncates_to(common[k], printed[k])] == ["tau1_min", "tau2_min"]


def test_dense_runs_do_not_reproduce_the_interior_extrema():
    """The same constants on a 1 ms grid: τ(0) still matches, but the interior extrema are larger in magnitude."""
    run = runs.thesis_run("2.2", 4.0, solver=False)
    got = runs.step_values(run, "thesis")
    assert tables.truncates_to(got["tau1_min"], "-120.50")
    assert got["tau1_max"] > 53.67 and got["tau2_min"] < -28.54 and got["tau2_max"] > 19.24


def test_settling_in_radians_interpolated_reproduces_seven_of_eight():
    """t(±5 %) is the last exit from ±0.05 rad, interpolated between output points; R = 1/150 is 0.01 s off."""
    misses = []
    for table, printed in (
        ("2.2", {w: v[6] for w, v in runs.T22.items()}),
        ("2.3", {r: v[4] for r, v in runs.T23.items()}),
    ):
        for column, text in printed.items():
            got = runs.step_values(runs.thesis_run(table, column), "thesis-interp")
            if not (tables.truncates_to(got["t1"], text) and tables.truncates_to(got["t2"], text)):
                misses.append((table, column))
    assert misses == [("2.3", 1 / 150)]


def test_settling_at_omega0_4_in_each_definition():
    """ω0 = 4: 1.55 s is the ±0.05 rad band (1.5512 s on the solver's points), not ±5 % of the step (0.73 s)."""
    got = runs.step_values(runs.thesis_run("2.2", 4.0), "thesis-interp")
    assert tables.truncates_to(got["t1"], "1.55") and tables.truncates_to(got["t2"], "1.55")
    ours = runs.run_closed_loop(runs.mpc_spec(4.0, duration=3.0))
    thesis_def, mmpc_def = runs.step_values(ours, "thesis"), runs.step_values(ours, "mmpc")
    assert thesis_def["t1"] == pytest.approx(1.55, abs=0.005)
    assert mmpc_def["t1"] == pytest.approx(0.732, abs=0.002)
    assert thesis_def["D1"] == pytest.approx(100 * math.pi * math.exp(-math.pi), abs=0.05)  # rad x 100
    assert mmpc_def["D1"] == pytest.approx(100 * math.exp(-math.pi), abs=0.02)  # % of the step


def test_rho_is_root_finder_round_off():
    """Printed ρ: numpy.roots of (ω0h)² − 4ζ(ω0h) + 2 at ω0 = 1, 4, 8; of the polynomial in h at ω0 = 1, 9."""
    for omega0, (_, rho, *_rest) in runs.T22.items():
        in_x = tables.truncates_to(tables.roots_rho(omega0, True), rho)
        in_h = tables.truncates_to(tables.roots_rho(omega0, False), rho)
        assert (in_x, in_h) == {1.0: (True, True), 4.0: (True, False), 8.0: (True, False), 9.0: (False, True)}[omega0]


def test_swapped_lq_torques_are_the_negatives():
    """θ_d = −θ(0), M even and C, G odd in θ (eq. 2.27): exchanging start and goal negates τ exactly."""
    a = runs.run_closed_loop(runs.lq_spec(1 / 100, duration=2.0))
    b = runs.run_closed_loop(runs.lq_spec(1 / 100, swapped=True, duration=2.0))
    np.testing.assert_allclose(b.tau, -a.tau, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.q, -a.q, rtol=0, atol=1e-12)


def test_comparison_2_4_2_claims():
    table = tables.comparison_2_4_2()
    assert all(ok for _, ok in table.checks), table.checks
    values = {b.label: {r.quantity: r.values[0] for r in b.rows} for b in table.blocks}
    mpc, lq = values["MPC h=0.1961 rho=0.0312"], values["LQ R=1/150"]
    assert mpc["max_abs_tau_g10"] == pytest.approx(96.97, abs=0.01)
    assert lq["max_abs_tau_g10"] == pytest.approx(96.95, abs=0.01)
    assert mpc["energy"] < 0.9 * lq["energy"]


def test_three_dof_claims():
    checks = dict(tables.three_dof_2_6_4().checks)
    assert checks["settling <= 1.7 s, band 5 % of the step"]
    assert not checks["settling <= 1.7 s, band 0.05 rad (Tables 2.2/2.3)"]
    assert checks["|tau| <= 100 N m"]


def test_chapter2_report_on_reduced_columns():
    text = ch2.chapter2_report(False, omega0s=(4.0,), rs=(1 / 150,), extras=False)
    assert "Table 2.2" in text and "Table 2.3" in text and "-120.5045=" in text
    assert "check: NO" not in text
    data = json.loads(ch2.chapter2_report(True, omega0s=(4.0,), rs=(1 / 150,), extras=False))
    t22 = data["tables"][0]["columns"]["omega0 = 4 rad/s"]
    assert t22["tau1_min"]["thesis"] == -120.5
    assert t22["tau1_min"]["agrees"] == [False, False, True, True]
    assert all(data["tables"][1]["checks"].values())
    with pytest.raises(MmpcError, match="not a column"):
        tables.chapter2_tables(omega0s=(5.0,))


def test_reproduce_dispatch():
    with pytest.raises(MmpcError, match="unknown chapter"):
        reproduce("chapter5", False)
    for chapter, (module, name) in reproduce_module._REPORTS.items():  # every chapter has its report
        assert callable(getattr(importlib.import_module(module), name)), chapter
