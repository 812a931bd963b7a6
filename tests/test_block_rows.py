"""The bases' MPC constraint rows (mmpc.control.block_rows) against their dense Kronecker construction, and the
constrained MPCs' one check of their horizon options (mmpc.control.condensing.mpc_horizon)."""

from __future__ import annotations

import numpy as np
import pytest

from mmpc.control.block_rows import TORQUE_BACKOFF, fill_torque_rows, rate_rows
from mmpc.control.condensing import default_blocks, mpc_horizon
from mmpc.errors import ParameterError


def test_torque_rows_are_one_copy_of_A_per_block() -> None:
    rng = np.random.default_rng(0)
    nb, m, k = 4, 3, 2
    A, b, tau_max = rng.normal(size=(m, k)), rng.normal(size=m), rng.uniform(1.0, 2.0, m)
    C = np.zeros((nb * m, nb * k))
    lo, hi = np.zeros(nb * m), np.zeros(nb * m)
    fill_torque_rows(C.reshape(nb, m, nb, k), lo, hi, A, b, tau_max)
    np.testing.assert_array_equal(C, np.kron(np.eye(nb), A))
    np.testing.assert_allclose(lo, np.tile(-tau_max - b, nb) + TORQUE_BACKOFF, rtol=0, atol=1e-15)
    np.testing.assert_allclose(hi, np.tile(tau_max - b, nb) - TORQUE_BACKOFF, rtol=0, atol=1e-15)
    a = rng.normal(size=nb * k)  # the rows are the torques of each block's input
    np.testing.assert_allclose((C @ a).reshape(nb, m), a.reshape(nb, k) @ A.T, atol=1e-14)


def test_rate_rows_are_the_normalised_rates_at_the_block_ends() -> None:
    rng = np.random.default_rng(1)
    nb, m, k = 5, 4, 3
    Pv_end = np.tril(rng.uniform(0.1, 1.0, (nb, nb)))  # the velocity at a block's end: earlier blocks' inputs
    R, r0, r_max = rng.normal(size=(m, k)), rng.normal(size=m), rng.uniform(1.0, 3.0, m)
    rows, lo, hi = rate_rows(Pv_end, R, r0, r_max)
    dense = np.kron(Pv_end, R)
    norm = np.linalg.norm(dense, axis=1)
    np.testing.assert_allclose(np.linalg.norm(rows, axis=1), 1.0, atol=1e-14)
    np.testing.assert_allclose(rows * norm[:, None], dense, atol=1e-14)
    np.testing.assert_allclose(lo * norm, np.tile(-r_max - r0, nb), atol=1e-14)
    np.testing.assert_allclose(hi * norm, np.tile(r_max - r0, nb), atol=1e-14)
    # an input sequence meets the rows exactly when the rates at every block end are within the limits
    a = rng.normal(size=nb * k)
    rates = (Pv_end @ a.reshape(nb, k)) @ R.T + r0  # (nb, m): r0 + R Δẏ at each block end
    inside = np.all(np.abs(rates) <= r_max, axis=1)
    row_ok = ((rows @ a >= lo) & (rows @ a <= hi)).reshape(nb, m).all(axis=1)
    np.testing.assert_array_equal(row_ok, inside)


def test_one_check_of_the_horizon_options() -> None:
    assert mpc_horizon(20, 0.02, None, "proxsuite") == (20, 0.02, default_blocks(20))
    assert mpc_horizon(4, 1, [1, 3], "osqp").blocks == (1, 3)
    bad = {
        "horizon_steps": (0, 0.02, None, "osqp"),
        "step_period": (4, True, None, "osqp"),
        "blocks": (4, 0.02, [1.5, 2.5], "osqp"),  # no silent int(): refused, as in every constrained MPC
        "solver": (4, 0.02, None, "cvxpy"),
    }
    for name, args in bad.items():
        with pytest.raises(ParameterError, match=name):
            mpc_horizon(*args)
