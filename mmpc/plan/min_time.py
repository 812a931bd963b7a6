r"""Free-path minimum-time motion under torque, velocity and position limits: direct transcription, casadi + ipopt.

The path is left free (the elbow may fold on the way): the unknowns are the duration T and, on N intervals of
h = T/N, the knots :math:`(q_k, \dot q_k)` and a joint acceleration :math:`a_k` held on each interval, so the
motion is exactly piecewise quadratic in q:

.. math::

    q_{k+1} = q_k + h\,\dot q_k + \tfrac12 h^2 a_k, \qquad \dot q_{k+1} = \dot q_k + h\,a_k .

The torques are the robot's inverse dynamics (Pinocchio's RNEA, rebuilt in casadi's symbols by
:func:`mmpc.plan.symbolic_rnea.symbolic_rnea` for exact first and second derivatives; or, with
``dynamics="callback"``, :func:`pinocchio.rnea` itself through a callback with ``computeRNEADerivatives``),
bounded at both ends of every interval, where the acceleration is :math:`a_k`:

.. math::

    |\mathrm{rnea}(q_k, \dot q_k, a_k)| \le τ_{max}, \quad |\mathrm{rnea}(q_{k+1}, \dot q_{k+1}, a_k)| \le τ_{max},
    \quad |\dot q_k| \le v_{max}, \quad q_{min} \le q_k \le q_{max}.

The objective is T. ipopt (interior point, exact Hessian; limited-memory with the callback) solves it from the
TOPP-RA motion along the straight path (:func:`mmpc.plan.time_optimal.time_optimal_path`), which is feasible
and so an upper bound.

**Verified before it is returned.** A transcription bounds the torque at the knots only; between them
(q, q̇ move at constant a) it may exceed the limit a little. So the motion is checked on a grid of at most
``check_dt`` (1 ms) and at every knot, by the inverse dynamics (|τ| ≤ τ_max, |q̇| ≤ v_max, q in its limits);
any excess tightens the bounds of the transcription by that excess and the problem is solved again (at most
``refinements`` times). Then it is flown on the nonlinear plant: the forward dynamics (Pinocchio's ABA)
integrated by RK4 at ``check_dt``, driven by the reference's torque (of its mean acceleration over each step)
plus a stiff computed-torque feedback, **saturated at the limits**. A plant that strays more than ``tolerance``
[rad] from the reference, or ends farther than that from the goal, makes the call fail with a
:class:`~mmpc.errors.PlanningError`: a reference the plant cannot follow within its limits is an error, never a
silent optimum of a coarse transcription. The numbers of both checks are kept in :class:`PlantCheck`.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from mmpc.errors import ParameterError, PlanningError
from mmpc.plan.plant_check import PlantCheck, check_on_plant, reference_excess
from mmpc.plan.symbolic_rnea import symbolic_rnea
from mmpc.plan.time_optimal import time_optimal_path
from mmpc.plan.trajectory import ClampedReference, Sample
from mmpc.robot import Robot
from mmpc.validate import finite_vector, positive, positive_vector

__all__ = ["MinTimeReference", "MinTimeSolution", "casadi_rnea", "min_time_reference"]

_LOG = logging.getLogger(__name__)


@dataclass(frozen=True)
class MinTimeSolution:
    """The transcription's solution: duration [s], knots (N+1, n) of q [rad] and v [rad/s], accelerations (N, n)
    [rad/s²], the ipopt status, iterations over all solves, wall time [s], solves (1 + refinements)."""

    duration: float
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    status: str
    iterations: int
    solve_time: float
    solves: int


class MinTimeReference(ClampedReference):
    """A piecewise-constant-acceleration motion through knots (a :class:`~mmpc.plan.Reference`), evaluated exactly.

    Between t_k = k h and t_{k+1}: q = q_k + v_k τ + ½ a_k τ², v = v_k + a_k τ, a = a_k (τ = t − t_k). Before 0 it
    rests at the start, after ``duration`` at the goal. ``solution`` and ``check`` (the plant check) are kept
    when built by :func:`min_time_reference`; ``limits`` are the limits it was planned under.
    """

    def __init__(
        self,
        duration: float,
        q: np.ndarray,
        v: np.ndarray,
        a: np.ndarray,
        solution: MinTimeSolution | None = None,
        check: PlantCheck | None = None,
        limits: dict[str, Any] | None = None,
    ) -> None:
        q, v, a = (np.asarray(x, float) for x in (q, v, a))
        if q.ndim != 2 or v.shape != q.shape or a.shape != (q.shape[0] - 1, q.shape[1]) or q.shape[0] < 2:
            raise ParameterError(f"knots: q {q.shape}, v {v.shape}, a {a.shape} must be (N+1, n), (N+1, n), (N, n)")
        self._q, self._v, self._a = q, v, a
        self._h = positive("duration", duration) / a.shape[0]
        self.solution, self.check, self.limits = solution, check, dict(limits or {})
        super().__init__(q[0].copy(), q[-1].copy(), float(duration))

    @property
    def knots(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q (N+1, n), v (N+1, n), a (N, n)) of the knots."""
        return self._q.copy(), self._v.copy(), self._a.copy()

    def constant_acceleration_knots(self) -> tuple[float, np.ndarray, np.ndarray, np.ndarray] | None:
        """(h [s], q, v, a): what every sample is computed from (``_inside``), for a caller that evaluates the
        samples itself (fl-cmpc's kernel step, mmpc/native/cmpc_step.hpp); ``None`` in a subclass that overrides
        ``sample_many`` or ``_inside``: override this too."""
        cls = type(self)
        if cls.sample_many is not ClampedReference.sample_many or cls._inside is not MinTimeReference._inside:
            return None
        return self._h, self._q, self._v, self._a

    def _inside(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        k = np.clip((ts / self._h).astype(int), 0, self._a.shape[0] - 1)
        tau = (ts - k * self._h)[:, None]
        a = self._a[k]
        return self._q[k] + self._v[k] * tau + 0.5 * a * tau * tau, self._v[k] + a * tau, a.copy()

    def _at(self, t: float) -> Sample:
        p, v, a = self._inside(np.array([t]))
        return Sample(p[0], v[0], a[0])


# --- the batched inverse dynamics as a casadi function with its Jacobian --------------------------------------
def casadi_rnea(model: pin.Model, K: int) -> tuple[Any, list[Any]]:
    """A casadi function TAU = rnea(Q, V, A) on (n, K) matrices (one column per point), with its block-diagonal
    Jacobian from ``computeRNEADerivatives``; the second value holds the callbacks, to keep alive while it is used."""
    import casadi as ca

    n = model.nv
    data = model.createData()
    rows = np.repeat(np.arange(K) * n, n * n) + np.tile(np.repeat(np.arange(n), n), K)  # CCS order: k, col, row
    cols = np.repeat(np.arange(K) * n, n * n) + np.tile(np.tile(np.arange(n), n), K)
    block = ca.Sparsity.triplet(n * K, n * K, rows.tolist(), cols.tolist())
    keep: list[Any] = []
    il = np.tril_indices(n, -1)

    def columns(args: Any) -> list[np.ndarray]:
        return [np.asarray(x, float).reshape(n, K, order="F") for x in args[:3]]

    class Jac(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.construct("rnea_jac", {})

        def get_n_in(self) -> int:
            return 4

        def get_n_out(self) -> int:
            return 3

        def get_sparsity_in(self, i: int) -> Any:
            return ca.Sparsity.dense(n, K)

        def get_sparsity_out(self, i: int) -> Any:
            return block

        def eval(self, args: Any) -> list[Any]:
            Q, V, A = columns(args)
            nz: list[list[np.ndarray]] = [[], [], []]
            for k in range(K):
                dq, dv, da = pin.computeRNEADerivatives(model, data, Q[:, k], V[:, k], A[:, k])
                da[il] = da.T[il]  # the upper triangle is filled
                for i, d in enumerate((dq, dv, da)):
                    nz[i].append(np.asarray(d).flatten(order="F"))  # a copy (Eigen views get overwritten)
            return [ca.DM(block, np.concatenate(x)) for x in nz]

    class Rnea(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.construct("rnea", {})

        def get_n_in(self) -> int:
            return 3

        def get_n_out(self) -> int:
            return 1

        def get_sparsity_in(self, i: int) -> Any:
            return ca.Sparsity.dense(n, K)

        def get_sparsity_out(self, i: int) -> Any:
            return ca.Sparsity.dense(n, K)

        def eval(self, args: Any) -> list[Any]:
            Q, V, A = columns(args)
            out = np.column_stack([pin.rnea(model, data, Q[:, k], V[:, k], A[:, k]) for k in range(K)])
            return [ca.DM(out)]

        def has_jacobian(self) -> bool:
            return True

        def get_jacobian(self, name: str, inames: Any, onames: Any, opts: Any) -> Any:
            jac = Jac()
            keep.append(jac)
            return jac

    f = Rnea()
    keep.append(f)
    return f, keep


class _Transcription:
    """The NLP of N intervals for one model, built once (ipopt's solver and casadi's derivatives); the bounds and
    the initial guess change between solves (the refinements), not the problem's structure."""

    def __init__(self, model: pin.Model, N: int, dynamics: str, max_iter: int) -> None:
        import casadi as ca

        n = model.nv
        sym: Any = ca.SX if dynamics == "symbolic" else ca.MX
        T: Any = sym.sym("T")
        Q, V, A = sym.sym("Q", n, N + 1), sym.sym("V", n, N + 1), sym.sym("A", n, N)
        h = T / N
        self._keep: list[Any] = []
        if dynamics == "symbolic":
            rnea = symbolic_rnea(model).map(2 * N)
        else:
            rnea, self._keep = casadi_rnea(model, 2 * N)
        kin = ca.vertcat(
            ca.vec(Q[:, 1:] - Q[:, :-1] - h * V[:, :-1] - 0.5 * h * h * A),
            ca.vec(V[:, 1:] - V[:, :-1] - h * A),
        )
        tau = rnea(ca.horzcat(Q[:, :-1], Q[:, 1:]), ca.horzcat(V[:, :-1], V[:, 1:]), ca.horzcat(A, A))
        x = ca.vertcat(T, ca.vec(Q), ca.vec(V), ca.vec(A))
        g = ca.vertcat(kin, ca.vec(tau))
        opts: dict[str, Any] = {
            "ipopt.print_level": 0,
            "print_time": 0,
            "ipopt.sb": "yes",
            # exact: casadi's second derivatives of the symbolic RNEA; the callback has first derivatives only
            "ipopt.hessian_approximation": "exact" if dynamics == "symbolic" else "limited-memory",
            "ipopt.max_iter": max_iter,
            "ipopt.tol": 1e-8,
            "ipopt.constr_viol_tol": 1e-8,
        }
        problem: Any = {"x": x, "f": T, "g": g}  # casadi's stubs type nlpsol's problem as SX; MX is accepted
        self._solver = ca.nlpsol("min_time", "ipopt", problem, opts)
        self._n, self._N = n, N

    def solve(
        self,
        q0: np.ndarray,
        v0: np.ndarray,
        qf: np.ndarray,
        vf: np.ndarray,
        tau_hi: np.ndarray,
        v_max: np.ndarray,
        q_lo: np.ndarray,
        q_hi: np.ndarray,
        guess: tuple[float, np.ndarray, np.ndarray, np.ndarray],
    ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, str, int]:
        n, N = self._n, self._N
        big = 1e20
        q_lb, q_ub = np.tile(q_lo[:, None], N + 1), np.tile(q_hi[:, None], N + 1)
        v_lb, v_ub = np.tile(-v_max[:, None], N + 1), np.tile(v_max[:, None], N + 1)
        q_lb[:, 0] = q_ub[:, 0] = q0
        q_lb[:, -1] = q_ub[:, -1] = qf
        v_lb[:, 0] = v_ub[:, 0] = v0
        v_lb[:, -1] = v_ub[:, -1] = vf
        F = lambda m: m.ravel(order="F")  # noqa: E731  (casadi's vec is column-major)
        lbx = np.concatenate([[1e-3], F(q_lb), F(v_lb), np.full(n * N, -big)])
        ubx = np.concatenate([[big], F(q_ub), F(v_ub), np.full(n * N, big)])
        t_hi = np.tile(tau_hi[:, None], 2 * N)
        lbg = np.concatenate([np.zeros(2 * n * N), F(-t_hi)])
        ubg = np.concatenate([np.zeros(2 * n * N), F(t_hi)])
        T0, Q0, V0, A0 = guess
        x0 = np.concatenate([[T0], F(Q0.T), F(V0.T), F(A0.T)])
        sol = self._solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        stats = self._solver.stats()
        xs = np.asarray(sol["x"]).ravel()
        i = 1 + n * (N + 1)
        Qs = xs[1:i].reshape(n, N + 1, order="F").T
        Vs = xs[i : i + n * (N + 1)].reshape(n, N + 1, order="F").T
        As = xs[i + n * (N + 1) :].reshape(n, N, order="F").T
        return float(xs[0]), Qs, Vs, As, str(stats["return_status"]), int(stats["iter_count"])


def _limits(robot: Robot, name: str, value: npt.ArrayLike | None, model_value: np.ndarray) -> np.ndarray:
    n = robot.nv
    if value is not None:
        return positive_vector(name, value, n)
    ok = np.isfinite(model_value) & (model_value > 0)
    return np.where(ok, model_value, np.inf)


def min_time_reference(
    robot: Robot,
    q0: npt.ArrayLike,
    q_goal: npt.ArrayLike,
    tau_max: npt.ArrayLike,
    *,
    v_max: npt.ArrayLike | None = None,
    q_min: npt.ArrayLike | None = None,
    q_max: npt.ArrayLike | None = None,
    v0: npt.ArrayLike | None = None,
    v_goal: npt.ArrayLike | None = None,
    margin: float = 1.0,
    intervals: int = 60,
    check_dt: float = 1e-3,
    tolerance: float = 1e-2,
    refinements: int = 3,
    max_iter: int = 3000,
    dynamics: str = "symbolic",
) -> MinTimeReference:
    """The minimum-time motion from (q0, v0) to (q_goal, v_goal) with the path left free, verified on the plant.

    Args:
        robot: the arm (nq == nv), its Pinocchio model the dynamics.
        q0, q_goal: (n,) boundary positions [rad]; ``v0``, ``v_goal``: boundary speeds (default rest) [rad/s].
        tau_max: symmetric torque limit(s) [N m] (|τ_j| ≤ tau_max_j).
        v_max: speed limit(s) [rad/s] (default: the URDF's where finite and > 0, else none).
        q_min, q_max: position limits [rad] (default: the URDF's where finite).
        margin: fraction of the torque and speed limits the motion may use, in (0, 1] (the rest is for feedback).
        intervals: N of the transcription (60: the duration within 0.3 % of N = 240 on the thesis move).
        check_dt: step of the checks' grid and of the RK4 plant [s], ≤ 1 ms.
        tolerance: largest plant deviation from the reference, and from the goal at the end [rad].
        refinements: re-solves with bounds tightened by an excess found between knots.
        max_iter: ipopt iterations per solve.
        dynamics: ``"symbolic"`` (the RNEA in casadi's symbols, exact Hessian: revolute and prismatic joints) or
            ``"callback"`` (:func:`pinocchio.rnea` and its first derivatives called from casadi, limited-memory
            Hessian: any joint with nq == nv; ~10-100 x slower, docs/design.md).

    Returns:
        The :class:`MinTimeReference`; ``.duration`` is the minimum time, ``.solution`` and ``.check`` the numbers.

    Raises:
        ParameterError: bad vectors, limits or options.
        PlanningError: ipopt fails, the limits cannot hold the start or goal, or the plant check fails.
    """
    n = robot.nv
    if robot.nq != n:
        raise ParameterError(f"min_time needs nq == nv (this robot has nq={robot.nq}, nv={n})")
    a, b = finite_vector("q0", q0, n), finite_vector("q_goal", q_goal, n)
    va = np.zeros(n) if v0 is None else finite_vector("v0", v0, n)
    vb = np.zeros(n) if v_goal is None else finite_vector("v_goal", v_goal, n)
    hi = positive_vector("tau_max", tau_max, n)
    model = robot.model
    vm = _limits(robot, "v_max", v_max, model.velocityLimit)
    ql = model.lowerPositionLimit.copy() if q_min is None else finite_vector("q_min", q_min, n)
    qu = model.upperPositionLimit.copy() if q_max is None else finite_vector("q_max", q_max, n)
    ql = np.where(np.isfinite(ql) & (ql > -1e10), ql, -1e20)
    qu = np.where(np.isfinite(qu) & (qu < 1e10), qu, 1e20)
    margin = positive("margin", margin)
    if margin > 1.0:
        raise ParameterError(f"margin = {margin} must be in (0, 1] (a fraction of the limits)")
    if not (isinstance(intervals, int) and intervals >= 4):
        raise ParameterError(f"intervals = {intervals!r} must be an integer >= 4")
    check_dt = positive("check_dt", check_dt)
    if check_dt > 1e-3:
        raise ParameterError(f"check_dt = {check_dt} s must be <= 1e-3 (the plant check runs RK4 at <= 1 ms)")
    tolerance = positive("tolerance", tolerance)
    if dynamics not in ("symbolic", "callback"):
        raise ParameterError(f"dynamics = {dynamics!r} must be 'symbolic' or 'callback'")
    for name, x in (("q0", a), ("q_goal", b)):
        if np.any(x < ql - 1e-12) or np.any(x > qu + 1e-12):
            raise ParameterError(f"{name} = {x.tolist()} is outside the position limits")
    if np.any(np.abs(va) > vm) or np.any(np.abs(vb) > vm):
        raise ParameterError(f"v0 / v_goal exceed v_max = {vm.tolist()} rad/s")
    for name, x in (("q0", a), ("q_goal", b)):
        g = np.abs(robot.gravity(x))
        if np.any(g > margin * hi):
            j = int(np.argmax(g - margin * hi))
            raise PlanningError(
                f"holding {name} needs |tau[{j}]| = {g[j]:.4g} N m > {margin:g} x tau_max {hi[j]:.4g} N m"
            )
    tau_lim, v_lim = margin * hi, margin * vm
    limits = {"tau_max": tau_lim.tolist(), "v_max": v_lim.tolist(), "q_min": ql.tolist(), "q_max": qu.tolist()}

    N = intervals
    if np.allclose(a, b, atol=1e-12, rtol=0.0) and not np.any(va) and not np.any(vb):
        z = np.zeros((N, n))
        return MinTimeReference(1e-9, np.tile(a, (N + 1, 1)), np.zeros((N + 1, n)), z, limits=limits)
    # initial guess: the TOPP-RA motion along the straight path (rest to rest), sampled at N + 1 times
    guess_ref = time_optimal_path(robot, a, b, tau_lim, v_max=np.minimum(v_lim, 1e6), gridpoints=200)
    T0 = max(guess_ref.duration, 1e-3)
    s = guess_ref.sample_many(np.linspace(0.0, T0, N + 1))
    A0 = np.diff(s.vel, axis=0) / (T0 / N)
    guess = (T0, s.pos, s.vel, A0)
    bound, t_start, iters = tau_lim.copy(), time.perf_counter(), 0
    vb_bound = np.minimum(v_lim, 1e19)
    ql_bound, qu_bound = ql.copy(), qu.copy()
    nlp = _Transcription(model, N, dynamics, max_iter)
    for solve in range(refinements + 1):
        T, Q, V, A, status, it = nlp.solve(a, va, b, vb, bound, vb_bound, ql_bound, qu_bound, guess)
        iters += it
        if status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
            raise PlanningError(
                f"min_time: ipopt did not converge ({status}, {it} iterations) for {a.tolist()} -> {b.tolist()} "
                f"under |tau| <= {tau_lim.tolist()} N m, |v| <= {v_lim.tolist()} rad/s"
            )
        sol = MinTimeSolution(T, Q, V, A, status, iters, time.perf_counter() - t_start, solve + 1)
        ref = MinTimeReference(T, Q, V, A, sol, limits=limits)
        excess, v_ex, q_ex = reference_excess(robot, ref, tau_lim, v_lim, ql, qu, check_dt)
        if np.all(excess <= 1e-6 * tau_lim) and v_ex <= 1e-6 * float(np.min(v_lim)) and q_ex <= 1e-6:
            break
        _LOG.debug("min_time: excess between knots %s N m; tightening and solving again", excess.tolist())
        bound = bound - np.maximum(excess, 0.0) - 1e-6 * tau_lim
        vb_bound = vb_bound - max(v_ex, 0.0)
        ql_bound, qu_bound = ql_bound + max(q_ex, 0.0), qu_bound - max(q_ex, 0.0)  # the ends stay fixed anyway
        guess = (T, Q, V, A)
    else:
        raise PlanningError(
            f"min_time: the motion exceeds its limits between knots after {refinements} refinements "
            f"(torque {np.max(excess):.3g} N m, speed {v_ex:.3g} rad/s, position {q_ex:.3g} rad); raise intervals"
        )
    err, final, vplant, sat = check_on_plant(robot, ref, hi, dt=check_dt)
    check = PlantCheck(check_dt, float(np.max(excess)), v_ex, q_ex, err, final, vplant, sat)
    if err > tolerance or final > tolerance:
        raise PlanningError(
            f"min_time: the plant (RK4 at {check_dt:g} s, torques saturated at tau_max) cannot follow the "
            f"{T:.4g} s motion: max deviation {err:.3g} rad, final error {final:.3g} rad > tolerance {tolerance:g} rad"
        )
    return MinTimeReference(T, Q, V, A, sol, check, limits)
