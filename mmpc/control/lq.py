"""LQ control of each feedback-linearized double integrator (thesis section 2.4.1).

For ë = −a_cmd with state z = [e, ė], cost J = ∫ zᵀ Q z + r a_cmd² dt (eq. 2.49), the optimal law is
a_cmd = k1 e + k2 ė (eq. 2.53) with [k1, k2] = r⁻¹ Bᵀ P and P from the continuous algebraic Riccati equation
(eq. 2.51), solved here by :func:`scipy.linalg.solve_continuous_are` (closed form in
:func:`mmpc.control.gains.lq_gains`, tested against it).
"""

from __future__ import annotations

import numpy as np

from mmpc.control.gains import lq_gains_care
from mmpc.control.laws import PDLaw, per_output
from mmpc.errors import ParameterError

__all__ = ["lq_law"]


def lq_law(q_pos: float | np.ndarray, q_vel: float | np.ndarray, r: float | np.ndarray, n: int) -> PDLaw:
    """The LQ law for ``n`` outputs, Q = diag(q_pos, q_vel), R = r (per output or shared)."""
    qp, qv, r_ = per_output("q_pos", q_pos, n), per_output("q_vel", q_vel, n), per_output("r", r, n)
    if np.any(r_ <= 0) or np.any(qp <= 0) or np.any(qv < 0):
        raise ParameterError(f"LQ weights need q_pos > 0, q_vel >= 0, r > 0 (got {qp}, {qv}, {r_})")
    gains = [lq_gains_care(np.diag([a, b]), float(c)) for a, b, c in zip(qp, qv, r_, strict=True)]
    return PDLaw.create([g.kp for g in gains], [g.kd for g in gains], n)
