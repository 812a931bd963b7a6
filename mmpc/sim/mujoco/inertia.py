"""Inertias MuJoCo accepts: the thesis's idealized links balanced and bounded, each change reported.

Inertias whose principal moments break the triangle inequality (the thesis's idealized links: wrists with a
single moment, a column with one) are not a rigid body's, and MuJoCo refuses a moving body with no mass or a zero
moment (the thesis's point masses); :func:`balance_inertias` makes them acceptable with the smallest change it can
(the largest moment kept, the others raised; a floor of 1e-6 of the robot's scale), reports each change
(:class:`InertiaChange`) and gives the Pinocchio robot with the same inertias, so that an engine comparison
compares engines, not models.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from mmpc.robot import Robot

__all__ = ["INERTIA_FLOOR", "InertiaChange", "balance_inertias"]


@dataclass(frozen=True)
class InertiaChange:
    """One body whose inertia was changed for MuJoCo: mass [kg] and principal moments [kg m²] before and after."""

    joint: str
    link: str
    mass: tuple[float, float]  # before, after
    before: tuple[float, float, float]
    after: tuple[float, float, float]
    reason: str  # "balanced" (triangle inequality) and/or "bounded" (below MuJoCo's minimum)

    def as_dict(self) -> dict[str, Any]:
        return {
            "joint": self.joint,
            "link": self.link,
            "mass": list(self.mass),
            "before": list(self.before),
            "after": list(self.after),
            "reason": self.reason,
        }

    def line(self) -> str:
        b = ", ".join(f"{x:.4g}" for x in self.before)
        a = ", ".join(f"{x:.4g}" for x in self.after)
        mass = "" if self.mass[0] == self.mass[1] else f", mass {self.mass[0]:.4g} -> {self.mass[1]:.4g} kg"
        return f"{self.link} {self.reason}: moments ({b}) -> ({a}) kg m²{mass}"


#: The smallest mass and principal moment a moving body gets, relative to the robot's largest body mass and its
#: largest inertia about a joint (MuJoCo refuses a moving body below its mjMINVAL; the thesis's point masses and
#: massless wrists are): small enough to change accelerations by ~1e-6 relative, large enough for MuJoCo.
INERTIA_FLOOR = 1e-6


def _violates(moments: np.ndarray) -> bool:
    a, b, c = sorted(float(x) for x in moments)
    return a + b < c * (1.0 - 1e-9) - 1e-12


def _balanced(moments: np.ndarray) -> np.ndarray:
    """The two smaller principal moments raised by the same amount until I1 + I2 = I3 (the largest is kept)."""
    order = np.argsort(moments)
    a, b, c = moments[order]
    delta = 0.5 * (c - a - b)
    out = moments.copy()
    out[order[0]], out[order[1]] = a + delta, b + delta
    return out


def balance_inertias(robot: Robot, merged: tuple[int, ...] = ()) -> tuple[Robot, tuple[InertiaChange, ...]]:
    """The robot with inertias MuJoCo accepts, and the changes; the robot itself when none is needed.

    Principal moments I1 <= I2 <= I3 that break the triangle inequality (I1 + I2 < I3) get the two smaller ones
    raised by the same amount until I1 + I2 = I3: the largest moment, about the joint's axis in the thesis's
    idealized links, is kept (MuJoCo's own ``balanceinertia`` replaces all three by their mean, which would cut the
    thesis column's moment about joint 1 from 0.5 to 0.167 kg m²); then a mass or a moment below
    :data:`INERTIA_FLOOR` times the robot's largest body mass, or its largest inertia about a joint axis, is raised
    to it (MuJoCo's ``boundmass`` / ``boundinertia``). The mass and centre of mass are otherwise kept.

    ``merged``: joints whose bodies MuJoCo does not see on their own (the planar root's massless root_x, root_y,
    merged into the free base): left as they are."""
    model = robot.model
    bodies = [j for j in range(1, model.njoints) if j not in merged]
    if not bodies:
        return robot, ()
    max_mass = max(float(model.inertias[j].mass) for j in bodies)
    max_inertia = 0.0
    for j in bodies:
        i = model.inertias[j]
        about_joint = i.inertia + i.mass * (float(i.lever @ i.lever) * np.eye(3) - np.outer(i.lever, i.lever))
        max_inertia = max(max_inertia, float(np.linalg.eigvalsh(about_joint).max()))
    m_floor, i_floor = INERTIA_FLOOR * max_mass, INERTIA_FLOOR * max_inertia
    changes = []
    out = None
    for j in bodies:
        inertia = model.inertias[j]
        moments, axes = np.linalg.eigh(inertia.inertia)
        reasons = []
        new = moments.copy()
        if _violates(moments):
            new = _balanced(moments)
            reasons.append("balanced")
        if new.min() < i_floor:
            new = np.maximum(new, i_floor)
            reasons.append("bounded")
        mass = float(inertia.mass)
        new_mass = max(mass, m_floor)
        if new_mass != mass and "bounded" not in reasons:
            reasons.append("bounded")
        if not reasons:
            continue
        if out is None:
            out = robot.copy()
        out.model.inertias[j] = pin.Inertia(new_mass, inertia.lever.copy(), axes @ np.diag(new) @ axes.T)
        links = [f.name for f in model.frames if f.parentJoint == j and f.type == pin.FrameType.BODY]
        changes.append(
            InertiaChange(
                model.names[j],
                links[0] if links else model.names[j],
                (mass, new_mass),
                tuple(float(x) for x in moments),  # type: ignore[arg-type]
                tuple(float(x) for x in new),  # type: ignore[arg-type]
                " and ".join(reasons),
            )
        )
    if out is None:
        return robot, ()
    out.data = out.model.createData()
    return out, tuple(changes)
