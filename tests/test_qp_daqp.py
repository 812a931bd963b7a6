"""The DAQP backend of mmpc.control.qp against ProxQP (a second algorithm: proximal augmented Lagrangian vs dual
active set) and against the KKT conditions, on random feasible and infeasible two-sided QPs."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from mmpc.control.qp import SOLVERS, make_solver
from mmpc.errors import ParameterError

pytest.importorskip("daqp")
pytest.importorskip("proxsuite")


def _qp(rng: np.random.Generator, n: int, m: int) -> tuple[np.ndarray, ...]:
    """A strictly convex QP whose rows l <= C x <= u hold at a random point (feasible), some one-sided."""
    A = rng.normal(size=(n, n))
    H = A @ A.T + 0.5 * np.eye(n)
    g = rng.normal(size=n) * 10.0
    C = rng.normal(size=(m, n))
    c = C @ rng.normal(size=n)
    lo = c - rng.uniform(0.0, 0.5, m)
    hi = c + rng.uniform(0.0, 0.5, m)
    lo[rng.random(m) < 0.2] = -np.inf
    hi[rng.random(m) < 0.2] = np.inf
    return H, g, C, lo, hi


def test_daqp_matches_proxqp_and_kkt_on_random_feasible_qps():
    rng = np.random.default_rng(7)
    for trial in range(20):
        n, m = int(rng.integers(2, 30)), int(rng.integers(1, 40))
        H, g, C, lo, hi = _qp(rng, n, m)
        pattern = np.ones((m, n), bool)
        d = make_solver("daqp", H, pattern, shortcut=False).solve(g, C, lo, hi)
        p = make_solver("proxsuite", H, pattern, shortcut=False).solve(g, C, lo, hi)
        assert d.ok and p.ok and d.status == "solved", (trial, d.status, p.status)
        # the same minimiser and multipliers (a strictly convex QP has one minimiser)
        assert d.x == pytest.approx(p.x, abs=1e-4), trial
        assert d.z == pytest.approx(p.z, abs=1e-3 * (1.0 + np.abs(p.z).max())), trial
        # KKT: stationarity, primal feasibility, dual sign and complementarity per bound
        assert np.abs(H @ d.x + g + C.T @ d.z).max() < 1e-8 * (1.0 + np.abs(g).max())
        cx = C @ d.x
        assert np.all(cx >= lo - 1e-6) and np.all(cx <= hi + 1e-6)
        assert np.all(np.abs(cx - hi)[d.z > 1e-9] < 1e-6) and np.all(np.abs(cx - lo)[d.z < -1e-9] < 1e-6)


def test_daqp_reports_infeasible_qps_as_not_ok():
    rng = np.random.default_rng(3)
    for _ in range(10):
        n, m = int(rng.integers(2, 20)), int(rng.integers(2, 20))
        H, g, C, lo, hi = _qp(rng, n, m)
        # row 1 repeats row 0 with a disjoint interval: no x meets both
        C[1] = C[0]
        lo[0], hi[0] = 0.0, 1.0
        lo[1], hi[1] = 2.0, np.inf
        d = make_solver("daqp", H, np.ones((m, n), bool), shortcut=False).solve(g, C, lo, hi)
        p = make_solver("proxsuite", H, np.ones((m, n), bool), shortcut=False).solve(g, C, lo, hi)
        assert not d.ok and d.status == "infeasible"
        assert not p.ok


def test_daqp_warm_start_by_the_active_set():
    rng = np.random.default_rng(11)
    H, g, C, lo, hi = _qp(rng, 24, 30)
    qp = make_solver("daqp", H, np.ones((30, 24), bool), shortcut=False)
    cold = qp.solve(g, C, lo, hi)
    assert cold.ok and cold.iterations > 2
    warm = qp.solve(g, C, lo, hi, cold.x, cold.z)  # the optimal active set: one iteration confirms it
    assert warm.ok and warm.iterations == 1
    assert warm.x == pytest.approx(cold.x, abs=1e-9)
    again = qp.solve(g, C, lo, hi)  # no warm start: the same count as the first cold solve
    assert again.iterations == cold.iterations
    # a perturbed QP warm-started from the old active set: the same answer as a cold solve of it
    g2 = g + rng.normal(size=24) * 0.1
    w2 = qp.solve(g2, C, lo, hi, cold.x, cold.z)
    c2 = make_solver("daqp", H, np.ones((30, 24), bool), shortcut=False).solve(g2, C, lo, hi)
    assert w2.ok and w2.x == pytest.approx(c2.x, abs=1e-8) and w2.iterations < c2.iterations


def test_daqp_not_installed_is_a_one_line_parameter_error(monkeypatch):
    assert "daqp" in SOLVERS
    monkeypatch.setitem(sys.modules, "daqp", None)  # import daqp now raises ImportError
    with pytest.raises(ParameterError, match="'daqp' is not installed") as info:
        make_solver("daqp", np.eye(2), np.ones((1, 2), bool))
    assert "\n" not in str(info.value)


def test_workspace_set_up_at_construction_solves_as_a_fresh_setup() -> None:
    """The workspace is set up in the constructor (on placeholder rows) and every call updates all the data: each
    solve is the one of a workspace set up on that very QP, bit for bit (cold, then warm-started)."""
    import daqp

    rng = np.random.default_rng(11)
    for n, m in ((2, 3), (12, 12), (12, 24)):
        H, g, C, lo, hi = _qp(rng, n, m)
        s = make_solver("daqp", H, np.ones((m, n), bool), shortcut=False)
        sol = s.solve(g, C, lo, hi)
        fresh = daqp.Model()
        fresh.settings = {"primal_tol": 1e-6, "iter_limit": 1000}
        fresh.setup(H, g, np.ascontiguousarray(C), np.minimum(hi, 1e20), np.maximum(lo, -1e20), np.zeros(m, np.intc))
        x, _, flag, info = fresh.solve()
        assert sol.status == "solved" and flag == 1
        np.testing.assert_array_equal(sol.x, x)
        np.testing.assert_array_equal(sol.z, info["lam"])
        g2 = g + 0.1 * rng.normal(size=n)
        warm = s.solve(g2, C, lo, hi, sol.x, sol.z)
        sense = np.where(sol.z < 0, 3, (sol.z != 0).astype(int)).astype(np.intc)
        fresh2 = daqp.Model()
        fresh2.settings = {"primal_tol": 1e-6, "iter_limit": 1000}
        fresh2.setup(H, g2, np.ascontiguousarray(C), np.minimum(hi, 1e20), np.maximum(lo, -1e20), sense)
        x2 = fresh2.solve()[0]
        np.testing.assert_array_equal(warm.x, x2)
