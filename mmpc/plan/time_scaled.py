"""A reference slowed down uniformly: the same path, every velocity divided by k and every acceleration by k².

:class:`TimeScaled` runs a :class:`~mmpc.plan.trajectory.Reference` at the time t / k (k >= 1): the positions
are the reference's, so a path checked for collisions stays checked; the velocities scale by 1/k and the
accelerations by 1/k², which is what bounds the reaction forces the motion asks of the base (mmpc.support).
"""

from __future__ import annotations

import numpy as np

from mmpc.errors import ParameterError
from mmpc.plan.trajectory import ClampedReference, Reference, Sample

__all__ = ["TimeScaled"]


class TimeScaled(ClampedReference):
    """``reference`` at t / ``k``: pos(t) = p(t/k), vel = v(t/k)/k, acc = a(t/k)/k²; duration k T.

    Raises:
        ParameterError: k is not a finite number >= 1.
    """

    def __init__(self, reference: Reference, k: float) -> None:
        if not (isinstance(k, int | float) and np.isfinite(k) and k >= 1.0):
            raise ParameterError(f"time scale k = {k!r} must be a finite number >= 1")
        self.reference = reference
        self.k = float(k)
        start = np.asarray(reference.sample(0.0).pos, dtype=float)
        end = reference.sample(reference.duration + 1.0)
        super().__init__(start, np.asarray(end.pos, dtype=float), self.k * reference.duration)
        self._vdim = int(np.asarray(end.vel).size)

    def _at(self, t: float) -> Sample:
        s = self.reference.sample(t / self.k)
        return Sample(s.pos, s.vel / self.k, s.acc / self.k**2)

    def _inside(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = self.reference.sample_many(ts / self.k)
        return s.pos, s.vel / self.k, s.acc / self.k**2
