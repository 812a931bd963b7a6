r"""Base paths around obstacles: OMPL over the base's SE(2) configuration space, and the reference of the tracked
point C along the path.

:func:`plan_base_path` plans the pose (x, y, θ) of the base frame from a start to a goal pose, every pose valid
when the whole robot (footprint and the arm in its posture in ``q_template``) keeps ``margin`` [m] from the
obstacles (:class:`~mmpc.scene.CollisionScene`, obstacle pairs only: with the arm fixed on a base that moves on
flat ground, the ground and self distances do not change). The space is OMPL's Dubins space (forward only, turning
radius ``turning_radius``) for a differential drive whose tracked point C is ahead of the axle — C's zero dynamics
(the heading) are stable driving forwards only —, Reeds–Shepp (``"reeds_shepp"``) when reversing is wanted, and
plain SE(2) (``"se2"``) for a holonomic base. The planner is RRT-Connect, run ``attempts`` times (each solution
simplified by OMPL's path simplifier until it stops improving) and the shortest kept — RRT-Connect alone returns
the first path it finds, often a detour —; the result is interpolated at ``resolution`` [m] and every pose re-
checked (a :class:`~mmpc.errors.PlanningError` if one fails). OMPL's random generator is seeded with ``seed``
(``ompl.util.RNG.setSeed``) before every call, so a plan is reproducible.

:class:`PathReference` maps a time law of the arc length s(t) (constant speed in a given time, as the thesis's
line eq. 4.17, or ruckig's jerk-limited profile under v/a/j limits) onto C's path, interpolated by a cubic
spline of the arc length: pos = c(s), vel = c'(s) ṡ, acc = c''(s) ṡ² + c'(s) s̈. Given the path's headings
(a holonomic base, planned in SE(2)), :meth:`PathReference.heading_reference` is the heading along the path with
the same time law — θ(s) a cubic spline of the unwrapped headings through the planned poses, θ̇ = θ'(s) ṡ,
θ̈ = θ''(s) ṡ² + θ'(s) s̈ —, so a base that tracks C and its heading (:class:`~mmpc.control.pose_tracking.
PoseTracking`) drives the poses that were checked.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
from scipy.interpolate import CubicSpline

from mmpc.errors import ParameterError, PlanningError
from mmpc.plan.trajectory import ClampedReference, RuckigProfile, Sample
from mmpc.validate import finite_vector, positive

__all__ = [
    "SPACES",
    "BasePath",
    "PathHeading",
    "PathReference",
    "plan_base_path",
    "segment_is_free",
    "tracked_point_path",
]

SPACES = ("dubins", "reeds_shepp", "se2")
#: A pose validity test: (x, y, θ) -> bool.
PoseCheck = Callable[[float, float, float], bool]


@dataclass(frozen=True)
class BasePath:
    """A planned base path: poses (n, 3) [m, m, rad] at most ``resolution`` apart, its length [m], the planning
    time [s], the space and whether the straight segment was used (no planner needed)."""

    poses: np.ndarray
    length: float
    seconds: float
    space: str
    straight: bool


def segment_is_free(check: PoseCheck, start: npt.ArrayLike, goal: npt.ArrayLike, resolution: float) -> bool:
    """Every pose on the straight segment start -> goal (heading along it) at ``resolution`` [m] passes ``check``."""
    a = finite_vector("start", start, 2)
    b = finite_vector("goal", goal, 2)
    d = b - a
    n = max(2, int(np.ceil(float(np.linalg.norm(d)) / resolution)) + 1)
    th = float(np.arctan2(d[1], d[0]))
    pts = a + np.linspace(0.0, 1.0, n)[:, None] * d
    return all(check(float(x), float(y), th) for x, y in pts)


def plan_base_path(
    check: PoseCheck,
    start: npt.ArrayLike,
    goal: npt.ArrayLike,
    bounds: tuple[float, float, float, float],
    *,
    space: Literal["dubins", "reeds_shepp", "se2"] = "dubins",
    turning_radius: float = 1.0,
    resolution: float = 0.05,
    seed: int = 0,
    time_limit: float = 1.0,
    attempts: int = 5,
) -> BasePath:
    """Plan a path of poses from ``start`` to ``goal`` (x, y, θ) within ``bounds`` (x_min, x_max, y_min, y_max)
    whose poses all pass ``check`` (module docstring).

    Raises:
        PlanningError: the start or the goal fails ``check``, or none of the ``attempts`` finds a path within its
            ``time_limit`` [s] (the message says which).
    """
    import time

    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    s0 = finite_vector("start", start, 3)
    s1 = finite_vector("goal", goal, 3)
    positive("resolution", resolution)
    positive("time_limit", time_limit)
    if space not in SPACES:
        raise ParameterError(f"space {space!r} is not one of {', '.join(SPACES)}")
    if not check(*s0):
        raise PlanningError(
            f"the base's start pose {np.round(s0, 4).tolist()} fails the check (a collision or the margin)"
        )
    if not check(*s1):
        raise PlanningError(
            f"the base's goal pose {np.round(s1, 4).tolist()} fails the check (a collision or the margin)"
        )
    t0 = time.perf_counter()
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed) + 1)  # OMPL takes seeds > 0
    if space == "dubins":
        sp = ob.DubinsStateSpace(positive("turning_radius", turning_radius))
    elif space == "reeds_shepp":
        sp = ob.ReedsSheppStateSpace(positive("turning_radius", turning_radius))
    else:
        sp = ob.SE2StateSpace()
    b = ob.RealVectorBounds(2)
    b.setLow(0, bounds[0])
    b.setHigh(0, bounds[1])
    b.setLow(1, bounds[2])
    b.setHigh(1, bounds[3])
    sp.setBounds(b)
    si = ob.SpaceInformation(sp)
    si.setStateValidityChecker(lambda s: bool(check(s.getX(), s.getY(), s.getYaw())))
    extent = max(bounds[1] - bounds[0], bounds[3] - bounds[2])
    si.setStateValidityCheckingResolution(min(0.5, resolution / extent))
    si.setup()
    try:
        a, g = si.allocState(), si.allocState()
        for st, v in ((a, s0), (g, s1)):
            st.setX(float(v[0]))
            st.setY(float(v[1]))
            st.setYaw(float(v[2]))
        best: tuple[float, np.ndarray, int] | None = None
        # every attempt runs, each with its own time limit: RRT-Connect stops at its first solution, so the result
        # depends on the seed only (a shared wall-clock budget would make the number of attempts, and so the path,
        # depend on the machine's load); the limit only bounds an attempt that finds nothing
        for attempt in range(attempts):
            ss = og.SimpleSetup(si)
            ss.setStartAndGoalStates(a, g)
            ss.setPlanner(og.RRTConnect(si))
            solved = ss.solve(float(time_limit))
            if not solved or not ss.haveExactSolutionPath():
                continue
            ss.simplifySolution()  # until no improvement: deterministic given the seed
            path = ss.getSolutionPath()
            if best is None or path.length() < best[0]:
                n = max(2, int(np.ceil(path.length() / resolution)) + 1)
                path.interpolate(n)
                found = [
                    [path.getState(i).getX(), path.getState(i).getY(), path.getState(i).getYaw()]
                    for i in range(path.getStateCount())
                ]
                best = (path.length(), np.array(found), attempt + 1)
        if best is None:
            raise PlanningError(
                f"no collision-free base path from {np.round(s0, 3).tolist()} to {np.round(s1, 3).tolist()} "
                f"found in {attempts} attempts of {time_limit:g} s ({space}, turning radius {turning_radius:g} m)"
            )
        poses: np.ndarray = best[1]
    finally:
        si.setStateValidityChecker(lambda s: True)  # breaks the Python <-> OMPL reference cycle
    bad = [i for i, p in enumerate(poses) if not check(float(p[0]), float(p[1]), float(p[2]))]
    if bad:
        raise PlanningError(f"the planned base path fails the re-check at {np.round(poses[bad[0]], 3).tolist()}")
    length = float(np.sum(np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1)))
    return BasePath(poses, length, time.perf_counter() - t0, space, False)


def tracked_point_path(poses: np.ndarray, offset: npt.ArrayLike) -> np.ndarray:
    """The path (n, 2) of the point at ``offset`` (body frame [m]) of each pose (x, y, θ)."""
    c = finite_vector("offset", offset, 2)
    th = poses[:, 2]
    x = poses[:, 0] + np.cos(th) * c[0] - np.sin(th) * c[1]
    y = poses[:, 1] + np.sin(th) * c[0] + np.cos(th) * c[1]
    return np.column_stack([x, y])


class PathReference(ClampedReference):
    """A 2-D reference along a path (points (n, 2) [m]) with the arc-length time law s(t) (module docstring).

    Exactly one of ``duration`` [s] (constant speed, as the thesis's line) or ``limits`` (v_max [m/s], a_max
    [m/s²], j_max [m/s³]: ruckig, at rest at both ends; ``duration`` is then a minimum, ``min_duration``).
    ``headings`` (n,) [rad]: the heading at each point (a planned SE(2) path), for :meth:`heading_reference`.
    Points closer than 1e-9 m to the previous one are dropped (with their headings: a turn in place has no arc
    length to spread over, so the heading change is then refused).
    """

    def __init__(
        self,
        points: npt.ArrayLike,
        duration: float | None = None,
        limits: tuple[float, float, float] | None = None,
        *,
        min_duration: float | None = None,
        headings: npt.ArrayLike | None = None,
    ) -> None:
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2 or not np.all(np.isfinite(pts)):
            raise ParameterError("path points must be a finite (n >= 2, 2) array")
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        keep = np.concatenate([[True], seg > 1e-9])
        pts = pts[keep]
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        if s[-1] <= 0.0:
            raise ParameterError("the path has zero length")
        self.headings: np.ndarray | None = None
        if headings is not None:
            th = np.asarray(headings, dtype=float)
            if th.shape != (keep.size,) or not np.all(np.isfinite(th)):
                raise ParameterError(f"headings must be {keep.size} finite numbers (one per path point) [rad]")
            th = np.unwrap(th)
            turn = np.abs(np.diff(th))
            if np.any(turn[~keep[1:]] > 1e-9):
                raise ParameterError("the path turns in place (a heading change with no arc length)")
            self.headings = th[keep]
        self.points, self.arc_length = pts, s
        self.length = float(s[-1])
        self._curve = CubicSpline(s, pts, axis=0, bc_type="natural")
        self._d1, self._d2 = self._curve.derivative(1), self._curve.derivative(2)
        self._coef = self._curve.c  # (4, pieces, 2): the cubic of each piece in (s - s_i)
        self._profile: RuckigProfile | None = None
        if (duration is None) == (limits is None):
            raise ParameterError("PathReference needs exactly one of duration or limits")
        if limits is not None:
            self._profile = RuckigProfile([0.0], [self.length], *limits, min_duration=min_duration)
            T = self._profile.duration
        else:
            T = positive("duration", float(duration))  # type: ignore[arg-type]  # not None here
        super().__init__(pts[0].copy(), pts[-1].copy(), T)

    def heading_reference(self) -> PathHeading | None:
        """The heading along the path with this reference's time law (module docstring); ``None`` without
        ``headings``."""
        return None if self.headings is None else PathHeading(self, self.headings)

    def arc_length_at(self, t: float) -> tuple[float, float, float]:
        """s(t) [m] (clamped to the path), ṡ [m/s], s̈ [m/s²] at 0 <= t <= duration."""
        if self._profile is None:
            s, ds, dds = t * self.length / self._duration, self.length / self._duration, 0.0
        else:
            p, v, a = self._profile.trajectory.at_time(t)
            s, ds, dds = p[0], v[0], a[0]
        return min(max(s, 0.0), self.length), ds, dds

    def _law(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._profile is None:
            v = self.length / self._duration
            return ts * v, np.full_like(ts, v), np.zeros_like(ts)
        smp = self._profile.sample_many(ts)
        return smp.pos[:, 0], smp.vel[:, 0], smp.acc[:, 0]

    def _at(self, t: float) -> Sample:
        """One sample: the spline's piece evaluated directly (the closed loop calls this every control step)."""
        s, ds, dds = self.arc_length_at(t)
        x = self.arc_length
        i = min(max(int(np.searchsorted(x, s, side="right")) - 1, 0), x.size - 2)
        h = s - x[i]
        c0, c1, c2, c3 = self._coef[:, i]
        pos = ((c0 * h + c1) * h + c2) * h + c3
        d1 = (3.0 * c0 * h + 2.0 * c1) * h + c2
        d2 = 6.0 * c0 * h + 2.0 * c1
        return Sample(pos, d1 * ds, d2 * ds * ds + d1 * dds)

    def _inside(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s, ds, dds = self._law(ts)
        s = np.clip(s, 0.0, self.length)
        d1, d2 = self._d1(s), self._d2(s)
        return self._curve(s), d1 * ds[:, None], d2 * (ds**2)[:, None] + d1 * dds[:, None]


class PathHeading(ClampedReference):
    """The heading [rad] along a :class:`PathReference`'s path, with its time law (dimension 1; module docstring):
    θ(t) = θ(s(t)), a cubic spline (natural) of the unwrapped headings over the path's arc length."""

    def __init__(self, path: PathReference, headings: npt.ArrayLike) -> None:
        th = np.asarray(headings, dtype=float)
        if th.shape != path.arc_length.shape:
            raise ParameterError(f"PathHeading: {th.size} headings for {path.arc_length.size} path points")
        self.path = path
        self._curve = CubicSpline(path.arc_length, th, bc_type="natural")
        self._d1, self._d2 = self._curve.derivative(1), self._curve.derivative(2)
        super().__init__(th[:1].copy(), th[-1:].copy(), path.duration)

    def _at(self, t: float) -> Sample:
        s, ds, dds = self.path.arc_length_at(t)
        d1, d2 = float(self._d1(s)), float(self._d2(s))
        return Sample(np.array([float(self._curve(s))]), np.array([d1 * ds]), np.array([d2 * ds * ds + d1 * dds]))

    def _inside(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s, ds, dds = self.path._law(ts)
        s = np.clip(s, 0.0, self.path.length)
        d1, d2 = self._d1(s), self._d2(s)
        return self._curve(s)[:, None], (d1 * ds)[:, None], (d2 * ds**2 + d1 * dds)[:, None]
