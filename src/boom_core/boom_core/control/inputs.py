"""The control step's input checks: joint state, proximity readings, period, twist.

Every check returns None (or a refusal) for malformed input instead of raising: the controller
turns that into INVALID_INPUT and a brake. Finite test: :func:`boom_core.config.checks.finite_or_none`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from boom_core.config.checks import finite_or_none
from boom_core.control.params import ControllerParams
from boom_core.control.terms.base import NearSensors
from boom_core.control.terms.protective_stop import ProtectiveStop
from boom_core.robot.kinematics import Kinematics
from boom_core.robot.model import BoomModel
from boom_core.world.proximity import ProximityFlag, SensorDistances

#: smallest accepted control period [s] (below it 1/dt overflows the braking terms)
DT_MIN = 1e-6
#: longest accepted control period [s]
DT_MAX = 1.0
_NO_OBSTACLE = int(ProximityFlag.NO_OBSTACLE_IN_RANGE)
_PENETRATION = int(ProximityFlag.PENETRATION)


def valid_period(dt: Any) -> bool:
    """True for a number ``DT_MIN <= dt <= DT_MAX`` [s] (False for NaN and non-numbers)."""
    return isinstance(dt, (int, float)) and DT_MIN <= dt <= DT_MAX


def joint_state(q: Any, qd: Any) -> np.ndarray | None:
    """The stacked state :math:`[q; \\dot q]` (24,) when q and qd are 12 finite numbers each, else None
    (finite test as in :func:`boom_core.config.checks.finite_or_none`, on the stacked state)."""
    try:                                          # arrays (the loop's case): their shape attributes
        shaped = q.shape == qd.shape == (12,)
    except AttributeError:
        shaped = np.shape(q) == np.shape(qd) == (12,)
    if not shaped:
        return None
    try:
        x = np.concatenate((q, qd), dtype=float)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x @ x) else None


def sensor_flags(x: Any, n: int) -> np.ndarray | None:
    """Sensor flags as an int array (n,), or None when not n finite numbers (integer arrays pass as is)."""
    arr = np.asarray(x)
    if arr.dtype.kind in 'iu' and arr.shape == (n,):
        return arr
    arr = finite_or_none(x, (n,))
    return None if arr is None else arr.astype(int)


@dataclass(slots=True)
class SensorView:
    """One checked proximity reading: ``clearance`` (ns,) [m]; ``near`` indices of the sensors within
    reach of the repulsion or the slow-down with a non-zero vector, ``normals`` their unit vectors
    :math:`n_i` obstacle -> sensor; ``penetrating`` None or the sensors in collision (ns + l: the
    capsule of link l). The link capsules' closest points (when given): ``link_clearance`` (n_links,)
    [m], ``link_near`` the near links in the order sensor-less links first (they carry the
    repulsion, ``link_repel`` of them), ``link_normals`` and ``link_points`` (world, at the reading)."""

    clearance: list[float]
    near: list[int]
    normals: list[tuple[float, float, float]]
    penetrating: list[int] | None
    link_clearance: list[float] | None = None
    link_near: list[int] | None = None
    link_normals: list[tuple[float, float, float]] | None = None
    link_points: list[np.ndarray] | None = None
    link_repel: int = 0

    @property
    def min_clearance(self) -> float:
        """The smallest clearance of the sensors and the link capsules [m]."""
        c = min(self.clearance) if self.clearance else math.inf
        return min(c, min(self.link_clearance)) if self.link_clearance else c


class SensorParser:
    """Checks a :class:`SensorDistances` and derives the clearances (one pass on Python floats)."""

    def __init__(self, model: BoomModel, params: ControllerParams):
        self.n = len(model.sensors)
        radius = dict(zip(model.link_names, model.link_radii))
        radii = [radius[s.link] for s in model.sensors] if params.use_link_radius else [0.0] * self.n
        self._radius = [float(r) for r in radii]
        self.n_links = len(model.link_names)
        #: capsule clearance = axis distance - link radius (always: the capsule is the link's surface)
        self._link_radius = [float(r) for r in model.link_radii]
        covered = {s.link for s in model.sensors}
        #: the links without a sensor (wrist, tool: their capsule points carry the repulsion), first
        self._link_order = ([i for i, n in enumerate(model.link_names) if n not in covered]
                            + [i for i, n in enumerate(model.link_names) if n in covered])
        self._n_uncovered = sum(1 for n in model.link_names if n not in covered)
        self._collision = params.collision_distance
        self._d0 = params.influence_distance
        #: clearance below which a sensor enters the repulsion or the slow-down
        self._reach = max(params.influence_distance, params.slow_distance)
        self._reaches = [self._reach] * self.n
        # a link with a sensor needs its capsule point only in the slow-down and stop zones (no
        # repulsion there): below the larger of slow_distance and the stop zone's reach
        zone = max(params.slow_distance, ProtectiveStop.build(model, params).reach)
        self._link_reaches = [zone if n in covered else self._reach for n in model.link_names]
        self._rank = {lk: k for k, lk in enumerate(self._link_order)}

    def _scan(self, d, vec, flags, radius, offset: int, reaches):
        """(clearance, near, normals, penetrating) of one block of rows (indices + ``offset``); row i
        is near below ``reaches[i]``."""
        collision, d0 = self._collision, self._d0
        clear, near, normals, pen = [], [], [], []
        for i, (di, ri, fi, reach) in enumerate(zip(d.tolist(), radius, flags.tolist(), reaches)):
            c = di - ri
            if fi & _NO_OBSTACLE:
                if fi & _PENETRATION:
                    pen.append(i + offset)
                clear.append(c if c > d0 else d0)
                continue
            if fi & _PENETRATION or c <= collision:
                pen.append(i + offset)
            clear.append(c)
            if c < reach:
                x, y, z = vec[i].tolist()
                norm = math.sqrt(x * x + y * y + z * z)
                if norm > 1e-12:
                    f = (1.0 if di < 0.0 else -1.0) / norm
                    near.append(i)
                    normals.append((x * f, y * f, z * f))
        return clear, near, normals, pen

    def parse_links(self, view: SensorView, links: Any) -> bool:
        """Add the link capsules' closest points ``links`` (a :class:`SensorDistances` with one row
        per link and ``points``) to ``view``; False when malformed / non-finite."""
        nl = self.n_links
        if not isinstance(links, SensorDistances):
            return False
        d, vec = finite_or_none(links.distance, (nl,)), finite_or_none(links.vector, (nl, 3))
        pts = finite_or_none(links.points, (nl, 3)) if links.points is not None else None
        flags = sensor_flags(links.flags, nl)
        if d is None or vec is None or flags is None or pts is None:
            return False
        clear, near, normals, pen = self._scan(d, vec, flags, self._link_radius, self.n, self._link_reaches)
        view.link_clearance = clear
        if pen:
            view.penetrating = (view.penetrating or []) + pen
        rank = self._rank
        order = sorted(range(len(near)), key=lambda j: rank[near[j]])
        view.link_near = [near[j] for j in order]
        view.link_normals = [normals[j] for j in order]
        view.link_points = [pts[near[j]] for j in order]
        view.link_repel = sum(1 for lk in view.link_near if rank[lk] < self._n_uncovered)
        return True

    def parse(self, s: Any) -> SensorView | None:
        """The view of ``s``, or None when malformed / non-finite.

        Clearance = distance - link radius (``use_link_radius``), raised to at least
        ``influence_distance`` for sensors with nothing in range; ``near``: the in-range sensors with a
        clearance below the reach of the repulsion or the slow-down and a non-zero vector, ``normals``
        their :math:`n_i` = -vector/distance (unit vector obstacle -> sensor, both outside and inside,
        boom_core.world.proximity convention); ``penetrating``: None, or the sensors with the
        PENETRATION flag or an in-range clearance <= ``collision_distance``.
        """
        ns = self.n
        if not isinstance(s, SensorDistances):
            return None
        d, vec = finite_or_none(s.distance, (ns,)), finite_or_none(s.vector, (ns, 3))
        flags = sensor_flags(s.flags, ns)
        if d is None or vec is None or flags is None:
            return None
        clear, near, normals, pen = self._scan(d, vec, flags, self._radius, 0, self._reaches)
        return SensorView(clear, near, normals, pen or None)


def near_sensors(kin: Kinematics, view: SensorView | None, qd: np.ndarray) -> NearSensors | None:
    """The :class:`NearSensors` of ``view`` at the kinematics' configuration: the near sensors, then
    the near link capsule points (each projected on its capsule axis at this configuration,
    :meth:`Kinematics.link_point_rows`); rows :math:`n_i^T J_i` (k, 12) and the clearance rates
    rows @ qd [m/s]; None without near points."""
    if view is None:
        return None
    links = view.link_near
    if not links:
        if not view.near:
            return None
        rows = kin.sensor_normal_rows(view.near, view.normals)
        return NearSensors(view.near, [view.clearance[i] for i in view.near], rows, (rows @ qd).tolist())
    link_rows = kin.link_point_rows(links, view.link_points, view.link_normals)
    ns = len(view.clearance)
    clearance = [view.link_clearance[lk] for lk in links]
    if view.near:
        rows = np.vstack((kin.sensor_normal_rows(view.near, view.normals), link_rows))
        clearance = [view.clearance[i] for i in view.near] + clearance
    else:
        rows = link_rows
    indices = view.near + [ns + lk for lk in links]
    return NearSensors(indices, clearance, rows, (rows @ qd).tolist(), len(view.near) + view.link_repel)
