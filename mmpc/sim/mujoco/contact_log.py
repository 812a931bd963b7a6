"""The wheel-ground contact log of a MuJoCo base run and its metrics (slip, normal forces, tilt)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["SLIP_RATIO_SPEED", "WheelContactLog", "WheelContactMetrics"]


@dataclass(frozen=True)
class WheelContactMetrics:
    """Wheel-ground contact over a run (from the samples of :class:`WheelContactLog`).

    Attributes:
        max_lateral_slip: max |lateral velocity of the axle midpoint A| in the base frame [m/s] (eq. 3.3).
        max_slip_velocity: max |wheel-centre forward speed − R φ̇| over both wheels [m/s] (eq. 3.6).
        max_slip_ratio: max |R φ̇ − v| / max(|R φ̇|, |v|) over both wheels where the larger exceeds 0.01 m/s [-].
        min_normal_force: smallest normal force on a driving wheel [N] (0: a wheel lifted).
        max_normal_force: largest normal force on a driving wheel [N].
        max_tilt: largest angle between the base's z axis and the vertical [rad].
        min_base_height: lowest height of the base frame's origin [m] (below 0: sunk into the soft ground).
    """

    max_lateral_slip: float
    max_slip_velocity: float
    max_slip_ratio: float
    min_normal_force: float
    max_normal_force: float
    max_tilt: float
    min_base_height: float

    def as_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass(frozen=True)
class WheelContactLog:
    """Samples of the base's contact state, one every ``log_every`` steps of :class:`MujocoBasePlant`.

    Arrays: ``t`` (n,) [s]; ``lateral_slip`` (n,) [m/s]; ``slip_velocity`` (n, 2) [m/s], ``slip_ratio`` (n, 2) [-],
    ``normal_force`` (n, 2) [N], right wheel first; ``tilt`` (n,) [rad]; ``height`` (n,) [m].
    """

    t: np.ndarray
    lateral_slip: np.ndarray
    slip_velocity: np.ndarray
    slip_ratio: np.ndarray
    normal_force: np.ndarray
    tilt: np.ndarray
    height: np.ndarray

    def metrics(self) -> WheelContactMetrics:
        def peak(x: np.ndarray) -> float:
            return float(np.abs(x).max()) if x.size else 0.0

        f = self.normal_force
        return WheelContactMetrics(
            max_lateral_slip=peak(self.lateral_slip),
            max_slip_velocity=peak(self.slip_velocity),
            max_slip_ratio=peak(self.slip_ratio),
            min_normal_force=float(f.min()) if f.size else 0.0,
            max_normal_force=float(f.max()) if f.size else 0.0,
            max_tilt=peak(self.tilt),
            min_base_height=float(self.height.min()) if self.height.size else 0.0,
        )


#: Below this speed [m/s] (both the rim's and the centre's) a wheel's slip ratio is 0 (not defined at rest).
SLIP_RATIO_SPEED = 0.01
