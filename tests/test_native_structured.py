"""The base step's structured products and its small Cholesky solve (mmpc/native/base_step.hpp) against the dense
Eigen code they replace, bit for bit.

Oracles: ``mmpc_reduced_dense`` (the kernel's previous dense products v = S eta, M̄ = Sᵀ (M S), V̄ = Sᵀ RNEA with
Eigen's lazy products) and Eigen's own ``LLT<MatrixXd>`` solve (``mmpc_spd_solve(..., eigen=1)``). The structured
products skip S's exact zeros and sum the remaining terms in the dense product's order; the restated LLT does
Eigen's operations in Eigen's order: both must give the same bytes, not merely close numbers.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from mmpc import load_robot, native
from mmpc.base import DiffDriveModel, OmniBase
from mmpc.compose import base_robot
from mmpc.native import ptr

URDF = Path(__file__).resolve().parents[1] / "urdf"

pytestmark = pytest.mark.skipif(native.library() is None, reason=f"native kernel {native.status()}")


def bases():
    ddmr = DiffDriveModel(load_robot(URDF / "ddmr.urdf", root_joint="planar"))
    mmr = DiffDriveModel(load_robot(URDF / "mmr_6dof.urdf", root_joint="planar"))
    omni = OmniBase(base_robot("omni", load_visuals=True))
    return {"ddmr": ddmr, "mmr_6dof": mmr, "omni": omni}


@pytest.mark.parametrize("name", ["ddmr", "mmr_6dof", "omni"])
def test_structured_reduced_terms_equal_the_dense_products_bit_for_bit(name):
    base = bases()[name]
    robot = native.NativeRobot.create(base.model)
    assert robot is not None
    S = base._S
    m = S.shape[1]
    rng = np.random.default_rng(7)
    for _ in range(300):
        q = np.ascontiguousarray(pin.integrate(base.model, pin.neutral(base.model), rng.uniform(-3, 3, base.model.nv)))
        eta = rng.uniform(-5.0, 5.0, m)
        base._fill_S(q)
        got = []
        for fn in (robot.lib.mmpc_reduced, robot.lib.mmpc_reduced_dense):
            v, M_bar, V_bar = np.empty(base.model.nv), np.empty((m, m)), np.empty(m)
            fn(robot.handle, ptr(q), ptr(S), m, ptr(eta), ptr(v), ptr(M_bar), ptr(V_bar))
            got.append((v, M_bar, V_bar))
        for structured, dense in zip(*got, strict=True):
            assert structured.tobytes() == dense.tobytes()
    # and the terms are the reduced dynamics (an independent oracle: Pinocchio's crba/rnea with numpy products)
    M = pin.crba(base.model, base.model.createData(), q)
    M = np.triu(M) + np.triu(M, 1).T
    np.testing.assert_allclose(got[0][1], S.T @ M @ S, rtol=1e-12, atol=1e-12)


def spd_solve(lib, A, b, eigen):
    x = b.copy()
    status = lib.mmpc_spd_solve(A.shape[0], ptr(np.ascontiguousarray(A.T)), ptr(x), eigen)
    return status, x


def test_small_cholesky_solve_equals_eigens_llt_bit_for_bit():
    lib = native.library()
    rng = np.random.default_rng(3)
    for trial in range(3000):
        n = int(rng.integers(1, 9))
        B = rng.standard_normal((n, n)) * 10.0 ** rng.uniform(-3, 3, (n, n))
        A = B @ B.T + 10.0 ** rng.uniform(-6, 1) * np.eye(n)
        b = rng.standard_normal(n) * 10.0 ** rng.uniform(-3, 3, n)
        if trial % 5 == 0:
            b[rng.integers(0, n)] = 0.0  # Eigen's triangular solves skip a zero entry
        (s1, x1), (s2, x2) = spd_solve(lib, A, b, 0), spd_solve(lib, A, b, 1)
        assert s1 == s2 == 0
        assert x1.tobytes() == x2.tobytes()
        np.testing.assert_allclose(A @ x1, b, rtol=1e-6, atol=1e-6 * np.abs(A).max() * np.abs(x1).max())


def test_small_cholesky_reports_a_matrix_that_is_not_positive_definite_as_eigen_does():
    lib = native.library()
    rng = np.random.default_rng(4)
    for n in range(1, 9):
        Q = np.linalg.qr(rng.standard_normal((n, n)))[0]
        d = rng.uniform(0.5, 2.0, n)
        d[rng.integers(0, n)] = -1.0
        A = Q @ np.diag(d) @ Q.T
        assert spd_solve(lib, A, np.ones(n), 0)[0] == spd_solve(lib, A, np.ones(n), 1)[0] == 1
    assert lib.mmpc_spd_solve(9, ptr(np.eye(9)), ptr(np.ones(9)), 0) == 2
