r"""Small dense convex QPs solved once per control step, warm-started: one interface, two backends.

.. math::

    \min_x \tfrac12 x^T H x + g^T x \quad \text{s.t.} \quad l \le C x \le u

The condensed MPC of :mod:`mmpc.control.constrained` gives exactly this shape: H is constant (the double
integrators' prediction does not depend on the state), while g, l, u and the values of C change every step.
H⁻¹ is computed once, so the unconstrained minimiser :math:`x_u = -H^{-1} g` costs one product; ``solve``
returns it as is when it meets :math:`l \le C x_u \le u` (``shortcut=True``: it is then the QP's solution,
KKT with no active row), else calls the backend, warm-started with the caller's guess (primal and multipliers).

Backends, same interface:

* ``"proxsuite"`` (default): ProxQP's dense solver (proximal augmented Lagrangian), C updated each call;
* ``"osqp"``: OSQP (ADMM) on a fixed sparsity pattern of C, values updated in place, polished;
* ``"daqp"``: DAQP (dual active-set, recursive LDLᵀ updates; Arnström, Bemporad, Axehill 2022), one
  ``daqp.Model`` workspace set up once and updated per call, warm-started by the active set read off the
  caller's multipliers (row i active at its upper bound when z_i > 0, at its lower bound when z_i < 0).

Measured on the 6-DOF closed loop of ``bench/cmpc.py solvers`` (same loop, only the solver swapped; 36
variables, 36 torque rows): proxsuite 217 µs median per QP (2.6 iterations warm, 6.6 cold), OSQP 430 µs
(~50 iterations); with 120 variables 1.0 ms against 2.2 ms. Hence proxsuite as the default. On the 2-DOF
near-limit spec (12 variables, 12 torque rows; ``bench/near_limit.py solvers``) DAQP gives the same closed loop to
the printed digit with 4.6 x fewer iterations and a worst QP step 0.5-0.7 x ProxQP's (four runs of five; the
fifth, more loaded, 1.0-1.3 x); that spec uses it
(docs/design.md "QP backend: DAQP"). Infinite bounds are allowed (passed on as ±1e20).
"""

from __future__ import annotations

import time
from typing import Any, ClassVar, NamedTuple, Protocol

import numpy as np

from mmpc.errors import ParameterError

__all__ = ["SOLVERS", "QPSolution", "QPSolver", "make_solver"]

SOLVERS = ("proxsuite", "osqp", "daqp")
_INF = 1.0e20  # what the backends read as "no bound"


class QPSolution(NamedTuple):
    """One solve.

    Attributes:
        x: primal solution.
        z: multipliers of ``l <= C x <= u`` (zeros for the unconstrained shortcut).
        iterations: solver iterations (0 for the unconstrained shortcut).
        status: ``"unconstrained"``, ``"solved"``, ``"max_iter"``, ``"infeasible"`` or ``"failed"`` (another
            failure of the backend: DAQP's cycling or a singular working set).
        solve_time: time of the whole call, shortcut test included [s].
    """

    x: np.ndarray
    z: np.ndarray
    iterations: int
    status: str
    solve_time: float

    @property
    def ok(self) -> bool:
        return self.status in ("unconstrained", "solved")


class QPSolver(Protocol):
    """A QP of fixed H and fixed sparsity of C; every call passes the new g, C, l, u."""

    name: str
    n: int
    n_in: int
    H_inv: np.ndarray  # (n, n): the unconstrained minimiser is -H_inv g

    def unconstrained(self, g: np.ndarray) -> np.ndarray: ...

    def solve(
        self,
        g: np.ndarray,
        C: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        x0: np.ndarray | None = None,
        z0: np.ndarray | None = None,
    ) -> QPSolution: ...


class _Base:
    """The shared part: the Hessian, its inverse for the unconstrained shortcut, the feasibility test."""

    name = "base"

    def __init__(self, H: np.ndarray, n_in: int, eps_abs: float, max_iter: int, shortcut: bool) -> None:
        H = np.asarray(H, dtype=float)
        if H.ndim != 2 or H.shape[0] != H.shape[1]:
            raise ParameterError(f"the QP Hessian has shape {H.shape}, expected a square matrix")
        if not np.all(np.isfinite(H)) or not np.allclose(H, H.T, rtol=1e-10, atol=1e-12):
            raise ParameterError("the QP Hessian must be finite and symmetric")
        try:
            L = np.linalg.cholesky(H)
        except np.linalg.LinAlgError:
            raise ParameterError("the QP Hessian is not positive definite (the input weight must be > 0)") from None
        if not (eps_abs > 0 and max_iter >= 1):
            raise ParameterError(f"QP settings eps_abs = {eps_abs}, max_iter = {max_iter} must be > 0 and >= 1")
        eye = np.eye(H.shape[0])
        self.H = H
        self.H_inv = np.linalg.solve(L.T, np.linalg.solve(L, eye))
        self.n = H.shape[0]
        self.n_in = int(n_in)
        self.eps_abs = float(eps_abs)
        self.max_iter = int(max_iter)
        self.shortcut = bool(shortcut)
        self._checked = False

    def _check(self, g: np.ndarray, C: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        m = (self.n_in,)
        if g.shape != (self.n,) or C.shape != (self.n_in, self.n) or lower.shape != m or upper.shape != m:
            raise ParameterError(
                f"QP data of shapes g {g.shape}, C {C.shape}, l {lower.shape}, u {upper.shape} do not match "
                f"n = {self.n}, n_in = {self.n_in}"
            )

    def unconstrained(self, g: np.ndarray) -> np.ndarray:
        """The minimiser without constraints, -H⁻¹ g."""
        return -(self.H_inv @ g)

    def solve(
        self,
        g: np.ndarray,
        C: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        x0: np.ndarray | None = None,
        z0: np.ndarray | None = None,
    ) -> QPSolution:
        """Solve; ``x0``, ``z0`` (primal, multipliers) warm-start the backend when given."""
        t0 = time.perf_counter()
        if not self._checked:
            self._check(g, C, lower, upper)
            self._checked = True
        if self.shortcut:
            x = -(self.H_inv @ g)
            cx = C @ x
            if np.all(cx >= lower) and np.all(cx <= upper):
                return QPSolution(x, np.zeros(self.n_in), 0, "unconstrained", time.perf_counter() - t0)
        lo = np.maximum(lower, -_INF)
        hi = np.minimum(upper, _INF)
        x, z, iterations, status = self._backend(g, C, lo, hi, x0, z0)
        return QPSolution(x, z, iterations, status, time.perf_counter() - t0)

    def _backend(
        self,
        g: np.ndarray,
        C: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        x0: np.ndarray | None,
        z0: np.ndarray | None,
    ) -> tuple[np.ndarray, np.ndarray, int, str]:
        """(x, multipliers, iterations, status) from the solver."""
        raise NotImplementedError


class ProxQP(_Base):
    """ProxQP dense (proxsuite): H set once; C, g, l, u updated per call; user warm start (x, z)."""

    name = "proxsuite"

    def __init__(
        self, H: np.ndarray, n_in: int, eps_abs: float = 1e-6, max_iter: int = 1000, shortcut: bool = True
    ) -> None:
        super().__init__(H, n_in, eps_abs, max_iter, shortcut)
        import proxsuite

        self._px = proxsuite.proxqp
        self._qp = self._px.dense.QP(self.n, 0, self.n_in)
        s = self._qp.settings
        s.eps_abs = self.eps_abs
        s.eps_rel = 0.0
        s.max_iter = self.max_iter
        s.verbose = False
        self._initialised = False
        self._solved = self._px.QPSolverOutput.PROXQP_SOLVED
        self._max_iter = self._px.QPSolverOutput.PROXQP_MAX_ITER_REACHED

    def _backend(
        self,
        g: np.ndarray,
        C: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        x0: np.ndarray | None,
        z0: np.ndarray | None,
    ) -> tuple[np.ndarray, np.ndarray, int, str]:
        qp = self._qp
        if not self._initialised:
            qp.init(self.H, g, None, None, C, lower, upper)
            self._initialised = True
        else:
            qp.update(g=g, C=C, l=lower, u=upper)
        if x0 is not None:
            qp.settings.initial_guess = self._px.InitialGuess.WARM_START
            qp.solve(x0, None, z0)
        else:
            qp.settings.initial_guess = self._px.InitialGuess.NO_INITIAL_GUESS
            qp.solve()
        r = qp.results
        st = r.info.status
        status = "solved" if st == self._solved else "max_iter" if st == self._max_iter else "infeasible"
        return r.x.copy(), r.z.copy(), int(r.info.iter), status


class Osqp(_Base):
    """OSQP on the sparsity of ``pattern`` (a boolean (n_in, n) mask of the entries of C that may be nonzero)."""

    name = "osqp"

    def __init__(
        self,
        H: np.ndarray,
        pattern: np.ndarray,
        eps_abs: float = 1e-6,
        max_iter: int = 4000,
        shortcut: bool = True,
    ) -> None:
        pattern = np.asarray(pattern, dtype=bool)
        super().__init__(H, pattern.shape[0], eps_abs, max_iter, shortcut)
        import osqp
        import scipy.sparse as sp

        self._osqp = osqp
        self._sp = sp
        # CSC order of the pattern's entries: column by column, rows ascending
        cols, rows = np.nonzero(pattern.T)
        self._rows, self._cols = rows, cols
        self._P = sp.csc_matrix(np.triu(self.H))
        self._A_shape = pattern.shape
        self._prob: Any = None  # an osqp.OSQP once set up (the backend is imported here, lazily)

    def _backend(
        self,
        g: np.ndarray,
        C: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        x0: np.ndarray | None,
        z0: np.ndarray | None,
    ) -> tuple[np.ndarray, np.ndarray, int, str]:
        values = C[self._rows, self._cols]
        if self._prob is None:
            A = self._sp.csc_matrix((values, (self._rows, self._cols)), shape=self._A_shape)
            self._prob = self._osqp.OSQP()
            self._prob.setup(
                self._P,
                g,
                A,
                lower,
                upper,
                eps_abs=self.eps_abs,
                eps_rel=0.0,
                max_iter=self.max_iter,
                polishing=True,
                verbose=False,
                warm_starting=True,
            )
        else:
            self._prob.update(q=g, l=lower, u=upper, Ax=values)
        if x0 is not None:
            self._prob.warm_start(x=x0, y=np.zeros(self.n_in) if z0 is None else z0)
        res = self._prob.solve(raise_error=False)
        st = res.info.status
        status = "solved" if st in ("solved", "solved inaccurate") else "max_iter" if "maximum" in st else "infeasible"
        return np.array(res.x), np.array(res.y), int(res.info.iter), status


class Daqp(_Base):
    """DAQP (dual active-set): one workspace, H set once; g, C, l, u updated per call; the warm start is the
    active set of the caller's multipliers ``z0`` (``x0`` alone carries no active set: a cold start then).

    DAQP's multipliers follow ProxQP's sign (H x + g + Cᵀ z = 0: z > 0 at an upper bound, < 0 at a lower one).
    Its stopping test is exact for an active-set method (the KKT conditions of the final working set hold to
    rounding); ``eps_abs`` is its primal tolerance on a row.
    """

    name = "daqp"
    # DAQP's exit flags (daqp/include/constants.h): 1 optimal, 2 optimal with soft slack (no soft rows here),
    # -1 infeasible, -4 iteration limit; the others (cycling -2, unbounded -3, nonconvex -5, ...) are failures
    _STATUS: ClassVar[dict[int, str]] = {1: "solved", 2: "solved", -1: "infeasible", -4: "max_iter"}

    def __init__(
        self, H: np.ndarray, n_in: int, eps_abs: float = 1e-6, max_iter: int = 1000, shortcut: bool = True
    ) -> None:
        super().__init__(H, n_in, eps_abs, max_iter, shortcut)
        import daqp

        self._daqp = daqp
        self._cold = np.zeros(self.n_in, dtype=np.intc)
        self._sense = np.zeros(self.n_in, dtype=np.intc)
        # the workspace is set up here (H factored, its buffers allocated), not in the first solve, which would
        # then cost a control step several times the others; every call updates g, C and the bounds in full
        self._model: Any = daqp.Model()
        self._model.settings = {"primal_tol": self.eps_abs, "iter_limit": self.max_iter}
        C0 = np.zeros((self.n_in, self.n))
        C0[np.arange(self.n_in), np.arange(self.n_in) % self.n] = 1.0
        one = np.ones(self.n_in)
        flag = self._model.setup(self.H, np.zeros(self.n), C0, one, -one, self._cold.copy())[0]
        if flag < 0:  # setup factors H; the base class has checked it is positive definite
            raise ParameterError(f"DAQP setup failed (exit flag {flag})")

    def _backend(
        self,
        g: np.ndarray,
        C: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        x0: np.ndarray | None,
        z0: np.ndarray | None,
    ) -> tuple[np.ndarray, np.ndarray, int, str]:
        sense = self._cold
        if x0 is not None and z0 is not None:
            # DAQP's constraint masks: 1 active, 2 (with 1) active at the lower bound
            sense = self._sense
            sense[:] = z0 != 0.0
            sense[z0 < 0.0] = 3
        C = np.ascontiguousarray(C, dtype=float)
        self._model.update(f=g, A=C, bupper=upper, blower=lower, sense=sense)
        x, _, flag, info = self._model.solve()
        status = self._STATUS.get(int(flag), "failed")
        return np.array(x), np.array(info["lam"]), int(info["iterations"]), status


def make_solver(
    name: str,
    H: np.ndarray,
    pattern: np.ndarray,
    eps_abs: float = 1e-6,
    shortcut: bool = True,
) -> QPSolver:
    """The backend ``name`` (one of :data:`SOLVERS`) for Hessian ``H`` and constraint sparsity ``pattern``.

    Raises:
        ParameterError: an unknown name, a backend that is not installed, or a Hessian that is not positive
            definite.
    """
    if name not in SOLVERS:
        raise ParameterError(f"QP solver {name!r} is not one of {', '.join(SOLVERS)}")
    try:
        if name == "proxsuite":
            return ProxQP(H, np.asarray(pattern).shape[0], eps_abs, shortcut=shortcut)
        if name == "daqp":
            return Daqp(H, np.asarray(pattern).shape[0], eps_abs, shortcut=shortcut)
        return Osqp(H, pattern, eps_abs, shortcut=shortcut)
    except ImportError:
        raise ParameterError(f"QP solver {name!r} is not installed (pip install {name})") from None
