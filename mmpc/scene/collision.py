r"""A robot in a world: its collision geometry, the ground, the obstacles, and the pairs that are checked.

:class:`CollisionScene` holds one Pinocchio ``GeometryModel`` with the robot's geometry
(:func:`mmpc.scene.geometry.robot_geometry`), the ground half-space z <= 0 (optional) and the obstacles, and
the collision pairs of three kinds:

* ``"ground"``: every robot geometry with the ground, except a mobile robot's (planar root) **rolling contacts**:
  the bodies with a geometry that touches the ground (within :data:`CONTACT_TOL`) with the robot at its neutral
  configuration (wheels; the chassis a caster is fixed to), all of whose geometries ride on the ground by design.
  They are listed in :attr:`CollisionScene.rolling`.
* ``"obstacle"``: every robot geometry with every obstacle.
* ``"self"``: pairs of robot geometries on different bodies, except adjacent bodies (one joint the parent of
  the other's), pairs already touching at the neutral configuration (coincident joint origins such as a
  spherical wrist: "default" collisions in MoveIt's terms), and the SRDF's ``<disable_collisions>`` when one
  is given.

Distances are coal's signed distances (negative: penetration depth), computed by
``pinocchio.computeDistances``; mesh geometry is replaced by its convex hull so that the sign is defined.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from mmpc.errors import RobotLoadError
from mmpc.robot import Robot
from mmpc.scene.geometry import Obstacle, ground_object, obstacle_objects, robot_geometry

__all__ = ["CLEARS_TOL", "CONTACT_TOL", "KINDS", "Closest", "CollisionScene", "read_srdf"]

#: A geometry this close to the ground [m] at the neutral configuration is a rolling contact.
CONTACT_TOL = 1e-3
#: Tolerance [m] of :meth:`CollisionScene.clears` (coal's GJK resolves distances to about 1e-6 m).
CLEARS_TOL = 1e-5
#: The kinds of collision pair.
KINDS = ("ground", "obstacle", "self")


@dataclass(frozen=True)
class Closest:
    """The closest pair at one configuration: signed distance [m], the pair's geometry and link names, its kind,
    and the witness point on the first geometry (world frame [m])."""

    distance: float
    pair: tuple[str, str]
    links: tuple[str, str]
    kind: str
    point: tuple[float, float, float]

    def as_dict(self) -> dict[str, object]:
        return {
            "distance": self.distance,
            "pair": list(self.pair),
            "links": list(self.links),
            "kind": self.kind,
            "point": list(self.point),
        }


def read_srdf(path: str | os.PathLike[str]) -> ET.Element:
    """The root element of an SRDF; a missing file or one that is not XML is a one-line RobotLoadError (checked
    before a run, whose clearance reads it at the end)."""
    path = Path(path)
    if not path.is_file():
        raise RobotLoadError(f"SRDF {path}: no such file")
    try:
        return ET.fromstring(path.read_bytes())
    except ET.ParseError as exc:
        raise RobotLoadError(f"SRDF {path}: not valid XML ({exc})") from None


def _check_srdf(path: Path, model: pin.Model) -> None:
    """An SRDF that is missing, not XML, or names links the robot does not have (another robot's: Pinocchio
    would skip its pairs silently) is a one-line RobotLoadError."""
    root = read_srdf(path)
    links = {f.name for f in model.frames if f.type == pin.FrameType.BODY}
    for tag in root.iter("disable_collisions"):
        for attr in ("link1", "link2"):
            name = tag.get(attr)
            if name is None:
                raise RobotLoadError(f"SRDF {path}: a <disable_collisions> has no {attr} attribute")
            if name not in links:
                raise RobotLoadError(
                    f"SRDF {path}: <disable_collisions> {attr} '{name}' is not a link of robot '{model.name}' "
                    "(an SRDF of another robot?)"
                )


class CollisionScene:
    """The robot's collision geometry in a world of ground and obstacles (module docstring).

    Args:
        robot: the robot (with visuals loaded when its URDF has no ``<collision>`` tag).
        obstacles: the fixed obstacles.
        ground: add the ground half-space z <= 0.
        srdf: an SRDF whose ``<disable_collisions>`` pairs are not checked.
        self_collision: check the robot against itself.
    """

    def __init__(
        self,
        robot: Robot,
        obstacles: Sequence[Obstacle] = (),
        *,
        ground: bool = True,
        srdf: str | os.PathLike[str] | None = None,
        self_collision: bool = True,
    ) -> None:
        rg = robot_geometry(robot)
        self.robot = robot
        self.source, self.note = rg.source, rg.note
        self.obstacles = tuple(obstacles)
        self.ground = bool(ground)
        gm = rg.model
        gm.removeAllCollisionPairs()  # a copied visual model may carry pairs of its own
        self.n_robot = n_robot = len(gm.geometryObjects)
        world: list[int] = []
        if ground:
            world.append(gm.addGeometryObject(ground_object()))
        obstacle_ids = [gm.addGeometryObject(o) for o in obstacle_objects(self.obstacles)]
        world.extend(obstacle_ids)
        self.geom_model = gm
        model = robot.model
        self._data = model.createData()
        objs = gm.geometryObjects
        # what touches at the neutral configuration (rolling contacts, default self-contacts)
        probe = pin.GeometryModel()
        for o in objs:
            probe.addGeometryObject(o)
        q0 = pin.neutral(model)
        self.rolling: tuple[str, ...] = ()
        pairs: list[tuple[int, int, str]] = []
        if ground:
            g = world[0]
            mobile = robot.source.root_joint in ("planar", "planar_se2") or robot.source.composition is not None
            touching = self._touching(probe, q0, [(i, g) for i in range(n_robot)]) if mobile else []
            bodies = {objs[i].parentJoint for i, _ in touching}
            rolling = [i for i in range(n_robot) if objs[i].parentJoint in bodies]
            self.rolling = tuple(objs[i].name for i in rolling)
            pairs += [(i, g, "ground") for i in range(n_robot) if i not in rolling]
        pairs += [(i, o, "obstacle") for i in range(n_robot) for o in obstacle_ids]
        if self_collision:
            cands = []
            for i in range(n_robot):
                for j in range(i + 1, n_robot):
                    ji, jj = objs[i].parentJoint, objs[j].parentJoint
                    if ji == jj or model.parents[ji] == jj or model.parents[jj] == ji:
                        continue
                    cands.append((i, j))
            default = set(self._touching(probe, q0, cands))
            pairs += [(i, j, "self") for i, j in cands if (i, j) not in default]
        for i, j, _ in pairs:
            gm.addCollisionPair(pin.CollisionPair(i, j))
        if srdf is not None:
            path = Path(srdf)
            _check_srdf(path, model)
            before = len(gm.collisionPairs)
            pin.removeCollisionPairs(model, gm, str(path))
            self.srdf_removed = before - len(gm.collisionPairs)
        else:
            self.srdf_removed = 0
        kind_of = {(i, j): k for i, j, k in pairs}
        self.pair_kind = [kind_of[(cp.first, cp.second)] for cp in gm.collisionPairs]
        self.geom_data = gm.createData()
        self._links = [self._link_name(o) for o in objs]
        # one GeometryData per kind, only that kind's pairs active (base planning checks obstacles only)
        self._by_kind: dict[str, pin.GeometryData] = {}
        for kind in KINDS:
            gd = gm.createData()
            for p, k in enumerate(self.pair_kind):
                if k != kind:
                    gd.deactivateCollisionPair(p)
            self._by_kind[kind] = gd
        self._margins: dict[bytes, pin.GeometryData] = {}
        self._kinds_present = [k for k in KINDS if k in self.pair_kind]

    def _link_name(self, obj: pin.GeometryObject) -> str:
        if obj.parentJoint == 0 and obj.parentFrame == 0:
            return obj.name
        return str(self.robot.model.frames[obj.parentFrame].name)

    def _touching(self, probe: pin.GeometryModel, q: np.ndarray, cands: list[tuple[int, int]]) -> list[tuple[int, int]]:
        if not cands:
            return []
        gm = probe.copy()
        for i, j in cands:
            gm.addCollisionPair(pin.CollisionPair(i, j))
        gd = gm.createData()
        pin.computeDistances(self.robot.model, self._data, gm, gd, q)
        return [c for c, r in zip(cands, gd.distanceResults, strict=True) if r.min_distance <= CONTACT_TOL]

    # --- queries -------------------------------------------------------------------------------------
    @property
    def n_pairs(self) -> int:
        return len(self.pair_kind)

    def counts(self) -> dict[str, int]:
        """Number of checked pairs of each kind."""
        return {k: self.pair_kind.count(k) for k in KINDS}

    def _gd(self, kinds: Sequence[str] | None) -> pin.GeometryData:
        if kinds is None:
            return self.geom_data
        if len(kinds) != 1 or kinds[0] not in KINDS:
            raise ValueError(f"kinds must be None or one of {KINDS} (got {kinds})")
        return self._by_kind[kinds[0]]

    def distances(self, q: np.ndarray, kinds: Sequence[str] | None = None) -> np.ndarray:
        """The signed distance [m] of every pair (inf for a pair of another kind than ``kinds``)."""
        gd = self._gd(kinds)
        pin.computeDistances(self.robot.model, self._data, self.geom_model, gd, q)
        out = np.array([r.min_distance for r in gd.distanceResults])
        if kinds is not None:
            out[[k not in kinds for k in self.pair_kind]] = np.inf
        return out

    def min_distance(self, q: np.ndarray, kinds: Sequence[str] | None = None) -> float:
        """The smallest signed distance [m] over the pairs (of ``kinds``); inf when there is no pair."""
        if not self.pair_kind:
            return float("inf")
        gd = self._gd(kinds)
        k = pin.computeDistances(self.robot.model, self._data, self.geom_model, gd, q)
        if k >= len(self.pair_kind) or (kinds is not None and self.pair_kind[k] not in kinds):  # no such pair
            return float("inf")
        return float(gd.distanceResults[k].min_distance)

    def closest(self, q: np.ndarray) -> Closest | None:
        """The closest pair at ``q`` (None when no pair is checked)."""
        if not self.pair_kind:
            return None
        k = pin.computeDistances(self.robot.model, self._data, self.geom_model, self.geom_data, q)
        return self._closest(k)

    def closest_by_kind(self, q: np.ndarray) -> dict[str, Closest]:
        """The closest pair of each kind that has pairs, at ``q`` (the overall closest is the smallest): each
        kind's pairs computed once, in its own ``GeometryData`` (cheaper than reading every pair's result)."""
        out = {}
        for kind in self._kinds_present:
            gd = self._by_kind[kind]
            k = pin.computeDistances(self.robot.model, self._data, self.geom_model, gd, q)
            out[kind] = self._closest(k, gd)
        return out

    def _closest(self, k: int, gd: pin.GeometryData | None = None) -> Closest:
        cp = self.geom_model.collisionPairs[k]
        r = (self.geom_data if gd is None else gd).distanceResults[k]
        objs = self.geom_model.geometryObjects
        p = np.asarray(r.getNearestPoint1(), dtype=float)
        return Closest(
            float(r.min_distance),
            (objs[cp.first].name, objs[cp.second].name),
            (self._links[cp.first], self._links[cp.second]),
            self.pair_kind[k],
            (float(p[0]), float(p[1]), float(p[2])),
        )

    def is_free(self, q: np.ndarray, margin: float = 0.0, kinds: Sequence[str] | None = None) -> bool:
        """Every checked pair (of ``kinds``) at least ``margin`` [m] apart."""
        return self.min_distance(q, kinds) >= margin

    def clears(self, q: np.ndarray, margins: Mapping[str, float]) -> bool:
        """Every pair of each kind in ``margins`` at least that far apart [m] (other kinds not checked).

        The planners' fast test: coal's collision query with the margin (less :data:`CLEARS_TOL`, GJK's
        tolerance) as its security margin, stopping at the first pair that violates it (no distance is
        computed); :meth:`min_distance` is the reference it is tested against.
        """
        each = np.array([margins.get(kind, np.nan) for kind in self.pair_kind], dtype=float)
        return self.clears_each(q, each)

    def clears_each(self, q: np.ndarray, margins: np.ndarray) -> bool:
        """Every pair k at least ``margins[k]`` apart [m] (NaN: pair k not checked); as :meth:`clears`."""
        m = np.asarray(margins, dtype=float)
        if m.shape != (self.n_pairs,):
            raise ValueError(f"margins must have one entry per pair ({self.n_pairs}), got shape {m.shape}")
        key = m.tobytes()
        gd = self._margins.get(key)
        if gd is None:
            gd = self.geom_model.createData()
            for p, margin in enumerate(m):
                if np.isnan(margin):
                    gd.deactivateCollisionPair(p)
                else:
                    gd.collisionRequests[p].security_margin = float(margin) - CLEARS_TOL
            self._margins[key] = gd
        return not pin.computeCollisions(self.robot.model, self._data, self.geom_model, gd, q, True)

    def neutral_distances(self) -> np.ndarray:
        """The distance [m] of every pair at the robot's neutral configuration."""
        return self.distances(pin.neutral(self.robot.model))

    def describe(self) -> dict[str, object]:
        """What is checked: the geometry's source (and note), the pair counts, rolling contacts, obstacles."""
        return {
            "geometry": self.source,
            "note": self.note,
            "pairs": self.counts(),
            "rolling_contacts": list(self.rolling),
            "srdf_removed": self.srdf_removed,
            "ground": self.ground,
            "obstacles": [o.as_dict() for o in self.obstacles],
        }
