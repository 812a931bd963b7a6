r"""Inverse geometry: the thesis arm's closed form (eq. 4.19-4.24, corrected) and damped least squares.

Thesis arm (section 4.3.1, eq. 4.1), in the arm frame (origin at the foot of the column, z up):

.. math::
    x = (l_2 c_2 + l_3 c_{23}) c_1, \quad y = (l_2 c_2 + l_3 c_{23}) s_1, \quad z = l_1 + l_2 s_2 + l_3 s_{23}

With r = hypot(x, y) the horizontal distance and h = z - l1 the height above the shoulder, the planar 2-link
problem gives

.. math::
    \theta_1 = \operatorname{atan2}(y, x), \quad
    \tau = \frac{r^2 + h^2 - l_2^2 - l_3^2}{2 l_2 l_3}, \quad
    \theta_3 = \operatorname{atan2}(\pm\sqrt{1 - \tau^2}, \tau), \quad
    \theta_2 = \operatorname{atan2}(h (l_2 + l_3 c_3) - r l_3 s_3,\; r (l_2 + l_3 c_3) + h l_3 s_3)

The printed eq. 4.22 uses (y / s1)² for r², which is 0/0 whenever the target lies in the x-z plane (s1 = 0),
and the printed eq. 4.23 exchanges r and h (and writes y for r); see docs/reproduction.md.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from mmpc.errors import ParameterError, PlanningError
from mmpc.robot import Robot
from mmpc.validate import finite_vector, positive

Elbow = Literal["up", "down"]


def thesis_arm_fk(q123: npt.ArrayLike, l1: float, l2: float, l3: float) -> np.ndarray:
    """Wrist-centre position [m] in the arm frame for joints 1-3 [rad] (eq. 4.1)."""
    q1, q2, q3 = finite_vector("q123", q123, 3)
    reach = l2 * np.cos(q2) + l3 * np.cos(q2 + q3)
    return np.array([reach * np.cos(q1), reach * np.sin(q1), l1 + l2 * np.sin(q2) + l3 * np.sin(q2 + q3)])


def thesis_arm_ik(
    target_in_arm_frame: npt.ArrayLike,
    l1: float,
    l2: float,
    l3: float,
    elbow: Elbow = "down",
    q1_on_axis: float = 0.0,
) -> np.ndarray:
    """Joints 1-3 [rad] that put the wrist centre at ``target_in_arm_frame`` (eq. 4.21-4.24, corrected).

    Args:
        target_in_arm_frame: (x, y, z) [m] relative to the foot of the column (joint 1), z up.
        l1, l2, l3: column height, upper-arm and forearm lengths [m].
        elbow: ``"down"``: q3 >= 0, the elbow below the shoulder-wrist line (the + sign of eq. 4.22, the
            thesis's posture); ``"up"``: q3 <= 0, the elbow above it.
        q1_on_axis: q1 [rad] when the target is on the joint-1 axis (x = y = 0), where any q1 works.

    Raises:
        ParameterError: a NaN/inf coordinate, a length <= 0, an unknown elbow.
        PlanningError: the target is farther from the shoulder than l2 + l3 or nearer than |l2 - l3|.
    """
    x, y, z = finite_vector("target_in_arm_frame", target_in_arm_frame, 3)
    l1 = positive("l1", l1, allow_zero=True)
    l2, l3 = positive("l2", l2), positive("l3", l3)
    if elbow not in ("up", "down"):
        raise ParameterError(f"elbow = {elbow!r} is not 'up' or 'down'")
    r, h = float(np.hypot(x, y)), z - l1
    dist = float(np.hypot(r, h))
    lo, hi = abs(l2 - l3), l2 + l3
    eps = 1e-9 * hi
    if dist > hi + eps or dist < lo - eps:
        raise PlanningError(
            f"target ({x:.6g}, {y:.6g}, {z:.6g}) in the arm frame is {dist:.6g} m from the shoulder, "
            f"outside the reach [{lo:.6g}, {hi:.6g}] m of l2 = {l2:g}, l3 = {l3:g}"
        )
    q1 = float(np.arctan2(y, x)) if r > 1e-12 else float(q1_on_axis)
    tau = float(np.clip((r * r + h * h - l2 * l2 - l3 * l3) / (2.0 * l2 * l3), -1.0, 1.0))
    sign = 1.0 if elbow == "down" else -1.0
    q3 = float(np.arctan2(sign * np.sqrt(1.0 - tau * tau), tau))
    c3, s3 = np.cos(q3), np.sin(q3)
    q2 = float(np.arctan2(h * (l2 + l3 * c3) - r * l3 * s3, r * (l2 + l3 * c3) + h * l3 * s3))
    return np.array([q1, q2, q3])


@dataclass(frozen=True, eq=False)
class IKResult:
    """Outcome of :func:`dls_ik`."""

    q: np.ndarray  # (nq,) configuration reached
    error: float  # [m] final position residual |target - p(q)|
    iterations: int
    converged: bool


def _tangent_indices(robot: Robot, joints: Sequence[str] | None) -> np.ndarray:
    model = robot.model
    if joints is None:
        return np.arange(model.nv)
    cols: list[int] = []
    for name in joints:
        if not model.existJointName(name):
            raise ParameterError(f"joint '{name}' is not in {robot.name} ({', '.join(robot.joint_names)})")
        j = model.joints[model.getJointId(name)]
        cols.extend(range(j.idx_v, j.idx_v + j.nv))
    if not cols:
        raise ParameterError("joints is empty: nothing to move")
    return np.array(sorted(set(cols)))


def _limit_indices(robot: Robot, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tangent and configuration indices of the moving coordinates with a position limit (nq == nv joints)."""
    model = robot.model
    col_set = set(cols.tolist())
    iv: list[int] = []
    iq: list[int] = []
    for j in model.joints[1:]:
        if j.nq != j.nv:  # continuous, planar SE(2), free flyer: no scalar limits
            continue
        for k in range(j.nv):
            if j.idx_v + k in col_set:
                iv.append(j.idx_v + k)
                iq.append(j.idx_q + k)
    return np.array(iv, dtype=int), np.array(iq, dtype=int)


def _clamped_step(
    J: np.ndarray,
    e: np.ndarray,
    cols: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    damping: float,
    max_step: float,
) -> np.ndarray:
    """One DLS step over ``cols`` with an active set: a coordinate that would cross its limit stops on it and
    the others are re-solved for the remaining error (plain clipping would stall on a limit)."""
    dv = np.zeros(J.shape[1])
    free = cols.copy()
    rest = e.copy()
    eye = np.eye(e.size)
    while free.size:
        Jf = J[:, free]
        step = Jf.T @ np.linalg.solve(Jf @ Jf.T + damping * eye, rest)
        norm = float(np.linalg.norm(step))
        if norm > max_step:
            step *= max_step / norm
        bad = (step < lo[free]) | (step > hi[free])
        if not np.any(bad):
            dv[free] = step
            break
        hit = free[bad]
        dv[hit] = np.clip(step[bad], lo[hit], hi[hit])
        rest = rest - J[:, hit] @ dv[hit]
        free = free[~bad]
    return dv


def dls_ik(
    robot: Robot,
    frame: str | None,
    target_position: npt.ArrayLike,
    q0: npt.ArrayLike,
    *,
    joints: Sequence[str] | None = None,
    damping: float = 1e-3,
    tol: float = 1e-6,
    max_iter: int = 200,
    max_step: float = 0.5,
    raise_on_failure: bool = True,
) -> IKResult:
    r"""Damped least squares on the position of ``frame``: q ← q ⊕ Δv, Δv = Jᵀ (J Jᵀ + λ I)⁻¹ e.

    J is the 3 x k world-aligned position Jacobian restricted to the moving joints, e = target - p(q).
    The step is taken with ``pin.integrate`` (so root joints with nq != nv work), scaled down to at most
    ``max_step`` [rad or m], and clamped per coordinate in the tangent space so that joints with position
    limits (nq == nv) stay within them.

    Args:
        robot: the robot; with a planar root, pass ``joints`` = the arm joints to keep the base in place.
        frame: the frame to place (``None``: the robot's end effector).
        target_position: (3,) [m] in the world frame.
        q0: (nq,) initial configuration (also fixes every joint not in ``joints``).
        joints: names of the joints allowed to move (default: all).
        damping: λ [m²] added to J Jᵀ (keeps the step bounded near singularities).
        tol: convergence threshold on |e| [m].
        max_iter: iteration budget.
        max_step: largest tangent step norm per iteration.
        raise_on_failure: raise instead of returning ``converged=False``.

    Raises:
        ParameterError: bad sizes, NaN/inf, unknown joint, non-positive tolerances.
        PlanningError: no convergence within ``max_iter`` (message gives the residual).
    """
    model = robot.model
    target = finite_vector("target_position", target_position, 3)
    q = finite_vector("q0", q0, model.nq)
    damping = positive("damping", damping, allow_zero=True)
    tol = positive("tol", tol)
    max_step = positive("max_step", max_step)
    if int(max_iter) < 1:
        raise ParameterError(f"max_iter = {max_iter} must be >= 1")
    fid = robot.frame_id(frame)
    cols = _tangent_indices(robot, joints)
    lim_v, lim_q = _limit_indices(robot, cols)
    lo_q, hi_q = model.lowerPositionLimit[lim_q], model.upperPositionLimit[lim_q]
    lo_v, hi_v = np.full(model.nv, -np.inf), np.full(model.nv, np.inf)
    data = model.createData()
    err = np.inf
    for it in range(int(max_iter) + 1):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacement(model, data, fid)
        e = target - data.oMf[fid].translation
        err = float(np.linalg.norm(e))
        if err < tol:
            return IKResult(q=q, error=err, iterations=it, converged=True)
        if it == int(max_iter):
            break
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        lo_v[lim_v], hi_v[lim_v] = lo_q - q[lim_q], hi_q - q[lim_q]
        q = pin.integrate(model, q, _clamped_step(J, e, cols, lo_v, hi_v, damping, max_step))
    if raise_on_failure:
        raise PlanningError(
            f"dls_ik did not converge for frame '{model.frames[fid].name}' of {robot.name} towards "
            f"{target.tolist()}: residual {err:.3g} m > tol {tol:g} m after {max_iter} iterations"
        )
    return IKResult(q=q, error=err, iterations=int(max_iter), converged=False)
