"""Outer laws on decoupled double integrators ÿ = a_cmd, one per controlled output.

Every law of the thesis reduces, for each output, to

    a_cmd = ff · ÿ_ref + kp (y_ref − y) + kd (ẏ_ref − ẏ)

with kp, kd from the one-step predictive law (eq. 2.37/2.38, 2.84/2.85, 3.43), from LQ (eq. 2.53), or
given. For a set point (ẏ_ref = ÿ_ref = 0) this is exactly the thesis law, e.g. v1 = k3 θ1d − k1 θ1 − k2 θ̇1
with k3 = k1 (eq. 2.37). The feed-forward gain ``ff`` extends the thesis to time-varying references; see
:mod:`mmpc.control.predictive` for its derivation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mmpc.errors import ParameterError


def _vector(name: str, value: float | np.ndarray, n: int) -> np.ndarray:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy() if np.ndim(value) == 0 else None
    if arr is None:
        arr = np.asarray(value, dtype=float)
        if arr.shape != (n,):
            raise ParameterError(f"{name} has {arr.size} values, expected {n} (one per controlled output)")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} = {arr.tolist()} must be finite")
    return arr


@dataclass(frozen=True)
class PDLaw:
    """a_cmd = ff ÿ_ref + kp e + kd ė per output; ``kp`` [1/s²], ``kd`` [1/s], ``ff`` [-]."""

    kp: np.ndarray
    kd: np.ndarray
    ff: np.ndarray

    @classmethod
    def create(cls, kp: float | np.ndarray, kd: float | np.ndarray, n: int, ff: float | np.ndarray = 1.0) -> PDLaw:
        kp_, kd_, ff_ = _vector("kp", kp, n), _vector("kd", kd, n), _vector("ff", ff, n)
        if np.any(kp_ <= 0) or np.any(kd_ <= 0):
            raise ParameterError(f"kp = {kp_.tolist()}, kd = {kd_.tolist()} must be > 0 for a stable double integrator")
        return cls(kp_, kd_, ff_)

    @property
    def n(self) -> int:
        return self.kp.size

    def __call__(
        self, e: np.ndarray, e_dot: np.ndarray, a_ref: np.ndarray, out: np.ndarray | None = None
    ) -> np.ndarray:
        """The synthetic control for position error ``e`` and velocity error ``e_dot``."""
        return np.add(self.kp * e + self.kd * e_dot, self.ff * a_ref, out=out)
