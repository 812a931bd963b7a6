r"""The constraint rows of a move-blocked MPC whose torques are affine in its held input (the bases' MPCs).

With the torques τ = A a + b of the commanded acceleration a (A, b evaluated at the current state and held over
the horizon) and a held on each of the n_b blocks of :mod:`mmpc.control.condensing`, the torque rows are
block-diagonal, one copy of A per block:

.. math::

    -τ_{max} + β \le A\, a_b + b \le τ_{max} - β \quad (b = 1 … n_b), \qquad β = \text{TORQUE\_BACKOFF},

and rate limits at the block ends: the rates (wheel speeds) r = r_0 + R Δẏ_b, with r_0 the rates now, R the rates
per unit output velocity (held) and Δẏ_b = (P_v)_{b,:} a the change of the output velocity by the end of block
b (P_v the condensed velocity map at the block ends):

.. math::

    -r_{max} \le r_0 + R\,\big((P_v)_{b,:} \otimes I\big)\, a \le r_{max},

each row normalised to unit length (a row and its bounds divided by the row's norm) so the solver's absolute
tolerance means the same on every row. Used by :class:`mmpc.control.base_constrained.BaseConstrainedMPC` and
:class:`mmpc.control.pose_constrained.PoseConstrainedMPC`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["TORQUE_BACKOFF", "fill_torque_rows", "rate_rows"]

#: [N m] off the torque bounds: absorbs the solver's primal tolerance.
TORQUE_BACKOFF = 1e-4


def fill_torque_rows(
    C4: np.ndarray, lo: np.ndarray, hi: np.ndarray, A: np.ndarray, b: np.ndarray, tau_max: np.ndarray
) -> None:
    """Write the torque rows in place (module docstring).

    Args:
        C4: (n_b, m, n_b, k) view of the rows (zero off the block diagonal, which is written here).
        lo, hi: (n_b m,) views of their bounds [N m].
        A: (m, k) torques per unit input [N m / input unit]; b: (m,) torques at zero input [N m].
        tau_max: (m,) symmetric limits [N m].
    """
    nb = C4.shape[0]
    blocks = np.arange(nb)
    C4[blocks, :, blocks, :] = A
    lo.reshape(nb, -1)[:] = -tau_max - b + TORQUE_BACKOFF
    hi.reshape(nb, -1)[:] = tau_max - b - TORQUE_BACKOFF


def rate_rows(
    Pv_end: np.ndarray, rate_map: np.ndarray, rate0: np.ndarray, rate_max: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The normalised rate rows at the block ends and their bounds (module docstring).

    Args:
        Pv_end: (n_b, n_b) output velocity at each block's end per unit input of each block [s].
        rate_map: (m, k) rates per unit output velocity (R).
        rate0: (m,) the rates now (r_0); rate_max: (m,) symmetric limits.

    Returns:
        rows (n_b m, n_b k), lo, hi (n_b m,), every row of unit norm.
    """
    nb = Pv_end.shape[0]
    m, k = rate_map.shape
    rows = np.einsum("bc,wj->bwcj", Pv_end, rate_map).reshape(nb * m, nb * k)
    scale = 1.0 / np.maximum(np.linalg.norm(rows, axis=1), 1e-300)
    r0, r_max = np.tile(rate0, nb), np.tile(rate_max, nb)
    return rows * scale[:, None], (-r_max - r0) * scale, (r_max - r0) * scale
