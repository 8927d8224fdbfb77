"""Proximity sensors: shortest distance vectors from sensor points to obstacles (paper sec. 1, 2.1).

:class:`ProximityWorld` answers one query for all sensors by one of two independent
implementations (``method`` of :meth:`ProximityWorld.sensor_distances`):

* ``closed_form`` (default, 3-6x faster than fcl from 50 to 200 primitives, see
  docs/benchmarks.md): one dense vectorized pass of the closed forms of
  :mod:`boom_core.world.distances` (:func:`~boom_core.world.distances.nearest_within`, a single
  rounded-box formula for all solids, normals only for each sensor's nearest obstacle):
  its cost is numpy call overhead plus a small linear term in the obstacle count;
* ``fcl``: one python-fcl collision object per primitive in a broad-phase
  ``fcl.DynamicAABBTreeCollisionManager`` (only moved obstacles get a new transform);
  one broad-phase distance search per sensor (a zero-radius fcl sphere) with nearest
  points enabled. Its per-candidate Python callback makes it slower here, it is kept
  as the independent cross-check of the closed forms (tests) and for large worlds.

fcl quirks handled here (python-fcl 0.7 / FCL 0.7):

* penetration: fcl's unsigned distance returns -1 (nearest points meaningless) and
  ``enable_signed_distance`` gives wrong values for boxes; a sensor for which fcl
  reports a distance <= 0 is evaluated with the closed forms of
  :mod:`boom_core.world.distances` against every obstacle (negative distance = depth);
* planes: ``fcl.distance`` against ``fcl.Halfspace`` or ``fcl.Plane`` crashes the
  process (segfault), so half-spaces never enter fcl; they are evaluated in closed
  form for all sensors at once and merged with the fcl result.

Result convention: ``vector`` = nearest obstacle surface point - sensor point, so
``vector = -distance * n`` with ``n`` the unit direction away from the obstacle;
outside it points at the obstacle, inside (penetration) towards the nearest surface.
"""
from __future__ import annotations

import enum
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import fcl
import numpy as np

from boom_core.config.schema import load_schema
from boom_core.world.allowed_contacts import AllowedContacts, default_allowed_contacts
from boom_core.world.distances import (PackedObstacles, link_nearest, nearest_within, pack_obstacles,
                                       point_distances)
from boom_core.world.obstacles import ObstacleError, ObstacleSet, Primitive


class ProximityFlag(enum.IntFlag):
    """Per-sensor flags (bitmask, the /proximity ``flags`` field)."""

    NONE = 0
    NO_OBSTACLE_IN_RANGE = 1
    PENETRATION = 2
    STALE_STATE = 4  # set by the node, never by the core


@dataclass(frozen=True)
class SensorDistances:
    """One proximity update for ns sensors.

    ``distance`` (ns,) [m] signed (< 0 penetration depth; = range when nothing is in range);
    ``vector`` (ns,3) [m] sensor -> nearest obstacle point (zeros when nothing in range);
    ``obstacle_id`` (ns,) int (-1 when nothing in range); ``flags`` (ns,) int ProximityFlag bits.
    """

    distance: np.ndarray
    vector: np.ndarray
    obstacle_id: np.ndarray
    flags: np.ndarray
    #: (ns,3) [m] the query points (world) when known: for link capsules
    #: (:meth:`ProximityWorld.link_distances`) the closest point on each capsule axis, which moves
    #: along the link; None for the fixed sensors (their points follow from the kinematics)
    points: np.ndarray | None = None



def no_obstacles(n_sensors: int, sensing_range: float | None = None) -> SensorDistances:
    """Sensor data meaning "nothing within range" for every sensor (tests, obstacle-free sims);
    ``sensing_range`` [m] (the reported distance) defaults to that of the proximity_sensor_sim schema."""
    if sensing_range is None:
        sensing_range = load_schema('proximity_sensor_sim').default('sensing_range')
    return SensorDistances(np.full(n_sensors, float(sensing_range)), np.zeros((n_sensors, 3)),
                           np.full(n_sensors, -1), np.full(n_sensors, int(ProximityFlag.NO_OBSTACLE_IN_RANGE)))

def fcl_geometry(obstacle: Primitive):
    """The fcl geometry of a sphere, cylinder or box (planes have none, see module doc)."""
    if obstacle.kind == 'sphere':
        return fcl.Sphere(obstacle.radius)
    if obstacle.kind == 'cylinder':
        return fcl.Cylinder(obstacle.radius, obstacle.height)
    if obstacle.kind == 'box':
        return fcl.Box(*obstacle.size)
    raise ObstacleError(f'{obstacle.label}: no fcl geometry for kind {obstacle.kind!r}')


def _transform(obstacle: Primitive) -> fcl.Transform:
    return fcl.Transform(np.array(obstacle.pose.rotation), np.array(obstacle.pose.position))


def _same_shape(a: Primitive, b: Primitive) -> bool:
    return type(a) is type(b) and all(
        np.array_equal(getattr(a, f), getattr(b, f)) for f in ('radius', 'height', 'size') if hasattr(a, f))


def _range_limited_callback(o1, o2, data):
    """Broad-phase distance callback: exact narrow phase, but reports at most
    ``data.range`` to the manager so that AABBs beyond the sensing range are pruned."""
    result = data.result
    fcl.distance(o1, o2, data.request, result)
    d = result.min_distance
    return d <= 0.0, min(d, data.range)


#: Query methods of :meth:`ProximityWorld.sensor_distances`.
METHODS = ('closed_form', 'fcl', 'fcl_loop')


class ProximityWorld:
    """Obstacle world for sensor queries (see module doc).

    ``closed_form`` (default) needs only the packed arrays; the fcl objects and the
    broad-phase manager are brought up to date lazily, on the first fcl query after
    a :meth:`sync`, so a world that is only queried in closed form never pays for them.
    """

    def __init__(self, obstacles: ObstacleSet | Iterable[Primitive] = (), allowed: AllowedContacts | None = None,
                 sensor_links: Sequence[str] = (), link_names: Sequence[str] = ()):
        """``allowed``: the allowed contacts (None: the default, the turret on the ground);
        ``sensor_links`` the link of each sensor (its allowed groups are ignored by that sensor),
        ``link_names`` the links of :meth:`link_distances` (model order)."""
        self._allowed = allowed or default_allowed_contacts()
        self._sensor_links = list(sensor_links)
        self._link_names = list(link_names)
        self._request = fcl.DistanceRequest(enable_nearest_points=True)
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        self._entries: dict[int, tuple[Primitive, fcl.CollisionObject]] = {}
        self._geom_to_id: dict[int, int] = {}
        self._prims: list[Primitive] = []
        self._fcl_current = True
        self._planes = pack_obstacles(())
        self._all = pack_obstacles(())
        self._sensor_geom = fcl.Sphere(0.0)
        self._sensor = fcl.CollisionObject(self._sensor_geom, fcl.Transform())
        self._synced: ObstacleSet | None = None     # the ObstacleSet of the last sync, kept alive
        self._revision = None
        self.sync(obstacles)

    def sync(self, obstacles: ObstacleSet | Iterable[Primitive], packed: PackedObstacles | None = None) -> None:
        """Take ``obstacles`` as the current world. The ObstacleSet synced last, unchanged since (the
        same object, the same ``revision``), is skipped; the world keeps a reference to it, so that
        no other set can take its ``id`` (an (id, revision) pair of a freed set recurs: a copy of n
        obstacles plus one put always has revision n + 1, and CPython reuses addresses). ``packed``:
        ``pack_obstacles(obstacles)`` when the caller has it already (not packed again). The fcl side
        follows lazily (:meth:`_sync_fcl`)."""
        if obstacles is self._synced and obstacles.revision == self._revision:
            return
        self._prims = list(obstacles)
        self._all = packed if packed is not None else pack_obstacles(self._prims)
        self._fcl_current = False
        if isinstance(obstacles, ObstacleSet):
            self._synced, self._revision = obstacles, obstacles.revision
        else:
            self._synced = self._revision = None
        self._update_exclusions()

    def _update_exclusions(self) -> None:
        """Per group of sensors whose link may touch obstacle groups present in the world: those
        sensors (rows) and the world without those groups (closed form, :meth:`sensor_distances`)."""
        present = set(self._all.groups)
        by_groups: dict[frozenset, list[int]] = {}
        for i, link in enumerate(self._sensor_links):
            groups = self._allowed.groups_of(link) & present
            if groups:
                by_groups.setdefault(frozenset(groups), []).append(i)
        self._exclusions = [(np.array(rows), pack_obstacles([p for p in self._prims if p.group not in groups]))
                            for groups, rows in by_groups.items()]
        self._link_counts = self._allowed.mask(self._link_names, self._all.groups) if self._link_names else None

    def link_distances(self, segments: np.ndarray, radii: np.ndarray, sensing_range: float,
                       stages: int = 4) -> SensorDistances:
        """The closest point of every link capsule (``segments`` (n,2,3), ``radii`` (n,), the links of
        ``link_names``) to the obstacles that count for it (allowed contacts removed), as a
        :class:`SensorDistances` row per link: ``points`` the closest point on the capsule axis,
        ``distance`` the signed distance of that point (the capsule clearance is ``distance - radius``,
        like a sensor's), ``vector`` to the nearest obstacle point; PENETRATION when the capsule
        penetrates (clearance < 0); NO_OBSTACLE_IN_RANGE when no
        obstacle is within ``sensing_range`` of the capsule surface
        (:func:`boom_core.world.distances.link_nearest`)."""
        rad = np.asarray(radii, dtype=float).reshape(-1)
        counts = self._link_counts if self._link_counts is not None and len(self._link_counts) == rad.size else None
        near = link_nearest(segments, rad, self._all, sensing_range, counts, stages)
        dist = near.clearance + rad
        far = ~(near.clearance <= sensing_range)
        dist[far] = sensing_range + rad[far]
        vector = -dist[:, None] * near.normal
        vector[far] = 0.0
        flags = np.where(near.clearance < 0.0, int(ProximityFlag.PENETRATION), 0)   # the capsule penetrates
        flags[far] |= int(ProximityFlag.NO_OBSTACLE_IN_RANGE)
        ids = np.where(far, -1, near.obstacle_id)
        return SensorDistances(dist, vector, ids, flags.astype(int), near.point)

    def _sync_fcl(self) -> None:
        """Bring the fcl objects in line with the current primitives: new ones are
        registered, removed ones unregistered, moved ones get a new transform, changed
        shapes are rebuilt; planes are kept apart (closed form, see module doc)."""
        if self._fcl_current:
            return
        wanted = {p.id: p for p in self._prims if p.kind != 'plane'}
        moved = []
        for oid in list(self._entries):
            if oid not in wanted:
                self._drop(oid)
        for oid, prim in wanted.items():
            entry = self._entries.get(oid)
            if entry is not None and entry[0] is prim:
                continue
            if entry is not None and _same_shape(entry[0], prim):
                entry[1].setTransform(_transform(prim))
                self._entries[oid] = (prim, entry[1])
                moved.append(entry[1])
                continue
            if entry is not None:
                self._drop(oid)
            geom = fcl_geometry(prim)
            obj = fcl.CollisionObject(geom, _transform(prim))
            self._entries[oid] = (prim, obj)
            self._geom_to_id[id(geom)] = oid
            self._manager.registerObject(obj)
        if moved:
            self._manager.update(moved)
        self._manager.setup()
        self._planes = pack_obstacles([p for p in self._prims if p.kind == 'plane'])
        self._fcl_current = True

    def _drop(self, oid: int) -> None:
        _, obj = self._entries.pop(oid)
        self._geom_to_id = {g: i for g, i in self._geom_to_id.items() if i != oid}
        self._manager.unregisterObject(obj)

    @property
    def obstacle_count(self) -> int:
        """Number of obstacles (fcl objects + closed-form planes)."""
        return self._all.count

    def _fcl_nearest(self, point: np.ndarray, sensing_range: float, one_by_one: bool):
        """(distance, nearest obstacle point (3,), obstacle id) over the fcl objects;
        distance = inf when no fcl object is within ``sensing_range``."""
        self._sensor.setTranslation(point)
        if one_by_one:
            result = fcl.DistanceResult()
            for _, obj in self._entries.values():
                fcl.distance(self._sensor, obj, self._request, result)
                if result.min_distance <= 0.0:
                    break
        else:
            data = fcl.DistanceData(self._request, fcl.DistanceResult())
            data.range = sensing_range
            self._manager.distance(self._sensor, data, _range_limited_callback)
            result = data.result
        if result.o1 is None or result.min_distance > sensing_range:
            return np.inf, None, -1
        k = 1 if result.o1 is self._sensor_geom else 0
        oid = self._geom_to_id[id(result.o2 if k else result.o1)]
        return float(result.min_distance), result.nearest_points[k], oid

    def sensor_distances(self, points: np.ndarray, sensing_range: float,
                         method: str = 'closed_form') -> SensorDistances:
        """Shortest signed distance vector from every sensor point to the obstacles.

        :param points: (ns,3) [m] sensor points in world.
        :param sensing_range: [m] > 0; farther obstacles are reported as NO_OBSTACLE_IN_RANGE.
        :param method: ``closed_form`` (default): one dense numpy pass over all
            (sensor, obstacle) pairs (:func:`boom_core.world.distances.nearest_within`); ``fcl``: one
            python-fcl broad-phase (DynamicAABBTree) distance query per sensor, nearest
            points enabled; ``fcl_loop``: fcl distance to every object in a loop (the
            baseline). The same result within fcl's accuracy; see docs/benchmarks.md for
            why closed_form is the default.
        """
        if method not in METHODS:
            raise ValueError(f'method must be one of {METHODS}, got {method!r}')
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        if method == 'closed_form':
            dist, normal, col = nearest_within(pts, self._all, sensing_range)
            ids = np.full(col.shape, -1, dtype=int)
            ids[col >= 0] = self._all.ids[col[col >= 0]]
            nearest = pts - np.where(np.isfinite(dist), dist, 0.0)[:, None] * normal
        else:
            dist, nearest, ids = self._fcl_query(pts, sensing_range, method == 'fcl_loop')
        for rows, packed in self._exclusions:        # allowed contacts: those sensors ignore those groups
            if rows.size and rows[-1] < pts.shape[0]:
                d, n, c = nearest_within(pts[rows], packed, sensing_range)
                dist[rows] = d
                nearest[rows] = pts[rows] - np.where(np.isfinite(d), d, 0.0)[:, None] * n
                ids[rows] = np.where(c >= 0, packed.ids[np.maximum(c, 0)] if packed.count else -1, -1)
        vector = nearest - pts
        flags = np.where(dist < 0.0, int(ProximityFlag.PENETRATION), 0)
        far = ~(dist <= sensing_range)
        dist[far] = sensing_range
        vector[far] = 0.0
        ids[far] = -1
        flags[far] |= int(ProximityFlag.NO_OBSTACLE_IN_RANGE)
        return SensorDistances(dist, vector, ids, flags.astype(int))

    def _fcl_query(self, pts: np.ndarray, sensing_range: float, one_by_one: bool):
        """(dist (ns,), nearest point (ns,3), obstacle id (ns,)) by fcl; planes and
        penetrating sensors in closed form (module doc); dist inf when nothing is in range."""
        self._sync_fcl()
        ns = pts.shape[0]
        dist = np.full(ns, np.inf)
        nearest = np.zeros((ns, 3))
        ids = np.full(ns, -1, dtype=int)
        need_closed_form = np.zeros(ns, dtype=bool)
        if self._entries:
            for i in range(ns):
                d, p, oid = self._fcl_nearest(pts[i], sensing_range, one_by_one)
                if d <= 0.0:
                    need_closed_form[i] = True
                elif oid >= 0:
                    dist[i], nearest[i], ids[i] = d, p, oid
        if self._planes.count:
            self._merge_planes(pts, dist, nearest, ids)
        if need_closed_form.any():
            self._merge_closed_form(pts, self._all, need_closed_form, dist, nearest, ids)
        return dist, nearest, ids

    def _merge_planes(self, pts, dist, nearest, ids) -> None:
        """Half-spaces in closed form, sd = n . p - n . c, merged where closer."""
        normals = self._planes.rotation[:, :, 2]
        d = pts @ normals.T - np.einsum('ki,ki->k', normals, self._planes.position)
        j = np.argmin(d, axis=1)
        dj = d[np.arange(pts.shape[0]), j]
        better = dj < dist
        dist[better] = dj[better]
        nearest[better] = pts[better] - dj[better, None] * normals[j[better]]
        ids[better] = self._planes.ids[j[better]]

    @staticmethod
    def _merge_closed_form(pts, packed, rows, dist, nearest, ids) -> None:
        sel = np.flatnonzero(rows)
        d, n = point_distances(pts[sel], packed)
        j = np.argmin(d, axis=1)
        dj = d[np.arange(sel.size), j]
        better = dj < dist[sel]
        s = sel[better]
        dist[s] = dj[better]
        nearest[s] = pts[s] - dj[better, None] * n[np.flatnonzero(better), j[better]]
        ids[s] = packed.ids[j[better]]
