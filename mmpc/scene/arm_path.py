r"""Collision-free arm motion: the direct joint-space segment when it is free, else a path planned by OMPL's
RRT-Connect, shortcut, every kept segment re-checked.

A configuration test ``free(q)`` decides validity (e.g. the arm on a base parked at the standoff pose, checked
against ground, obstacles and itself by a :class:`~mmpc.scene.CollisionScene`). A segment qa -> qb is checked at
configurations no more than ``resolution`` [rad] apart in every joint (:func:`segment_is_free`):
``ceil(max|qb - qa| / resolution)`` steps.

:func:`plan_arm_path`: the direct segment if free; otherwise RRT-Connect in the box of the joint limits
(OMPL's own motion check at the same resolution, relative to the space's extent), OMPL's path simplifier run
to convergence, then a shortcut pass — a seeded generator picks pairs of waypoints and drops those in between
when the segment joining them is free —, then every kept segment is re-checked at ``resolution``
(a :class:`~mmpc.errors.PlanningError` if one fails,
which the shortcut cannot produce but the check states).

A kept path becomes a reference segment by segment: each segment the time-optimal motion along it from rest to
rest (:func:`mmpc.plan.retime_waypoints` on its two ends), chained (:class:`ChainReference`), so the executed
reference stays exactly on the checked segments::

    ChainReference([retime_waypoints(arm, wp[k : k + 2], tau_max=tau, v_max=v) for k in range(len(wp) - 1)])

Stopping at each waypoint is slower than one retiming of the whole path, but that follows a spline through the
waypoints, which leaves the checked segments (to be re-checked on the spline).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from mmpc.errors import ParameterError, PlanningError
from mmpc.plan.trajectory import ClampedReference, Reference, Sample
from mmpc.validate import finite_vector, positive

__all__ = ["ArmPath", "ChainReference", "plan_arm_path", "segment_is_free"]

#: A configuration test: q -> bool.
ConfigCheck = Callable[[np.ndarray], bool]


def segment_is_free(free: ConfigCheck, qa: npt.ArrayLike, qb: npt.ArrayLike, resolution: float) -> bool:
    """Every configuration on qa -> qb, at most ``resolution`` [rad] apart per joint, passes ``free``."""
    a, b = np.asarray(qa, dtype=float), np.asarray(qb, dtype=float)
    n = max(1, int(np.ceil(float(np.abs(b - a).max(initial=0.0)) / resolution)))
    return all(free(a + s * (b - a)) for s in np.linspace(0.0, 1.0, n + 1))


@dataclass(frozen=True)
class ArmPath:
    """Waypoints (k, n) [rad] of a checked piecewise-linear joint path; ``direct``: the segment start -> goal was
    free (no planner); ``seconds``: planning time; ``resolution``: the check's step [rad]."""

    waypoints: np.ndarray
    direct: bool
    seconds: float
    resolution: float


def plan_arm_path(
    free: ConfigCheck,
    q_start: npt.ArrayLike,
    q_goal: npt.ArrayLike,
    lower: npt.ArrayLike,
    upper: npt.ArrayLike,
    *,
    resolution: float = 0.01,
    seed: int = 0,
    time_limit: float = 1.0,
    shortcut_rounds: int = 30,
) -> ArmPath:
    """A collision-free joint path from ``q_start`` to ``q_goal`` within [``lower``, ``upper``] (module docstring).

    Raises:
        PlanningError: the start or the goal is not free, or no path was found within ``time_limit`` [s].
    """
    a = finite_vector("q_start", q_start)
    b = finite_vector("q_goal", q_goal, a.size)
    lo = finite_vector("lower", lower, a.size)
    hi = finite_vector("upper", upper, a.size)
    positive("resolution", resolution)
    t0 = time.perf_counter()
    if not free(a):
        raise PlanningError(f"the arm's start {np.round(a, 4).tolist()} does not pass the check (collision or margin)")
    if not free(b):
        raise PlanningError(f"the arm's goal {np.round(b, 4).tolist()} does not pass the check (collision or margin)")
    if segment_is_free(free, a, b, resolution):
        return ArmPath(np.vstack([a, b]), True, time.perf_counter() - t0, resolution)
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed) + 1)  # OMPL takes seeds > 0
    n = a.size
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(min(lo[i], a[i], b[i])))
        bounds.setHigh(i, float(max(hi[i], a[i], b[i])))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda s: bool(free(np.array([s[i] for i in range(n)]))))
    si.setStateValidityCheckingResolution(min(0.5, resolution / space.getMaximumExtent()))
    si.setup()
    try:
        start, goal = si.allocState(), si.allocState()
        for i in range(n):
            start[i], goal[i] = float(a[i]), float(b[i])
        ss = og.SimpleSetup(si)
        ss.setStartAndGoalStates(start, goal)
        ss.setPlanner(og.RRTConnect(si))
        solved = ss.solve(float(time_limit))
        if not solved or not ss.haveExactSolutionPath():
            raise PlanningError(
                f"no collision-free arm motion from {np.round(a, 3).tolist()} to {np.round(b, 3).tolist()} "
                f"found in {time_limit:g} s (RRT-Connect)"
            )
        # OMPL's shortcutting and vertex reduction (checked motions) until no improvement: a time budget would make
        # the path depend on the machine's load (a loaded CI host returned a different path for the same seed)
        ss.simplifySolution()
        path = ss.getSolutionPath()
        wp = np.array([[path.getState(k)[i] for i in range(n)] for k in range(path.getStateCount())])
    finally:
        si.setStateValidityChecker(lambda s: True)  # breaks the Python <-> OMPL reference cycle
    wp = _shortcut(free, wp, resolution, np.random.default_rng(seed), shortcut_rounds)
    for k in range(len(wp) - 1):
        if not segment_is_free(free, wp[k], wp[k + 1], resolution):
            raise PlanningError(f"the arm path's segment {k} fails its re-check at {resolution:g} rad")
    return ArmPath(wp, False, time.perf_counter() - t0, resolution)


def _shortcut(
    free: ConfigCheck, wp: np.ndarray, resolution: float, rng: np.random.Generator, rounds: int
) -> np.ndarray:
    pts = [p for p in wp]
    for _ in range(rounds):
        if len(pts) <= 2:
            break
        i, j = sorted(rng.choice(len(pts), size=2, replace=False))
        if j - i < 2:
            continue
        if segment_is_free(free, pts[i], pts[j], resolution):
            pts = pts[: i + 1] + pts[j:]
    return np.array(pts)


class ChainReference(ClampedReference):
    """References played one after the other (each from rest to rest): t in [T_0 + ... + T_{k-1}, ... + T_k]
    samples the k-th at t minus its start."""

    def __init__(self, parts: Sequence[Reference]) -> None:
        if not parts:
            raise ParameterError("a chain needs at least one reference")
        self.parts = tuple(parts)
        self._starts = np.concatenate([[0.0], np.cumsum([p.duration for p in self.parts])])
        first, last = self.parts[0].sample(0.0).pos, self.parts[-1].sample(self.parts[-1].duration + 1.0).pos
        super().__init__(np.asarray(first, dtype=float), np.asarray(last, dtype=float), float(self._starts[-1]))

    def _at(self, t: float) -> Sample:
        k = int(np.clip(np.searchsorted(self._starts, t, side="right") - 1, 0, len(self.parts) - 1))
        return self.parts[k].sample(t - self._starts[k])

    def _inside(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        out = [self._at(float(t)) for t in ts]
        return np.array([s.pos for s in out]), np.array([s.vel for s in out]), np.array([s.acc for s in out])
