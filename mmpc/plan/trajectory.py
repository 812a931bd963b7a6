"""References a controller tracks: ``sample(t) -> (pos, vel, acc)`` for any t, vectorized ``sample_many``.

Every reference holds its start before t = 0 and its goal after its ``duration``, at rest there (vel = acc =
0), so a closed loop may sample it past the end while it settles.

- :class:`StraightLine`: the thesis's constant-speed line x = a t + b (eq. 4.17-4.18, section 3.5), or its
  quintic "smoothstep" variant (zero velocity and acceleration at both ends).
- :class:`JointSetpoint`: a constant set point (the arm's desired posture, section 4.6).
- :class:`RuckigProfile`: a time-optimal jerk-limited profile in n dimensions (ruckig, offline).
- :class:`RuckigLine`: a 1-DOF ruckig profile of the arc length mapped onto the segment start -> goal, so the
  path stays exactly on the line (what the base tracks from A to M).

Ruckig profiles are evaluated exactly, per call, with ``Trajectory.at_time`` (measured: 1.1 us raw, 6 us per
``sample`` with the array conversions, against 70 us for ``np.interp`` of 6 DOF on a precomputed 10⁴-point
grid; ``sample_many`` of 10⁴ times takes 35 ms, vectorized grid interpolation 1 ms but only approximate), so
no grid is precomputed (docs/reproduction.md).
"""

from __future__ import annotations

from typing import Literal, NamedTuple, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt
import ruckig

from mmpc.errors import ParameterError, PlanningError
from mmpc.validate import finite_vector, positive, positive_vector

__all__ = ["JointSetpoint", "Reference", "RuckigLine", "RuckigProfile", "Sample", "StraightLine"]


class Sample(NamedTuple):
    """Reference position, velocity and acceleration: (dim,) arrays for one t, (len(ts), dim) for many."""

    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray


@runtime_checkable
class Reference(Protocol):
    """What a phase hands its controller: a reference defined for every t [s]."""

    @property
    def dim(self) -> int: ...

    @property
    def duration(self) -> float: ...  # [s] after which the reference rests at its goal

    def sample(self, t: float) -> Sample: ...

    def sample_many(self, ts: npt.ArrayLike) -> Sample: ...


def _times(ts: npt.ArrayLike) -> np.ndarray:
    arr = np.asarray(ts, dtype=float).reshape(-1)
    if not np.all(np.isfinite(arr)):
        raise ParameterError("sample times must be finite (no NaN/inf)")
    return arr


class ClampedReference:
    """Base class of the references here (a :class:`Reference`): rest at ``start`` before 0 and at ``goal``
    after ``duration``; a subclass defines ``_inside(ts)`` (positions, velocities, accelerations for
    0 <= t <= duration)."""

    def __init__(self, start: np.ndarray, goal: np.ndarray, duration: float) -> None:
        self._start = start
        self._goal = goal
        self._duration = float(duration)
        self._vdim = int(start.size)  # size of vel/acc: nv, which differs from nq on some joint spaces

    @property
    def dim(self) -> int:
        return int(self._start.size)

    @property
    def duration(self) -> float:
        return self._duration

    @property
    def start(self) -> np.ndarray:
        return self._start.copy()

    @property
    def goal(self) -> np.ndarray:
        return self._goal.copy()

    def constant_goal(self) -> np.ndarray | None:
        """The position when it is the same for every t (a set point), else ``None`` (a fused loop's capability)."""
        return None

    def _inside(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def _at(self, t: float) -> Sample:
        """One sample for 0 <= t <= duration (override for a faster scalar path)."""
        p, v, a = self._inside(np.array([t]))
        return Sample(p[0], v[0], a[0])

    def sample(self, t: float) -> Sample:
        t = float(t)
        if not np.isfinite(t):
            raise ParameterError(f"sample time t = {t} must be finite")
        if t < 0.0 or t > self._duration:
            return Sample((self._start if t < 0.0 else self._goal).copy(), np.zeros(self._vdim), np.zeros(self._vdim))
        return self._at(t)

    def sample_many(self, ts: npt.ArrayLike) -> Sample:
        ts = _times(ts)
        pos = np.empty((ts.size, self.dim))
        vel = np.zeros((ts.size, self._vdim))
        acc = np.zeros((ts.size, self._vdim))
        before, after = ts < 0.0, ts > self._duration
        inside = ~(before | after)
        pos[before] = self._start
        pos[after] = self._goal
        if np.any(inside):
            pos[inside], vel[inside], acc[inside] = self._inside(ts[inside])
        return Sample(pos, vel, acc)


class StraightLine(ClampedReference):
    """From ``start`` to ``goal`` in ``duration`` [s] along the segment (eq. 4.17-4.18, section 3.5).

    ``profile="linear"`` is the thesis's constant speed, x(t) = a t + b with a = (goal - start)/T, b = start
    (the velocity jumps at both ends); ``"quintic"`` is the smoothstep s(τ) = 10τ³ - 15τ⁴ + 6τ⁵, τ = t/T,
    at rest with zero acceleration at both ends (peak speed 1.875 |goal - start| / T).
    """

    def __init__(
        self,
        start: npt.ArrayLike,
        goal: npt.ArrayLike,
        duration: float,
        profile: Literal["linear", "quintic"] = "linear",
    ) -> None:
        p0 = finite_vector("start", start)
        p1 = finite_vector("goal", goal, p0.size)
        if profile not in ("linear", "quintic"):
            raise ParameterError(f"profile = {profile!r} is not 'linear' or 'quintic'")
        super().__init__(p0, p1, positive("duration", duration))
        self.profile = profile

    @property
    def slope(self) -> np.ndarray:
        """a [m/s] of x = a t + b (eq. 4.17): the constant velocity of the linear profile."""
        return (self._goal - self._start) / self._duration

    @property
    def offset(self) -> np.ndarray:
        """b [m] of x = a t + b (eq. 4.17): the start."""
        return self._start.copy()

    def _at(self, t: float) -> Sample:
        T, delta = self._duration, self._goal - self._start
        tau = t / T
        if self.profile == "linear":
            return Sample(self._start + tau * delta, delta / T, np.zeros(self.dim))
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
        ds = 30.0 * tau**2 * (1.0 - tau) ** 2 / T
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / T**2
        return Sample(self._start + s * delta, ds * delta, dds * delta)

    def line_terms(self) -> tuple[np.ndarray, np.ndarray, float, bool] | None:
        """(start, goal, duration, quintic) for a kernel that evaluates :meth:`sample` as written here (a fast path's
        capability, mmpc.sim.native_base); ``None`` in a subclass that overrides ``sample`` or ``_at``."""
        cls = type(self)
        if cls.sample is not ClampedReference.sample or cls._at is not StraightLine._at or self.dim != 2:
            return None
        return self._start.copy(), self._goal.copy(), self._duration, self.profile == "quintic"

    def _inside(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        T = self._duration
        tau = ts / T
        if self.profile == "linear":
            s, ds, dds = tau, np.full_like(tau, 1.0 / T), np.zeros_like(tau)
        else:
            s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
            ds = 30.0 * tau**2 * (1.0 - tau) ** 2 / T
            dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / T**2
        delta = self._goal - self._start
        return self._start + s[:, None] * delta, ds[:, None] * delta, dds[:, None] * delta


class JointSetpoint(ClampedReference):
    """A constant set point ``q_goal`` (zero velocity and acceleration; duration 0).

    ``nv`` is the size of the velocity and acceleration when it differs from that of ``q_goal`` (a robot with
    continuous joints or a free-flyer base has nq > nv); default: ``q_goal.size``.
    """

    def __init__(self, q_goal: npt.ArrayLike, nv: int | None = None) -> None:
        q = finite_vector("q_goal", q_goal)
        super().__init__(q, q, 0.0)
        if nv is not None:
            if int(nv) < 1:
                raise ParameterError(f"nv = {nv} must be >= 1")
            self._vdim = int(nv)

    def _at(self, t: float) -> Sample:
        return Sample(self._goal.copy(), np.zeros(self._vdim), np.zeros(self._vdim))

    def constant_goal(self) -> np.ndarray | None:
        """``q_goal``, which every sample returns (zero velocity and acceleration); ``None`` in a subclass that
        overrides ``sample`` or ``_at`` (a fused loop would not call them): override ``constant_goal`` too."""
        cls = type(self)
        if cls.sample is not ClampedReference.sample or cls._at is not JointSetpoint._at:
            return None
        return self._goal.copy()

    def _inside(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        zeros = np.zeros((ts.size, self._vdim))
        return np.tile(self._goal, (ts.size, 1)), zeros, zeros.copy()


def _solve_ruckig(
    start: np.ndarray,
    goal: np.ndarray,
    v_max: np.ndarray,
    a_max: np.ndarray,
    j_max: np.ndarray,
    v0: np.ndarray,
    a0: np.ndarray,
    min_duration: float | None,
) -> ruckig.Trajectory:
    n = start.size
    inp = ruckig.InputParameter(n)
    inp.current_position, inp.target_position = start.tolist(), goal.tolist()
    inp.current_velocity, inp.current_acceleration = v0.tolist(), a0.tolist()
    inp.target_velocity, inp.target_acceleration = [0.0] * n, [0.0] * n
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = v_max.tolist(), a_max.tolist(), j_max.tolist()
    if min_duration is not None:
        inp.minimum_duration = positive("min_duration", min_duration, allow_zero=True)
    traj = ruckig.Trajectory(n)
    try:
        result = ruckig.Ruckig(n).calculate(inp, traj)
    except ruckig.RuckigError as exc:
        raise PlanningError(f"ruckig rejected the profile {start.tolist()} -> {goal.tolist()}: {exc}") from None
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise PlanningError(f"ruckig found no profile {start.tolist()} -> {goal.tolist()}: {result}")
    return traj


class RuckigProfile(ClampedReference):
    """Time-optimal jerk-limited profile from ``start`` to ``goal`` (at rest), by ruckig, offline.

    Args:
        start, goal: (n,) positions.
        v_max, a_max, j_max: velocity, acceleration and jerk limits, a scalar or one per dimension (> 0).
        v0, a0: initial velocity and acceleration (default zero).
        min_duration: stretch the profile to at least this duration [s].

    The dimensions are time-synchronized (they all arrive together); ``duration`` is the profile's length.

    Raises:
        ParameterError: a limit <= 0 or NaN/inf (the message names it, e.g. ``a_max[1]``), a bad vector.
        PlanningError: ruckig finds no profile.
    """

    def __init__(
        self,
        start: npt.ArrayLike,
        goal: npt.ArrayLike,
        v_max: npt.ArrayLike,
        a_max: npt.ArrayLike,
        j_max: npt.ArrayLike,
        v0: npt.ArrayLike | None = None,
        a0: npt.ArrayLike | None = None,
        *,
        min_duration: float | None = None,
    ) -> None:
        p0 = finite_vector("start", start)
        n = p0.size
        p1 = finite_vector("goal", goal, n)
        self.v_max = positive_vector("v_max", v_max, n)
        self.a_max = positive_vector("a_max", a_max, n)
        self.j_max = positive_vector("j_max", j_max, n)
        v0_ = np.zeros(n) if v0 is None else finite_vector("v0", v0, n)
        a0_ = np.zeros(n) if a0 is None else finite_vector("a0", a0, n)
        self.trajectory = _solve_ruckig(p0, p1, self.v_max, self.a_max, self.j_max, v0_, a0_, min_duration)
        super().__init__(p0, p1, self.trajectory.duration)

    def _at(self, t: float) -> Sample:
        p, v, a = self.trajectory.at_time(t)
        return Sample(np.array(p), np.array(v), np.array(a))

    def _inside(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        at_time = self.trajectory.at_time
        out = np.array([at_time(t) for t in ts.tolist()])  # (len(ts), 3, dim)
        return out[:, 0], out[:, 1], out[:, 2]


class RuckigLine(ClampedReference):
    """A 1-DOF ruckig profile of the arc length s in [0, |goal - start|], mapped onto the segment.

    pos = start + s u, vel = ṡ u, acc = s̈ u with u the unit direction: the path is exactly the line, and the
    speed, tangential acceleration and jerk respect ``v_max`` [m/s], ``a_max`` [m/s²], ``j_max`` [m/s³].
    ``v0``, ``a0`` are the initial speed and tangential acceleration along the line.
    """

    def __init__(
        self,
        start: npt.ArrayLike,
        goal: npt.ArrayLike,
        v_max: float,
        a_max: float,
        j_max: float,
        v0: float = 0.0,
        a0: float = 0.0,
        *,
        min_duration: float | None = None,
    ) -> None:
        p0 = finite_vector("start", start)
        p1 = finite_vector("goal", goal, p0.size)
        delta = p1 - p0
        self.length = float(np.linalg.norm(delta))  # [m]
        self.direction = delta / self.length if self.length > 0.0 else np.zeros_like(delta)
        self.arc = RuckigProfile(
            [0.0],
            [self.length],
            positive("v_max", v_max),
            positive("a_max", a_max),
            positive("j_max", j_max),
            finite_vector("v0", v0, 1),
            finite_vector("a0", a0, 1),
            min_duration=min_duration,
        )
        super().__init__(p0, p1, self.arc.duration)

    def _at(self, t: float) -> Sample:
        s, ds, dds = (x[0] for x in self.arc.trajectory.at_time(t))
        u = self.direction
        return Sample(self._start + s * u, ds * u, dds * u)

    def _inside(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s, ds, dds = self.arc._inside(ts)
        u = self.direction
        return self._start + s * u, ds * u, dds * u
