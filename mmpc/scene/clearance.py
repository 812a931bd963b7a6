"""The clearance of a run: the smallest signed distance between the robot and the world (ground, obstacles,
itself) over time, and the intervals of contact.

The distance is computed at ``rate`` [Hz] (default :data:`DEFAULT_RATE`), on the recorded samples nearest to
that grid, plus the last sample: not every integration step, whose cost would rival the simulation's. A contact
shorter than 1/rate can fall between two samples; a run's minimum is the minimum over those samples.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from mmpc.scene.collision import KINDS, Closest, CollisionScene
from mmpc.validate import positive

__all__ = ["DEFAULT_RATE", "ClearanceReport", "Contact", "clearance_of", "sample_indices"]

#: Rate [Hz] at which a run's clearance is computed by default: every 40 ms, in which a point moving at 1 m/s
#: moves 4 cm. Measured cost (docs/scene.md): 3-4 % of the thesis robot's run, ~11 % of TIAGo's (226 pairs of
#: convex hulls).
DEFAULT_RATE = 25.0


@dataclass(frozen=True)
class Contact:
    """One interval of contact (signed distance < 0): from ``t_start`` to ``t_end`` [s], its deepest
    penetration ``depth`` [m] (> 0), the pair and the point there."""

    t_start: float
    t_end: float
    depth: float
    pair: tuple[str, str]
    kind: str
    point: tuple[float, float, float]  # [m] the deepest point (world frame)

    def as_dict(self) -> dict[str, Any]:
        return {
            "t_start": self.t_start,
            "t_end": self.t_end,
            "depth": self.depth,
            "pair": list(self.pair),
            "kind": self.kind,
            "point": list(self.point),
        }


@dataclass(frozen=True)
class ClearanceReport:
    """A run's clearance: sample times [s], the smallest distance at each [m] and its pair kind, the minimum
    over the run (with where and when), the contact intervals, and the smallest distance of each kind of pair
    (ground, obstacle, self) at each sample."""

    rate: float
    t: np.ndarray
    distance: np.ndarray
    kind: tuple[str, ...]
    minimum: Closest | None
    t_minimum: float | None
    contacts: tuple[Contact, ...]
    scene: dict[str, Any]
    by_kind: dict[str, np.ndarray]  # the smallest distance [m] of each kind's pairs at each sample

    @property
    def min_clearance(self) -> float | None:
        return None if self.minimum is None else self.minimum.distance

    def metrics(self) -> dict[str, Any]:
        """The summary's keys: ``min_clearance`` [m], ``min_clearance_at``, ``min_clearance_by_kind``,
        ``collisions`` (number of contact intervals) and ``collision_intervals``."""
        at = None
        if self.minimum is not None:
            at = {"t": self.t_minimum, **self.minimum.as_dict()}
            at.pop("distance")
        return {
            "min_clearance": self.min_clearance,
            "min_clearance_at": at,
            "min_clearance_by_kind": {k: float(v.min()) for k, v in self.by_kind.items()},
            "collisions": len(self.contacts),
            "collision_intervals": [c.as_dict() for c in self.contacts],
        }

    def as_record(self) -> dict[str, Any]:
        """The time series, JSON-ready (a recording's ``metadata["clearance"]``)."""
        return {
            "rate": self.rate,
            "t": self.t.tolist(),
            "distance": [None if not np.isfinite(d) else float(d) for d in self.distance],
            "kind": list(self.kind),
            "by_kind": {k: v.tolist() for k, v in self.by_kind.items()},
            "scene": self.scene,
        }

    def warning(self) -> str | None:
        """One line when the robot touched the world, else None."""
        if not self.contacts or self.minimum is None:
            return None
        m = self.minimum
        return (
            f"collision: {len(self.contacts)} contact interval(s); deepest {-m.distance:.4g} m between "
            f"{m.links[0]} and {m.links[1]} ({m.kind}) at t = {self.t_minimum:g} s"
        )


def sample_indices(t: np.ndarray, rate: float) -> np.ndarray:
    """Indices of the samples of ``t`` nearest to a grid at ``rate`` [Hz] from t[0], and the last one."""
    positive("clearance rate", rate)
    if t.size == 0:
        return np.zeros(0, dtype=int)
    grid = np.arange(t[0], t[-1], 1.0 / rate)
    idx = np.clip(np.searchsorted(t, grid), 0, t.size - 1)
    return np.unique(np.concatenate([idx, [t.size - 1]]))


def clearance_of(scene: CollisionScene, t: np.ndarray, q: np.ndarray, rate: float = DEFAULT_RATE) -> ClearanceReport:
    """The clearance of a trajectory (times ``t`` [s], configurations ``q``, one row each) at ``rate`` [Hz]."""
    idx = sample_indices(np.asarray(t, dtype=float), rate)
    ts = np.asarray(t, dtype=float)[idx]
    d = np.full(idx.size, np.inf)
    by_kind = {k: np.full(idx.size, np.inf) for k in KINDS if k in scene.pair_kind}
    kinds: list[str] = []
    closest: list[Closest | None] = []
    for n, i in enumerate(idx):
        each = scene.closest_by_kind(q[i])
        for kind, ck in each.items():
            by_kind[kind][n] = ck.distance
        c = min(each.values(), key=lambda x: x.distance) if each else None
        closest.append(c)
        kinds.append("" if c is None else c.kind)
        if c is not None:
            d[n] = c.distance
    minimum, t_min = None, None
    if np.isfinite(d).any():
        k = int(np.argmin(d))
        minimum, t_min = closest[k], float(ts[k])
    contacts = []
    inside = d < 0.0
    n = 0
    while n < idx.size:
        if not inside[n]:
            n += 1
            continue
        m = n
        while m + 1 < idx.size and inside[m + 1]:
            m += 1
        k = n + int(np.argmin(d[n : m + 1]))
        c = closest[k]
        assert c is not None
        contacts.append(Contact(float(ts[n]), float(ts[m]), float(-d[k]), c.links, c.kind, c.point))
        n = m + 1
    return ClearanceReport(float(rate), ts, d, tuple(kinds), minimum, t_min, tuple(contacts), scene.describe(), by_kind)
