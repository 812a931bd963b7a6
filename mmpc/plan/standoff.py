r"""The standoff point M where the base stops before the arm reaches for the target (thesis section 4.6).

The base drives from its start A straight towards the ground projection N' of the target N and stops at M,
on the segment A N' at the distance R from N' (eq. 4.12-4.14, with R = (L2 + L3)/2 in the thesis):

.. math::
    \alpha = \operatorname{atan2}(y_N - y_A, x_N - x_A), \qquad
    M = N' - R (\cos\alpha, \sin\alpha)

The printed eq. 4.14 reads ``atan2(x_N - x_A, y_N - y_A)``: taken literally with the usual ``atan2(y, x)``
it is the complement of the bearing and puts M off the line A N'. :func:`standoff_point_as_printed` is
that literal reading, kept to explain the printed numbers (eq. 4.16; see docs/reproduction.md).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from mmpc.errors import PlanningError
from mmpc.validate import finite_vector, positive


class Standoff(NamedTuple):
    """Where the base stops: M, the bearing alpha of N seen from A, and the length |A M| to drive."""

    point: np.ndarray  # (2,) [m] M in the world frame
    alpha: float  # [rad] bearing of A -> N' (the heading the base has when it drives straight)
    distance: float  # [m] |A M|


def _inputs(base_start: npt.ArrayLike, target: npt.ArrayLike, radius: float):
    a = finite_vector("base_start", base_start, (2, 3))[:2]
    n = finite_vector("target", target, (2, 3))
    r = positive("radius", radius)
    return a, n, r


def standoff_point(base_start: npt.ArrayLike, target: npt.ArrayLike, radius: float) -> Standoff:
    """M on the line from A towards N's ground projection, at the distance ``radius`` from it (eq. 4.12-4.14).

    Args:
        base_start: A = (x, y) [m] (a third entry, a heading, is ignored).
        target: N = (x, y, z) [m]; only its ground projection matters here.
        radius: R [m], the horizontal distance from M to N (thesis: (L2 + L3)/2).

    Raises:
        ParameterError: a NaN/inf coordinate, or radius <= 0.
        PlanningError: A is on N's ground projection or within R of it (the base would have to drive
            away from the target or overshoot it).
    """
    a, n, r = _inputs(base_start, target, radius)
    d = n[:2] - a
    dist = float(np.hypot(d[0], d[1]))
    if dist < r * (1.0 - 1e-12):
        raise PlanningError(
            f"base start A = ({a[0]:g}, {a[1]:g}) is {dist:.6g} m from the target's ground projection "
            f"N' = ({n[0]:g}, {n[1]:g}), within the standoff radius R = {r:g} m: the base would overshoot"
        )
    alpha = float(np.arctan2(d[1], d[0]))
    m = n[:2] - r * np.array([np.cos(alpha), np.sin(alpha)])
    return Standoff(point=m, alpha=alpha, distance=max(dist - r, 0.0))


def standoff_point_as_printed(base_start: npt.ArrayLike, target: npt.ArrayLike, radius: float) -> Standoff:
    """Eq. 4.13-4.14 read literally: alpha = atan2(x_N - x_A, y_N - y_A), with atan2(y, x) as usual.

    This swaps the two offsets of eq. 4.13, so M is the reflection of the correct point about the
    45-degree line through N'. With A = (1, 1), N = (30, 50, 1.75), R = 1 it gives M = (29.1394, 49.4907),
    the thesis's eq. 4.16 up to two transposed digits (29.1349). Only for the reproduction report.
    """
    a, n, r = _inputs(base_start, target, radius)
    d = n[:2] - a
    alpha = float(np.arctan2(d[0], d[1]))
    m = n[:2] - r * np.array([np.cos(alpha), np.sin(alpha)])
    return Standoff(point=m, alpha=alpha, distance=float(np.hypot(*(m - a))))
