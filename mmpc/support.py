r"""Tip-over as physics: the ground reaction a wheeled robot's motion needs, its zero-moment point, its support margin.

The Pinocchio plant of a wheeled robot has a planar root: the base cannot pitch or roll, whatever the torques. A
real base (or the MuJoCo plant, :mod:`mmpc.sim.mujoco`) stands on its wheels and casters, which can only push on
the ground. Along a motion (q, v, v̇) of the planar model, the wrench the ground must apply is the rate of the
robot's momentum minus gravity's wrench (Newton–Euler for the whole robot, computed by Pinocchio's centroidal
dynamics, :func:`ground_reaction`):

.. math::
    f = \dot p - m g, \qquad n_O = \dot L_G + c \times f,

with :math:`\dot p, \dot L_G` the rates of the linear momentum and of the angular momentum about the centre of mass
c (``pin.computeCentroidalMomentumTimeVariation``), and :math:`n_O` the moment about the world origin. Its
zero-moment point on the ground z = 0 is :math:`p = (-n_{O,y}, n_{O,x}) / f_z`: the point where the ground's
moment has no horizontal part. Unilateral contacts can produce it only inside the support polygon (the convex hull
of the wheels' and casters' ground contacts, :func:`support_polygon`); the **support margin** is the ZMP's signed
distance to the polygon's edges (:func:`support_trace`: positive inside; negative: the planar plant asks the
ground for a pull, the real base would tip — a wheel or the caster lifts). A robot at rest has its ZMP at its
centre of mass's ground projection; a rigid body of COM height h accelerating at a has it shifted by h a / g
against the acceleration (tests/test_support.py checks both, a free-flyer RNEA of the same robot and the MuJoCo
plant).

:func:`friction_needed` is the ratio of the tangential to the normal ground force (the least friction coefficient
the motion needs, if the wheels shared the tangential load in proportion to their normal forces).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull

from mmpc.errors import ParameterError, RobotLoadError

if TYPE_CHECKING:
    from mmpc.base import DiffDriveModel

__all__ = [
    "CASTER_TOLERANCE",
    "GroundReaction",
    "SupportPolygon",
    "SupportTrace",
    "acceleration_friction_needed",
    "friction_needed",
    "ground_reaction",
    "support_acceleration_limit",
    "support_polygon",
    "support_time_scale",
    "support_trace",
]

#: A base shape whose lowest point is within this height [m] of the ground, with the base level on it, is a caster.
CASTER_TOLERANCE = 1e-3


@dataclass(frozen=True)
class GroundReaction:
    """The ground's wrench on the robot that a motion of the planar model needs, in the world frame.

    Attributes:
        force: f = ṗ − m g [N] (3,).
        moment: n_O, about the world origin [N m] (3,).
        zmp: the zero-moment point on z = 0 [m] (2,); NaN when f_z <= 0 (the robot would leave the ground).
    """

    force: np.ndarray
    moment: np.ndarray
    zmp: np.ndarray


def ground_reaction(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> GroundReaction:
    """The ground reaction of the motion (q, v, a) of ``model`` (any root: the robot's whole momentum rate)."""
    pin.computeCentroidalMomentumTimeVariation(model, data, q, v, a)
    mass = float(data.mass[0])
    c = np.array(data.com[0])
    dh = data.dhg
    f = np.array(dh.linear) - mass * np.asarray(model.gravity.linear)
    n = np.array(dh.angular) + np.cross(c, f)
    zmp = np.array([-n[1], n[0]]) / f[2] if f[2] > 0 else np.full(2, np.nan)
    return GroundReaction(f, n, zmp)


def friction_needed(reaction: GroundReaction) -> float:
    """|f_xy| / f_z: the least friction coefficient the motion needs (inf when f_z <= 0)."""
    f = reaction.force
    return float(math.hypot(f[0], f[1]) / f[2]) if f[2] > 0 else math.inf


@dataclass(frozen=True)
class SupportPolygon:
    """The ground contacts of a wheeled base, in the base frame, and their convex hull.

    Attributes:
        points: (k, 2) contact points [m] in the base frame (the wheels', then the casters').
        names: what each point is (a wheel joint, a caster shape).
        hull: (e, 3) the hull's edges as half-planes a x + b y + c <= 0 inside, (a, b) a unit normal.
    """

    points: np.ndarray
    names: tuple[str, ...]
    hull: np.ndarray

    def margin(self, point_base: np.ndarray) -> float:
        """Signed distance [m] of a point (base frame) to the polygon: the smallest distance to an edge's line,
        positive inside, negative outside (then minus the largest violation of an edge's half-plane)."""
        if not np.all(np.isfinite(point_base)):
            return -math.inf
        return float(-(self.hull[:, :2] @ point_base + self.hull[:, 2]).max())


def _lowest_points(obj: Any) -> np.ndarray:
    """The points of a shape (in its joint's frame) nearest the ground with the joint's frame level."""
    g = obj.geometry
    kind = type(g).__name__
    m = obj.placement
    if kind == "Sphere":
        c = m.translation
        return np.array([[c[0], c[1], c[2] - g.radius]])
    if kind == "Box":
        half = np.asarray(g.halfSide, dtype=float)
    elif kind in ("Cylinder", "Capsule"):
        half = np.array([g.radius, g.radius, g.halfLength + (g.radius if kind == "Capsule" else 0.0)])
    else:
        pts = np.asarray(g.vertices(), dtype=float) @ m.rotation.T + m.translation
        return pts[pts[:, 2] <= pts[:, 2].min() + CASTER_TOLERANCE]
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    pts = corners @ m.rotation.T + m.translation
    return pts[pts[:, 2] <= pts[:, 2].min() + CASTER_TOLERANCE]


def support_polygon(base: DiffDriveModel) -> SupportPolygon:
    """The support polygon of a differential drive standing level on the ground, from its model.

    The driving wheels touch the ground below their centres (the axle line, the wheels' y); a caster is any shape
    of the base body (the URDF's visuals) whose lowest point is within :data:`CASTER_TOLERANCE` of the ground with
    the base frame on it — the rule the MuJoCo plant uses for its frictionless casters.

    Raises:
        RobotLoadError: the robot has no visual geometry, or the contacts do not span a polygon (no caster).
    """
    robot = base.robot
    g = base.geometry
    model = robot.model
    names: list[str] = []
    points: list[tuple[float, float]] = []
    joint_of_v = {model.idx_vs[j]: j for j in range(1, model.njoints)}
    for v, y in zip(base.drive_v_index, g.wheel_y, strict=True):
        names.append(model.names[joint_of_v[v]])
        points.append((g.axle_midpoint[0], y))
    if robot.visual_model is None:
        raise RobotLoadError(f"{robot.source.source}: the support polygon needs the robot's shapes (load its visuals)")
    base_joint = next(j for j in range(1, model.njoints) if model.idx_qs[j] == g.yaw_q_index)  # the base body's
    for obj in robot.visual_model.geometryObjects:
        if obj.parentJoint != base_joint:
            continue
        low = _lowest_points(obj)
        if low.size and float(low[:, 2].min()) <= CASTER_TOLERANCE:
            for p in low:
                names.append(obj.name)
                points.append((float(p[0]), float(p[1])))
    pts = np.array(points, dtype=float)
    try:
        hull = ConvexHull(pts)
    except Exception:  # scipy's QhullError: fewer than 3 points, or all on the axle line
        raise RobotLoadError(
            f"{robot.source.source}: the wheels and casters {sorted(set(names))} span no support polygon "
            "(a differential drive needs a caster: a base shape touching the ground)"
        ) from None
    return SupportPolygon(pts, tuple(names), np.array(hull.equations))


@dataclass(frozen=True)
class SupportTrace:
    """The support margin along a motion.

    Attributes:
        t: (n,) [s].
        margin: (n,) the ZMP's signed distance to the support polygon [m] (negative: the base would tip).
        zmp: (n, 2) the ZMP in the base frame [m].
        normal_force: (n,) the ground's normal force f_z [N].
        friction: (n,) |f_xy| / f_z, the least friction coefficient the motion needs.
    """

    t: np.ndarray
    margin: np.ndarray
    zmp: np.ndarray
    normal_force: np.ndarray
    friction: np.ndarray

    @property
    def min_margin(self) -> float:
        """The smallest margin [m] (inf for an empty trace)."""
        return float(self.margin.min()) if self.margin.size else math.inf

    @property
    def t_min_margin(self) -> float | None:
        """When the margin is smallest [s]."""
        return float(self.t[int(np.argmin(self.margin))]) if self.margin.size else None

    @property
    def t_first_negative(self) -> float | None:
        """The first time the margin is negative [s] (None: never)."""
        bad = np.flatnonzero(self.margin < 0)
        return float(self.t[bad[0]]) if bad.size else None

    def as_dict(self) -> dict[str, Any]:
        return {
            "min_support_margin": self.min_margin,
            "t_min_support_margin": self.t_min_margin,
            "t_support_margin_negative": self.t_first_negative,
            "max_friction_needed": float(self.friction.max()) if self.friction.size else 0.0,
        }


def support_trace(
    base: DiffDriveModel,
    t: np.ndarray,
    q: np.ndarray,
    eta: np.ndarray,
    deta: np.ndarray,
    polygon: SupportPolygon | None = None,
    every: int = 1,
) -> SupportTrace:
    """The support margin of the motion (q, eta, etȧ) of a differential drive's planar model (a recording's
    ``q``, ``w``, ``a``): v = S(q) eta, v̇ = S(q) etȧ + Ṡ(q, eta) eta, then :func:`ground_reaction`.

    Args:
        base: the base's model (the robot whose reaction is computed: the plant's, or the controller's).
        t, q, eta, deta: (n,), (n, nq), (n, n_eta), (n, n_eta).
        polygon: default :func:`support_polygon` of ``base``.
        every: evaluate every ``every``-th sample (the last one always).
    """
    if not (isinstance(every, int) and every >= 1):
        raise ParameterError(f"every = {every!r} must be an integer >= 1")
    poly = polygon or support_polygon(base)
    model = base.model
    data = model.createData()
    n = len(t)
    idx = np.unique(np.r_[np.arange(0, n, every), n - 1]) if n else np.zeros(0, dtype=int)
    m = idx.size
    dp, dl, com = np.empty((m, 3)), np.empty((m, 3)), np.empty((m, 3))
    yaw = base.geometry.yaw_q_index
    centroidal = pin.computeCentroidalMomentumTimeVariation
    for k, i in enumerate(idx.tolist()):
        qi, ei = q[i], eta[i]
        v = base.velocity(qi, ei)
        a = base.velocity(qi, deta[i])
        # Ṡ eta: the world-frame x, y rows of S turn with the yaw, d/dt S_xy eta = θ̇ (−v_y, v_x)
        a[0] -= v[yaw] * v[1]
        a[1] += v[yaw] * v[0]
        centroidal(model, data, qi, v, a)
        dh = data.dhg
        dp[k], dl[k], com[k] = dh.linear, dh.angular, data.com[0]
    mass = float(data.mass[0]) if m else 0.0
    f = dp - mass * np.asarray(model.gravity.linear)
    moment = dl + np.cross(com, f)
    lifted = f[:, 2] <= 0.0
    fz = np.where(lifted, np.nan, f[:, 2])
    world = np.stack([-moment[:, 1] / fz, moment[:, 0] / fz], axis=1)
    th = q[idx, yaw] if m else np.zeros(0)
    c, s_ = np.cos(th), np.sin(th)
    d = world - q[idx, :2]
    zmp = np.stack([c * d[:, 0] + s_ * d[:, 1], -s_ * d[:, 0] + c * d[:, 1]], axis=1)
    margin = -(zmp @ poly.hull[:, :2].T + poly.hull[:, 2]).max(axis=1) if m else np.zeros(0)
    margin = np.where(lifted, -np.inf, margin)
    mu = np.where(lifted, np.inf, np.hypot(f[:, 0], f[:, 1]) / np.where(lifted, 1.0, f[:, 2]))
    return SupportTrace(np.asarray(t)[idx], margin, zmp, f[:, 2], mu)


def _margin_of(
    base: DiffDriveModel, polygon: SupportPolygon, q: np.ndarray, eta: np.ndarray, deta: np.ndarray
) -> float:
    return support_trace(base, np.zeros(len(q)), q, eta, deta, polygon).min_margin


def support_acceleration_limit(
    base: DiffDriveModel, q: np.ndarray, margin: float, polygon: SupportPolygon | None = None, a_hi: float = 100.0
) -> float:
    """The largest forward acceleration and deceleration [m/s²] of the base at rest in ``q`` (the joints still)
    whose ZMP keeps ``margin`` [m] inside the support polygon: the smaller of the two (bisection; the ZMP moves
    back as the base speeds up, forward as it brakes).

    Raises:
        ParameterError: the robot at rest in ``q`` already has less than ``margin`` (no acceleration keeps it).
    """
    poly = polygon or support_polygon(base)
    n = base.n_eta
    zero = np.zeros((1, n))
    static = _margin_of(base, poly, q[None], zero, zero)
    if static < margin:
        raise ParameterError(f"the robot at rest has a support margin of {static:.4g} m < the required {margin:.4g} m")
    limits = []
    for sign in (1.0, -1.0):

        def ok(a: float, sign: float = sign) -> bool:
            deta = np.zeros((1, n))
            deta[0, : base.n_drive] = base.wheel_rates(sign * a, 0.0)
            return _margin_of(base, poly, q[None], zero, deta) >= margin

        lo, hi = 0.0, a_hi
        if ok(hi):
            limits.append(hi)
            continue
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if ok(mid) else (lo, mid)
        limits.append(lo)
    return float(min(limits))


def support_time_scale(
    base: DiffDriveModel,
    q: np.ndarray,
    joints_q: np.ndarray,
    reference: Any,
    margin: float,
    polygon: SupportPolygon | None = None,
    samples: int = 400,
    k_max: float = 1e3,
) -> tuple[float, float]:
    """The least time scale k >= 1 (:class:`~mmpc.plan.time_scaled.TimeScaled`) such that the joints' motion
    ``reference`` (the base at rest in ``q``; ``joints_q``: the q indices of the reference's joints, which are the
    other joints eta[n_drive:] in v order) keeps the ZMP ``margin`` [m] inside the support polygon at ``samples``
    instants along it; and the predicted smallest margin at that k.

    The path is the same at every k (the positions), the velocities scale by 1/k and the accelerations by 1/k²:
    the static margin along the path (k -> inf) bounds what any k can reach.

    Raises:
        ParameterError: the path itself (at rest) has less than ``margin``, or k would exceed ``k_max``.
    """
    poly = polygon or support_polygon(base)
    ts = np.linspace(0.0, reference.duration, max(2, samples))
    ref = reference.sample_many(ts)
    nd = base.n_drive
    qs = np.tile(q, (ts.size, 1))
    qs[:, joints_q] = ref.pos
    eta = np.zeros((ts.size, base.n_eta))
    deta = np.zeros_like(eta)

    def margin_at(k: float) -> float:
        eta[:, nd:] = ref.vel / k
        deta[:, nd:] = ref.acc / k**2
        return _margin_of(base, poly, qs, eta, deta)

    static = margin_at(math.inf)
    if static < margin:
        raise ParameterError(
            f"the motion's path at rest has a support margin of {static:.4g} m < the required {margin:.4g} m: "
            "no time scaling keeps it"
        )
    first = margin_at(1.0)
    if first >= margin:
        return 1.0, first
    lo, hi = 1.0, 2.0
    while margin_at(hi) < margin:
        lo, hi = hi, 2.0 * hi
        if hi > k_max:
            raise ParameterError(f"the motion needs a time scale > {k_max:g} to keep the support margin {margin:g} m")
    for _ in range(30):  # k to 2^-30 relative
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if margin_at(mid) < margin else (lo, mid)
    return hi, margin_at(hi)


def acceleration_friction_needed(base: DiffDriveModel, q: np.ndarray, a: float) -> float:
    """|f_xy| / f_z of the base at rest in ``q`` accelerating at ``a`` [m/s²] (the joints still): the least
    friction coefficient between the wheels and the ground that such a start needs."""
    deta = np.zeros(base.n_eta)
    deta[: base.n_drive] = base.wheel_rates(a, 0.0)
    v = np.zeros(base.nv)
    acc = base.selection_matrix(q) @ deta
    return friction_needed(ground_reaction(base.model, base.model.createData(), q, v, acc))
