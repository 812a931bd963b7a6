"""Outer laws on decoupled double integrators ÿ = a_cmd, one per controlled output.

Every law of the thesis reduces, for each output, to

    a_cmd = ff · ÿ_ref + kp (y_ref − y) + kd (ẏ_ref − ẏ)

with kp, kd from the one-step predictive law (eq. 2.37/2.38, 2.84/2.85, 3.43), from LQ (eq. 2.53), or
given. For a set point (ẏ_ref = ÿ_ref = 0) this is exactly the thesis law, e.g. v1 = k3 θ1d − k1 θ1 − k2 θ̇1
with k3 = k1 (eq. 2.37). The feed-forward gain ``ff`` extends the thesis to time-varying references; see
:mod:`mmpc.control.predictive` for its derivation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from mmpc.errors import ParameterError

__all__ = ["Gain", "PDGains", "PDLaw", "per_output", "saturate"]


#: A gain given per output (an array of n) or one for all (a scalar).
Gain = float | Sequence[float] | np.ndarray


def per_output(name: str, value: Gain, n: int) -> np.ndarray:
    """``value`` as one finite entry per controlled output: a scalar is broadcast to ``n``, an array must have ``n``.

    Raises:
        ParameterError: a wrong size or a NaN/inf.
    """
    arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy() if np.ndim(value) == 0 else None
    if arr is None:
        arr = np.asarray(value, dtype=float)
        if arr.shape != (n,):
            raise ParameterError(f"{name} has {arr.size} values, expected {n} (one per controlled output)")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} = {arr.tolist()} must be finite")
    return arr


def saturate(tau: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """``tau`` [N m] clipped to [−limit, limit] per entry: ``np.clip``'s values (NaN stays NaN) at a fifth of its
    cost per control step (no dispatch through ``np.clip``'s Python layer)."""
    return np.minimum(np.maximum(tau, -limit), limit)


class PDGains(NamedTuple):
    """A law as plain gains, a_cmd = kp e + kd ė on a set point, for a fused simulation loop."""

    kp: np.ndarray  # [1/s²]
    kd: np.ndarray  # [1/s]


@dataclass(frozen=True)
class PDLaw:
    """a_cmd = ff ÿ_ref + kp e + kd ė per output; ``kp`` [1/s²], ``kd`` [1/s], ``ff`` [-]."""

    kp: np.ndarray
    kd: np.ndarray
    ff: np.ndarray

    @classmethod
    def create(cls, kp: Gain, kd: Gain, n: int, ff: Gain = 1.0) -> PDLaw:
        """The law for ``n`` outputs; scalars are shared by all of them.

        Raises:
            ParameterError: a wrong size, a NaN/inf, or kp, kd not > 0.
        """
        kp_, kd_, ff_ = per_output("kp", kp, n), per_output("kd", kd, n), per_output("ff", ff, n)
        if np.any(kp_ <= 0) or np.any(kd_ <= 0):
            raise ParameterError(f"kp = {kp_.tolist()}, kd = {kd_.tolist()} must be > 0 for a stable double integrator")
        return cls(kp_, kd_, ff_)

    @property
    def n(self) -> int:
        """Controlled outputs."""
        return int(self.kp.size)

    def pd_gains(self) -> PDGains | None:
        """The gains a fused loop runs on a set point, where the law is a_cmd = kp e + kd ė (ÿ_ref = 0).

        ``None`` in a subclass that overrides ``__call__`` (the fused loop would not call it): override
        ``pd_gains`` too to keep the fast path.
        """
        if type(self).__call__ is not PDLaw.__call__:
            return None
        return PDGains(self.kp, self.kd)

    def __call__(
        self, e: np.ndarray, e_dot: np.ndarray, a_ref: np.ndarray, out: np.ndarray | None = None
    ) -> np.ndarray:
        """The synthetic control for position error ``e`` and velocity error ``e_dot``."""
        return np.add(self.kp * e + self.kd * e_dot, self.ff * a_ref, out=out)
