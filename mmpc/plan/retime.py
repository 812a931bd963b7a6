r"""Any joint path as a reference: retiming of waypoints by TOPP-RA, and sampled trajectories.

:func:`retime_waypoints` (for a planner's or a user's joint path): a C² cubic spline through the waypoints,
parameterised by the cumulative joint-space chord length s (``toppra.SplineInterpolator``, not-a-knot ends), and
the fastest ṡ(s) from rest to rest under

.. math::

    |\tau| = |M(q) q' \ddot s + (C(q, q') q') \dot s^2 + g(q)| \le τ_{max}, \quad |q' \dot s| \le v_{max},
    \quad |q' \ddot s + q'' \dot s^2| \le a_{max}

(any subset; TOPP-RA, Pham & Pham 2018, ``Interpolation`` discretisation, piecewise-constant s̈). The result is a
:class:`RetimedPath` (a :class:`~mmpc.plan.Reference`); with torque limits it is flown on the RK4 plant
(:func:`mmpc.plan.check_on_plant`) before it is returned, as :func:`mmpc.plan.min_time_reference` does.

:class:`SampledReference` is a trajectory given as samples (t, q[, v[, a]]): a piecewise polynomial that matches
every given derivative at every sample (scipy ``BPoly.from_derivatives``: quintic with v and a, cubic with v,
linear with q only), so position, velocity and acceleration are consistent. :func:`load_samples` reads it from
``.npz`` (arrays ``t``, ``q``, optionally ``v``, ``a``) or ``.csv`` (one row per sample: t, then n values of q,
optionally n of v and n of a; a first row that is not numbers is a header). :func:`load_waypoints` reads a
``.csv`` of n values per row (or ``.npz`` with an array ``waypoints``).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from mmpc.errors import ParameterError, PlanningError
from mmpc.plan.plant_check import PlantCheck, check_on_plant
from mmpc.plan.trajectory import ClampedReference
from mmpc.robot import Robot
from mmpc.validate import positive, positive_vector

__all__ = ["RetimedPath", "SampledReference", "load_samples", "load_waypoints", "retime_waypoints"]


class RetimedPath(ClampedReference):
    """A TOPP-RA retimed spline path (built by :func:`retime_waypoints`): ``trajectory`` is toppra's, ``waypoints``
    the path's, ``check`` the plant check (None without torque limits), ``limits`` those it was retimed under."""

    def __init__(
        self, trajectory: Any, waypoints: np.ndarray, check: PlantCheck | None, limits: dict[str, Any]
    ) -> None:
        self.trajectory, self.waypoints, self.check, self.limits = trajectory, waypoints, check, limits
        super().__init__(waypoints[0].copy(), waypoints[-1].copy(), float(trajectory.duration))

    def _inside(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        traj = self.trajectory
        ts = np.minimum(ts, self.duration)
        p, v, a = (np.atleast_2d(traj(ts, order)) for order in (0, 1, 2))
        return p.reshape(ts.size, -1), v.reshape(ts.size, -1), a.reshape(ts.size, -1)


def _waypoints(waypoints: npt.ArrayLike, n: int) -> np.ndarray:
    try:
        wp = np.asarray(waypoints, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError("waypoints must be an array of rows of numbers") from None
    if wp.ndim != 2 or wp.shape[1] != n or wp.shape[0] < 2:
        raise ParameterError(f"waypoints have shape {wp.shape}, expected (K >= 2, {n}) (one row of n = {n} per point)")
    if not np.all(np.isfinite(wp)):
        raise ParameterError("waypoints contain NaN or inf")
    keep = np.concatenate([[True], np.any(np.abs(np.diff(wp, axis=0)) > 1e-12, axis=1)])  # drop repeated points
    wp = wp[keep]
    if wp.shape[0] < 2:
        raise ParameterError("waypoints: every point is the same; there is no path to retime")
    return wp


def retime_waypoints(
    robot: Robot,
    waypoints: npt.ArrayLike,
    *,
    tau_max: npt.ArrayLike | None = None,
    v_max: npt.ArrayLike | None = None,
    a_max: npt.ArrayLike | None = None,
    margin: float = 1.0,
    gridpoints: int | None = None,
    check_dt: float = 1e-3,
    tolerance: float = 1e-2,
) -> RetimedPath:
    """The fastest rest-to-rest motion along the spline through ``waypoints`` (K, n) under the given limits.

    Args:
        robot: the arm (nq == nv); its dynamics give the torques.
        waypoints: (K >= 2, n) joint positions [rad], in order (repeated consecutive points are dropped).
        tau_max: symmetric torque limit(s) [N m]; ``v_max`` [rad/s], ``a_max`` [rad/s²]: speed and acceleration
            limits. At least one; each a scalar or one per joint.
        margin: fraction of every limit the motion may use, in (0, 1].
        gridpoints: TOPP-RA grid segments (default: 100 per waypoint segment, at least 400).
        check_dt, tolerance: the plant check (with torque limits), as in :func:`mmpc.plan.min_time_reference`.

    Raises:
        ParameterError: bad waypoints, limits or options.
        PlanningError: TOPP-RA finds no motion (e.g. gravity beyond a torque limit on the path), or the plant
            cannot follow it.
    """
    import toppra
    import toppra.algorithm
    import toppra.constraint as tc

    n = robot.nv
    if robot.nq != n:
        raise ParameterError(f"retime_waypoints needs nq == nv (this robot has nq={robot.nq}, nv={n})")
    wp = _waypoints(waypoints, n)
    if tau_max is None and v_max is None and a_max is None:
        raise ParameterError("retime_waypoints needs at least one of tau_max, v_max, a_max")
    margin = positive("margin", margin)
    if margin > 1.0:
        raise ParameterError(f"margin = {margin} must be in (0, 1] (a fraction of the limits)")
    tau = None if tau_max is None else positive_vector("tau_max", tau_max, n)
    vm = None if v_max is None else margin * positive_vector("v_max", v_max, n)
    am = None if a_max is None else margin * positive_vector("a_max", a_max, n)
    logging.getLogger("toppra").setLevel(logging.ERROR)
    ss = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(wp, axis=0), axis=1))])
    path = toppra.SplineInterpolator(ss / ss[-1], wp)
    constraints: list[Any] = []
    interpolation = tc.DiscretizationType.Interpolation
    if tau is not None:
        model, data = robot.model, robot.model.createData()

        def inv_dyn(q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
            return pin.rnea(model, data, np.asarray(q, float), np.asarray(v, float), np.asarray(a, float)).copy()

        lim = margin * tau
        constraints.append(
            tc.JointTorqueConstraint(
                inv_dyn,
                np.column_stack([-lim, lim]),
                np.zeros(n),
                discretization_scheme=interpolation,
            )
        )
    if vm is not None:
        constraints.append(tc.JointVelocityConstraint(vm))
    if am is not None:
        constraints.append(tc.JointAccelerationConstraint(am, discretization_scheme=interpolation))
    if gridpoints is None:
        gridpoints = max(400, 100 * (wp.shape[0] - 1))
    if not (isinstance(gridpoints, int) and gridpoints >= 2):
        raise ParameterError(f"gridpoints = {gridpoints!r} must be an integer >= 2")
    grid = np.linspace(0.0, 1.0, gridpoints + 1)
    algo = toppra.algorithm.TOPPRA(constraints, path, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    traj = algo.compute_trajectory(0.0, 0.0)
    if traj is None or not np.isfinite(traj.duration):
        raise PlanningError(
            f"TOPP-RA found no feasible motion along the {wp.shape[0]} waypoints {wp[0].tolist()} -> {wp[-1].tolist()} "
            "under the limits (the arm cannot hold itself somewhere on the path?)"
        )
    limits = {
        "tau_max": None if tau is None else (margin * tau).tolist(),
        "v_max": None if vm is None else vm.tolist(),
        "a_max": None if am is None else am.tolist(),
    }
    ref = RetimedPath(traj, wp, None, limits)
    if tau is None:
        return ref
    check_dt = positive("check_dt", check_dt)
    if check_dt > 1e-3:
        raise ParameterError(f"check_dt = {check_dt} s must be <= 1e-3 (the plant check runs RK4 at <= 1 ms)")
    err, final, vplant, sat = check_on_plant(robot, ref, tau, dt=check_dt)
    s = ref.sample_many(np.linspace(0.0, ref.duration, max(2, int(np.ceil(ref.duration / check_dt)) + 1)))
    data = robot.model.createData()
    torque = np.array([pin.rnea(robot.model, data, p, v, a) for p, v, a in zip(s.pos, s.vel, s.acc, strict=True)])
    tau_ex = float(np.max(np.abs(torque) - margin * tau))
    v_ex = float(np.max(np.abs(s.vel) - vm)) if vm is not None else -np.inf
    check = PlantCheck(check_dt, tau_ex, v_ex, -np.inf, err, final, vplant, sat)
    if err > tolerance or final > tolerance:
        raise PlanningError(
            f"retime_waypoints: the plant (RK4 at {check_dt:g} s, torques saturated at tau_max) cannot follow the "
            f"{ref.duration:.4g} s motion: max deviation {err:.3g} rad, final error {final:.3g} rad "
            f"> {tolerance:g} rad "
            "(a motion at the limits leaves feedback no room: use margin < 1)"
        )
    return RetimedPath(traj, wp, check, limits)


class SampledReference(ClampedReference):
    """A trajectory through samples t (K,), q (K, n) and optionally v, a (K, n): the piecewise polynomial that
    matches every given derivative at every sample (module docstring). Time is shifted so that it starts at 0."""

    def __init__(
        self, t: npt.ArrayLike, q: npt.ArrayLike, v: npt.ArrayLike | None = None, a: npt.ArrayLike | None = None
    ) -> None:
        from scipy.interpolate import BPoly

        ts = np.asarray(t, float).reshape(-1)
        qs = np.asarray(q, float)
        if qs.ndim == 1:
            qs = qs[:, None]
        if ts.size < 2 or qs.shape[0] != ts.size:
            raise ParameterError(f"samples: t has {ts.size} values and q {qs.shape[0]} rows; need the same, >= 2")
        if not np.all(np.diff(ts) > 0):
            raise ParameterError("samples: t must be strictly increasing")
        orders = [qs]
        for name, x in (("v", v), ("a", a)):
            if x is None:
                break
            arr = np.asarray(x, float).reshape(qs.shape) if np.size(x) == qs.size else None
            if arr is None:
                raise ParameterError(f"samples: {name} has {np.size(x)} values, expected {qs.size} (like q)")
            orders.append(arr)
        if a is not None and v is None:
            raise ParameterError("samples: a needs v")
        data = np.stack(orders, axis=1)  # (K, orders, n)
        if not np.all(np.isfinite(data)) or not np.all(np.isfinite(ts)):
            raise ParameterError("samples contain NaN or inf")
        self._t0 = float(ts[0])
        self._polys = [BPoly.from_derivatives(ts - ts[0], data[:, :, j]) for j in range(qs.shape[1])]
        self.orders = len(orders)  # 1: q only, 2: q and v, 3: q, v and a
        super().__init__(qs[0].copy(), qs[-1].copy(), float(ts[-1] - ts[0]))

    def _inside(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        out = [np.column_stack([p(ts, nu=d) for p in self._polys]) for d in (0, 1, 2)]
        return out[0], out[1], out[2]


def _table(path: Path, what: str) -> np.ndarray:
    """The numbers of a .csv (a non-numeric first row is a header; # starts a comment)."""
    try:
        lines = [ln.split("#", 1)[0].strip() for ln in path.read_text().splitlines()]
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read the {what} ({exc.strerror})") from None
    rows = [ln for ln in lines if ln]
    out = []
    for i, ln in enumerate(rows):
        try:
            out.append([float(x) for x in ln.replace(";", ",").split(",")])
        except ValueError:
            if i == 0:
                continue  # a header
            raise ParameterError(f"{path}: row {i + 1} of the {what} is not numbers: {ln!r}") from None
    if not out or len({len(r) for r in out}) != 1:
        raise ParameterError(
            f"{path}: the {what} need rows of the same number of values (got {sorted({len(r) for r in out})})"
        )
    return np.array(out)


def _npz(path: Path, what: str) -> Any:
    try:
        z = np.load(path)
    except (OSError, ValueError) as exc:
        raise ParameterError(f"{path}: cannot read the {what} ({exc})") from None
    if not isinstance(z, np.lib.npyio.NpzFile):  # a .npy (one unnamed array) under an .npz name
        raise ParameterError(f"{path}: the {what} need an .npz archive of named arrays (np.savez), not one array")
    return z


def load_waypoints(path: str | Path, n: int) -> np.ndarray:
    """(K, n) waypoints from a .csv (n values per row) or a .npz (array ``waypoints``)."""
    p = Path(path)
    if p.suffix == ".npz":
        z = _npz(p, "waypoints")
        if "waypoints" not in z:
            raise ParameterError(f"{p}: no array 'waypoints' (has {sorted(z.files)})")
        wp = np.asarray(z["waypoints"], float)
    elif p.suffix == ".csv":
        wp = _table(p, "waypoints")
    else:
        raise ParameterError(f"{p}: waypoints are read from .csv or .npz, not '{p.suffix}'")
    if wp.ndim != 2 or wp.shape[1] != n:
        raise ParameterError(f"{p}: waypoints have {wp.shape[-1]} values per row, expected {n} (one per joint)")
    return wp


def load_samples(path: str | Path, n: int) -> SampledReference:
    """A :class:`SampledReference` from a .npz (``t``, ``q``, optionally ``v``, ``a``) or a .csv (t, then n values
    of q, optionally n of v and n of a per row)."""
    p = Path(path)
    if p.suffix == ".npz":
        z = _npz(p, "samples")
        for name in ("t", "q"):
            if name not in z:
                raise ParameterError(f"{p}: no array '{name}' (has {sorted(z.files)})")
        t = np.asarray(z["t"], float).reshape(-1)
        q = np.asarray(z["q"], float)
        if q.size != t.size * n:
            raise ParameterError(
                f"{p}: q has {q.size} values (shape {list(q.shape)}), expected {t.size} times x {n} joints"
            )
        q = q.reshape(t.size, n)
        v = z["v"] if "v" in z else None
        a = z["a"] if "a" in z else None
        return SampledReference(t, q, v, a)
    if p.suffix != ".csv":
        raise ParameterError(f"{p}: samples are read from .csv or .npz, not '{p.suffix}'")
    tab = _table(p, "samples")
    k = tab.shape[1] - 1
    if k not in (n, 2 * n, 3 * n):
        raise ParameterError(f"{p}: {tab.shape[1]} columns; expected t and {n}, {2 * n} or {3 * n} values (q, v, a)")
    parts = [tab[:, 1 + i * n : 1 + (i + 1) * n] for i in range(k // n)]
    return SampledReference(tab[:, 0], *parts)
