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
    :math:`n_i` obstacle -> sensor; ``penetrating`` None or the sensors in collision."""

    clearance: list[float]
    near: list[int]
    normals: list[tuple[float, float, float]]
    penetrating: list[int] | None


class SensorParser:
    """Checks a :class:`SensorDistances` and derives the clearances (one pass on Python floats)."""

    def __init__(self, model: BoomModel, params: ControllerParams):
        self.n = len(model.sensors)
        radius = dict(zip(model.link_names, model.link_radii))
        radii = [radius[s.link] for s in model.sensors] if params.use_link_radius else [0.0] * self.n
        self._radius = [float(r) for r in radii]
        self._collision = params.collision_distance
        self._d0 = params.influence_distance
        #: clearance below which a sensor enters the repulsion or the slow-down
        self._reach = max(params.influence_distance, params.slow_distance)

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
        collision, d0, reach = self._collision, self._d0, self._reach
        clear, near, normals, pen = [], [], [], []
        for i, (di, ri, fi) in enumerate(zip(d.tolist(), self._radius, flags.tolist())):
            c = di - ri
            if fi & _NO_OBSTACLE:
                if fi & _PENETRATION:
                    pen.append(i)
                clear.append(c if c > d0 else d0)
                continue
            if fi & _PENETRATION or c <= collision:
                pen.append(i)
            clear.append(c)
            if c < reach:
                x, y, z = vec[i].tolist()
                norm = math.sqrt(x * x + y * y + z * z)
                if norm > 1e-12:
                    f = (1.0 if di < 0.0 else -1.0) / norm
                    near.append(i)
                    normals.append((x * f, y * f, z * f))
        return SensorView(clear, near, normals, pen or None)


def near_sensors(kin: Kinematics, view: SensorView | None, qd: np.ndarray) -> NearSensors | None:
    """The :class:`NearSensors` of ``view`` at the kinematics' configuration: rows :math:`n_i^T J_i`
    (k, 12) and the clearance rates rows @ qd [m/s]; None without near sensors."""
    if view is None or not view.near:
        return None
    rows = kin.sensor_normal_rows(view.near, view.normals)
    return NearSensors(view.near, [view.clearance[i] for i in view.near], rows, (rows @ qd).tolist())
