"""Joint coordinates of a robot whose configuration is not a vector of angles (nq != nv: continuous joints).

A continuous joint (URDF ``continuous``, Pinocchio's ``JointModelRUBZ`` and kin) keeps its angle theta as the
unit complex number (cos theta, sin theta): nq = 2, nv = 1. For an arm of one-DOF joints (revolute, continuous,
prismatic) every joint still has one coordinate, its angle or displacement, and

    q(theta) = integrate(model, neutral, theta)       (Pinocchio's ``integrate``, exact for one-DOF joints)

maps the nv joint coordinates to the configuration. A reference planned on the coordinates (a step, a ruckig
profile) becomes a configuration reference through the same map (:class:`CoordinateReference`); its velocity
and acceleration are the coordinates' (the one-DOF joint groups are abelian, so d/dt integrate(q0, theta) =
thetadot exactly). Controllers compare configurations with ``difference`` (:class:`mmpc.control.ComputedTorque`
does when nq != nv), and :func:`unwrapped_coordinates` reads the coordinates of a run back, continuous across
±pi (each step adds ``difference(q_k-1, q_k)``), for metrics against the goal's coordinates.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from mmpc.errors import ParameterError
from mmpc.plan.trajectory import Reference, Sample

__all__ = ["CoordinateReference", "joint_configuration", "one_dof_joints", "unwrapped_coordinates"]


def one_dof_joints(model: pin.Model) -> None:
    """Check that every joint of ``model`` has one velocity coordinate (revolute, continuous, prismatic).

    Raises:
        ParameterError: naming the first joint with nv != 1 (a spherical, planar or free-flyer joint).
    """
    for j in range(1, model.njoints):
        if model.joints[j].nv != 1:
            raise ParameterError(
                f"joint '{model.names[j]}' ({model.joints[j].shortname()}) has nv = {model.joints[j].nv}: joint "
                "coordinates need one-DOF joints (revolute, continuous, prismatic)"
            )


def joint_configuration(model: pin.Model, coordinates: npt.ArrayLike) -> np.ndarray:
    """q = integrate(neutral, theta) (nq,) from the nv joint coordinates theta [rad or m]."""
    theta = np.asarray(coordinates, dtype=float).reshape(-1)
    if theta.size != model.nv:
        raise ParameterError(f"{theta.size} joint coordinates given, the model has nv = {model.nv}")
    return np.asarray(pin.integrate(model, pin.neutral(model), theta))


def unwrapped_coordinates(model: pin.Model, qs: np.ndarray, start: npt.ArrayLike) -> np.ndarray:
    """The joint coordinates (len(qs), nv) along configurations ``qs`` (len, nq), from ``start`` at qs[0] and
    continuous across ±pi: theta_k = theta_(k-1) + difference(q_(k-1), q_k)."""
    out = np.empty((len(qs), model.nv))
    out[0] = np.asarray(start, dtype=float)
    for k in range(1, len(qs)):
        out[k] = out[k - 1] + pin.difference(model, qs[k - 1], qs[k])
    return out


class CoordinateReference:
    """A configuration reference q_ref(t) = integrate(neutral, theta_ref(t)) from a reference on the joint
    coordinates (module docstring): ``pos`` has nq entries, ``vel`` and ``acc`` nv (a :class:`Reference`)."""

    def __init__(self, model: pin.Model, coordinates: Reference) -> None:
        if coordinates.dim != model.nv:
            raise ParameterError(f"the coordinate reference has dim {coordinates.dim}, the model has nv = {model.nv}")
        self.model = model
        self.coordinates = coordinates
        self._neutral = pin.neutral(model)

    @property
    def dim(self) -> int:
        return int(self.model.nv)

    @property
    def duration(self) -> float:
        return float(self.coordinates.duration)

    def sample(self, t: float) -> Sample:
        s = self.coordinates.sample(t)
        return Sample(np.asarray(pin.integrate(self.model, self._neutral, s.pos)), s.vel, s.acc)

    def sample_many(self, ts: npt.ArrayLike) -> Sample:
        s = self.coordinates.sample_many(ts)
        pos = np.array([pin.integrate(self.model, self._neutral, p) for p in s.pos])
        return Sample(pos, s.vel, s.acc)
