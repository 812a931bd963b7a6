r"""Pinocchio's recursive Newton-Euler algorithm written in casadi's symbols, for exact derivatives of any order.

The ``pin`` wheel is built without ``pinocchio.casadi``, and its Python API has first derivatives of RNEA only, so a
transcription that calls :func:`pinocchio.rnea` through a callback leaves ipopt with a limited-memory Hessian. This
module rebuilds the same recursion from the model's data (``jointPlacements``, ``inertias``, ``parents``,
``gravity`` and each joint's constant motion subspace S) as a casadi ``SX`` graph, so casadi's algorithmic
differentiation gives the exact Jacobian and Hessian of the torques.

Joints: one degree of freedom whose placement is :math:`\exp(S q)` with a constant S that is a pure rotation
(revolute about any axis through the joint's origin: ``RX``, ``RY``, ``RZ``, ``RevoluteUnaligned``) or a pure
translation (``PX``, ``PY``, ``PZ``, ``PrismaticUnaligned``). Any other joint is a
:class:`~mmpc.errors.ParameterError` naming it. The recursion (Featherstone's, in Pinocchio's local frames,
linear part first):

.. math::

    v_i = {}^{i}X_{λ} v_{λ} + S_i \dot q_i, \quad a_i = {}^{i}X_{λ} a_{λ} + S_i \ddot q_i + v_i \times S_i \dot q_i,
    \quad f_i = I_i a_i + v_i \times^* I_i v_i, \quad τ_i = S_i^T f_i, \quad f_{λ} \mathrel{+}= {}^{λ}X_i^* f_i,

with :math:`a_0 = -g` (the gravity as a base acceleration). Checked against :func:`pinocchio.rnea` in
tests/test_min_time.py.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from mmpc.errors import ParameterError

__all__ = ["symbolic_rnea"]


def _joint_axis(model: pin.Model, j: int) -> tuple[str, np.ndarray]:
    """('R' or 'P', unit axis) of joint j, from its motion subspace; checked against the joint's own placement."""
    jm = model.joints[j]
    name = model.names[j]
    if jm.nq != 1 or jm.nv != 1:
        raise ParameterError(f"symbolic_rnea: joint {name!r} ({jm.shortname()}) has nq={jm.nq}, nv={jm.nv}; needs 1, 1")
    jd = jm.createData()
    qs = np.zeros(model.nq)
    qs[jm.idx_q] = 0.7  # calc reads the joint's slice of the model's configuration
    jm.calc(jd, qs)
    S = np.asarray(jd.S).reshape(6)
    lin, ang = S[:3], S[3:]
    if np.linalg.norm(ang) > 1e-12 and np.linalg.norm(lin) < 1e-12:
        kind, axis = "R", ang
    elif np.linalg.norm(lin) > 1e-12 and np.linalg.norm(ang) < 1e-12:
        kind, axis = "P", lin
    else:
        raise ParameterError(f"symbolic_rnea: joint {name!r} ({jm.shortname()}) is neither revolute nor prismatic")
    if not np.allclose(pin.exp6(pin.Motion(S * 0.7)).homogeneous, jd.M.homogeneous, atol=1e-12):
        raise ParameterError(f"symbolic_rnea: joint {name!r} ({jm.shortname()}) is not exp(S q) with a constant S")
    return kind, axis / np.linalg.norm(axis) if kind == "R" else axis


def _skew_cross(a: Any, b: Any) -> Any:
    import casadi as ca

    return ca.vertcat(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def symbolic_rnea(model: pin.Model) -> Any:
    """A casadi ``Function`` ``rnea(q, v, a) -> tau`` ((n,) each, SX inside) equal to :func:`pinocchio.rnea`.

    Raises:
        ParameterError: a joint that is not a one-DOF revolute or prismatic joint of constant axis.
    """
    import casadi as ca

    n = model.nv
    q, v, a = ca.SX.sym("q", n), ca.SX.sym("v", n), ca.SX.sym("a", n)
    cross = _skew_cross
    g = np.asarray(model.gravity.linear, float)
    nj = model.njoints
    vel: list[Any] = [None] * nj
    acc: list[Any] = [None] * nj
    frc: list[Any] = [None] * nj
    Rs: list[Any] = [None] * nj  # rotation parent -> child coordinates: x_parent = R x_child + p
    ps: list[Any] = [None] * nj
    vel[0] = (ca.SX.zeros(3), ca.SX.zeros(3))
    acc[0] = (ca.DM(-g), ca.SX.zeros(3))
    for j in range(1, nj):
        kind, u = _joint_axis(model, j)
        iq = model.joints[j].idx_v
        qj, vj, aj = q[iq], v[iq], a[iq]
        P = model.jointPlacements[j]
        R0, p0 = np.asarray(P.rotation, float), np.asarray(P.translation, float)
        R: Any
        p: Any
        if kind == "R":
            K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
            Rj = np.eye(3) + ca.sin(qj) * K + (1 - ca.cos(qj)) * (K @ K)  # Rodrigues
            R, p = ca.mtimes(ca.DM(R0), Rj), ca.DM(p0)
            s_lin, s_ang = ca.DM.zeros(3), ca.DM(u)
        else:
            R, p = ca.DM(R0), ca.mtimes(ca.DM(R0), ca.DM(u)) * qj + ca.DM(p0)
            s_lin, s_ang = ca.DM(u), ca.DM.zeros(3)
        Rs[j], ps[j] = R, p
        par = model.parents[j]
        # motion from the parent's frame into the joint's: w = Rᵀ w_p, v = Rᵀ (v_p − p × w_p)
        vl, wl = vel[par]
        al, bl = acc[par]
        w_i = ca.mtimes(R.T, wl) + s_ang * vj
        v_i = ca.mtimes(R.T, vl - cross(p, wl)) + s_lin * vj
        sv_lin, sv_ang = s_lin * vj, s_ang * vj
        # v_i × (S q̇): (w × v' + v × w', w × w')
        b_i = ca.mtimes(R.T, bl) + s_ang * aj + cross(w_i, sv_ang)
        a_i = ca.mtimes(R.T, al - cross(p, bl)) + s_lin * aj + cross(w_i, sv_lin) + cross(v_i, sv_ang)
        vel[j], acc[j] = (v_i, w_i), (a_i, b_i)
        Y = model.inertias[j]
        m, c, Ic = float(Y.mass), ca.DM(np.asarray(Y.lever, float)), ca.DM(np.asarray(Y.inertia, float))

        def inertia_times(lin: Any, ang: Any, m: float = m, c: Any = c, Ic: Any = Ic) -> tuple[Any, Any]:
            f = m * (lin - cross(c, ang))
            return f, ca.mtimes(Ic, ang) + cross(c, f)

        fa, na = inertia_times(a_i, b_i)
        hv, hn = inertia_times(v_i, w_i)
        # v ×* h: (w × f, w × n + v × f)
        frc[j] = [fa + cross(w_i, hv), na + cross(w_i, hn) + cross(v_i, hv)]
    tau: list[Any] = [None] * n
    for j in range(nj - 1, 0, -1):
        kind, u = _joint_axis(model, j)
        f, nm = frc[j]
        iq = model.joints[j].idx_v
        tau[iq] = ca.dot(ca.DM(u), nm) if kind == "R" else ca.dot(ca.DM(u), f)
        par = model.parents[j]
        if par > 0:
            fp = ca.mtimes(Rs[j], f)
            frc[par][0] = frc[par][0] + fp
            frc[par][1] = frc[par][1] + ca.mtimes(Rs[j], nm) + cross(ps[j], fp)
    return ca.Function("rnea", [q, v, a], [ca.vertcat(*tau)], ["q", "v", "a"], ["tau"])
