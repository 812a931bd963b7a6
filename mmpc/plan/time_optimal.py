r"""Time-optimal motion along the straight joint path under torque (and velocity) limits, by TOPP-RA.

The path is the segment :math:`q(s) = q_0 + s\,\delta`, :math:`\delta = q_{goal} - q_0`, :math:`s \in [0, 1]`, so
:math:`\dot q = \dot s\,\delta`, :math:`\ddot q = \ddot s\,\delta` and the torque along it is (thesis eq. 2.13)

.. math::

    \tau = M(q)\,\delta\,\ddot s + \big(C(q, \delta)\,\delta\big)\,\dot s^2 + g(q),
    \qquad \tau_{min} \le \tau \le \tau_{max}, \quad |\dot s\,\delta_j| \le v_{max,j}.

TOPP-RA (Pham & Pham 2018, the ``toppra`` package) computes the fastest :math:`\dot s(s)` on a grid of the path
(``Interpolation`` discretisation, so the limits hold at and between grid points to second order) with
:math:`\ddot s` constant between grid points. :func:`minimum_time` is the duration of that profile: the
*time-optimal bound* for the move along that path, which no controller honouring the same limits can beat on
it. :class:`TimeOptimalPath` is the profile itself as a :class:`~mmpc.plan.trajectory.Reference` (exact,
vectorised evaluation of the piecewise-constant-acceleration profile; no toppra call at run time).

A reference planned at ``margin < 1`` of the torque limits leaves the rest to feedback (``margin = 0.95``:
5 % of each limit). On the thesis 2-DOF move of section 2.4.2 under |τ_i| ≤ 100 N m, a time-optimal ruckig
profile with constant per-joint limits (the best constant acceleration that respects the torques) takes
1.18 × the TOPP-RA time, because the inertia joint 1 feels along the path varies by 50 %: hence TOPP-RA here
(docs/beyond.md).
"""

from __future__ import annotations

import logging
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from mmpc.errors import ParameterError, PlanningError
from mmpc.plan.trajectory import ClampedReference, Sample
from mmpc.robot import Robot
from mmpc.validate import finite_vector, positive, positive_vector

__all__ = ["TimeOptimal", "TimeOptimalPath", "minimum_time", "time_optimal_path"]


class TimeOptimal(NamedTuple):
    """A TOPP-RA solution on the straight path.

    Attributes:
        duration: minimum time from rest to rest [s].
        s: (K+1,) grid of the path parameter, from 0 to 1 [-].
        sd: (K+1,) path speed ṡ at the grid points [1/s] (0 at both ends).
    """

    duration: float
    s: np.ndarray
    sd: np.ndarray


def _limits(name: str, value: npt.ArrayLike | None, n: int) -> np.ndarray | None:
    if value is None:
        return None
    return positive_vector(name, value, n)


def _solve(
    robot: Robot,
    q0: np.ndarray,
    q_goal: np.ndarray,
    tau_max: np.ndarray,
    tau_min: np.ndarray,
    v_max: np.ndarray | None,
    gridpoints: int,
) -> TimeOptimal:
    import toppra
    import toppra.algorithm
    import toppra.constraint as tc

    logging.getLogger("toppra").setLevel(logging.ERROR)  # its INFO/WARNING lines would flood a CLI run
    model = robot.model
    data = model.createData()

    def inv_dyn(q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        return pin.rnea(model, data, np.asarray(q, float), np.asarray(v, float), np.asarray(a, float)).copy()

    path = toppra.SplineInterpolator([0.0, 1.0], np.vstack([q0, q_goal]))  # two waypoints: the segment itself
    constraints = [
        tc.JointTorqueConstraint(
            inv_dyn,
            np.column_stack([tau_min, tau_max]),
            np.zeros(q0.size),
            discretization_scheme=tc.DiscretizationType.Interpolation,
        )
    ]
    if v_max is not None:
        constraints.append(tc.JointVelocityConstraint(v_max))
    grid = np.linspace(0.0, 1.0, gridpoints + 1)
    algo = toppra.algorithm.TOPPRA(constraints, path, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    algo.compute_parameterization(0.0, 0.0)
    sd = algo.problem_data.sd_vec
    with np.errstate(divide="ignore"):
        T = np.inf if sd is None else float(np.sum(2.0 * np.diff(grid) / (sd[1:] + sd[:-1])))
    if sd is None or not np.all(np.isfinite(sd)) or not np.isfinite(T):
        raise PlanningError(
            f"TOPP-RA found no feasible motion {q0.tolist()} -> {q_goal.tolist()} under the torque limits "
            f"[{tau_min.tolist()}, {tau_max.tolist()}] N m (the arm cannot hold itself somewhere on the path)"
        )
    return TimeOptimal(T, grid, np.maximum(np.asarray(sd, float), 0.0))


def _inputs(
    robot: Robot,
    q0: npt.ArrayLike,
    q_goal: npt.ArrayLike,
    tau_max: npt.ArrayLike,
    tau_min: npt.ArrayLike | None,
    v_max: npt.ArrayLike | None,
    gridpoints: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    n = robot.nv
    if robot.nq != n:
        raise ParameterError(f"a straight joint path needs nq == nv (this robot has nq={robot.nq}, nv={n})")
    a = finite_vector("q0", q0, n)
    b = finite_vector("q_goal", q_goal, n)
    hi = positive_vector("tau_max", tau_max, n)
    lo = -hi if tau_min is None else -positive_vector("-tau_min", -np.asarray(tau_min, float), n)
    if not (isinstance(gridpoints, int) and gridpoints >= 2):
        raise ParameterError(f"gridpoints = {gridpoints!r} must be an integer >= 2")
    return a, b, hi, lo, _limits("v_max", v_max, n)


def minimum_time(
    robot: Robot,
    q0: npt.ArrayLike,
    q_goal: npt.ArrayLike,
    tau_max: npt.ArrayLike,
    tau_min: npt.ArrayLike | None = None,
    v_max: npt.ArrayLike | None = None,
    gridpoints: int = 1000,
) -> float:
    """Minimum time [s] from rest at ``q0`` to rest at ``q_goal`` along the straight joint path.

    Args:
        robot: the arm (nq == nv).
        q0, q_goal: (n,) start and goal [rad].
        tau_max: upper torque limit(s) [N m], > 0; ``tau_min`` (< 0) defaults to ``-tau_max``.
        v_max: joint speed limit(s) [rad/s], or ``None`` for none.
        gridpoints: number of path segments of TOPP-RA's grid (1000: converged to < 0.1 %).

    Raises:
        ParameterError: a bad vector or limit.
        PlanningError: no motion satisfies the limits (e.g. gravity exceeds a torque limit on the path).
    """
    a, b, hi, lo, vm = _inputs(robot, q0, q_goal, tau_max, tau_min, v_max, gridpoints)
    if np.allclose(a, b, rtol=0.0, atol=1e-12):
        return 0.0
    return _solve(robot, a, b, hi, lo, vm, gridpoints).duration


class TimeOptimalPath(ClampedReference):
    """The TOPP-RA profile on the segment as a reference: q = q0 + s(t) δ, piecewise-constant s̈.

    Built by :func:`time_optimal_path`; ``solution`` keeps the grid. Between grid times t_i < t < t_{i+1}:
    s = s_i + ṡ_i τ + ½ u_i τ², ṡ = ṡ_i + u_i τ, s̈ = u_i, with τ = t − t_i and u_i = (ṡ²_{i+1} − ṡ²_i)/(2Δs_i).
    """

    def __init__(self, q0: np.ndarray, q_goal: np.ndarray, solution: TimeOptimal) -> None:
        self.solution = solution
        s, sd = solution.s, solution.sd
        ds = np.diff(s)
        self._delta = q_goal - q0
        if solution.duration == 0.0:  # no motion: one segment at rest
            s, sd, ds, self._delta = np.zeros(2), np.zeros(2), np.ones(1), np.zeros_like(q0)
            self._t = np.zeros(2)
        else:
            self._t = np.concatenate([[0.0], np.cumsum(2.0 * ds / (sd[1:] + sd[:-1]))])
        self._s, self._sd = s, sd
        self._u = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)
        super().__init__(q0.copy(), q_goal.copy(), float(self._t[-1]))

    def _path(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        i = np.clip(np.searchsorted(self._t, ts, side="right") - 1, 0, self._u.size - 1)
        tau = ts - self._t[i]
        u = self._u[i]
        s = np.minimum(self._s[i] + self._sd[i] * tau + 0.5 * u * tau * tau, 1.0)
        return s, self._sd[i] + u * tau, u

    def _inside(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s, sd, sdd = self._path(ts)
        d = self._delta
        return self._start + s[:, None] * d, sd[:, None] * d, sdd[:, None] * d

    def _at(self, t: float) -> Sample:
        p, v, a = self._inside(np.array([t]))
        return Sample(p[0], v[0], a[0])


def time_optimal_path(
    robot: Robot,
    q0: npt.ArrayLike,
    q_goal: npt.ArrayLike,
    tau_max: npt.ArrayLike,
    tau_min: npt.ArrayLike | None = None,
    v_max: npt.ArrayLike | None = None,
    margin: float = 1.0,
    gridpoints: int = 400,
) -> TimeOptimalPath:
    """The time-optimal reference from rest at ``q0`` to rest at ``q_goal`` within ``margin`` × the limits.

    Args:
        robot, q0, q_goal, tau_max, tau_min, v_max: as :func:`minimum_time`.
        margin: fraction of the torque and speed limits the reference may use, in (0, 1] [-].
        gridpoints: TOPP-RA grid (400 segments: the duration is within 0.2 % of the converged one).

    Raises:
        ParameterError: a bad vector, limit or margin.
        PlanningError: no motion satisfies the limits.
    """
    a, b, hi, lo, vm = _inputs(robot, q0, q_goal, tau_max, tau_min, v_max, gridpoints)
    margin = positive("margin", margin)
    if margin > 1.0:
        raise ParameterError(f"margin = {margin} must be in (0, 1] (a fraction of the limits)")
    if np.allclose(a, b, rtol=0.0, atol=1e-12):
        return TimeOptimalPath(a, b, TimeOptimal(0.0, np.array([0.0, 1.0]), np.zeros(2)))
    sol = _solve(robot, a, b, margin * hi, margin * lo, None if vm is None else margin * vm, gridpoints)
    return TimeOptimalPath(a, b, sol)
