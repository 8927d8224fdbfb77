"""/visualization markers of the proximity readings: sensor points and distance arrows.

One ``SPHERE_LIST`` (ns ``proximity_sensors``, id 0) with every sensor point, and per
sensor i an ``ARROW`` (ns ``proximity``, id i) from the sensor point to the nearest
obstacle point (``points = [p_i, p_i + v_i]``); sensors without an obstacle in range (or
stale) get a ``DELETE`` for their arrow. Colour: red at contact, fading to green at the
sensing range (penetration red, stale grey). Every marker has a ``lifetime`` so nothing
stays on screen when the node stops publishing.
"""
from __future__ import annotations

import numpy as np
from boom_core.world.proximity import ProximityFlag, SensorDistances
from boom_ros.marker_cdr import ADD, ARROW, DELETE, SPHERE_LIST, MarkerArrayWriter

SHAFT_DIAMETER = 0.03   # m
HEAD_DIAMETER = 0.07    # m
HEAD_LENGTH = 0.10      # m
SENSOR_DIAMETER = 0.12  # m
_GREY = (0.5, 0.5, 0.5, 0.8)
_SENSOR_BLUE = (0.2, 0.4, 1.0, 0.9)


def distance_colours(distance: np.ndarray, sensing_range: float) -> np.ndarray:
    """(n, 4) RGBA: red (d <= 0) -> yellow -> green (d >= range), linear in s = d / range:
    r = min(1, 2 - 2 s), g = min(1, 2 s), b = 0, a = 0.9."""
    s = np.clip(np.asarray(distance, dtype=float) / sensing_range, 0.0, 1.0)
    out = np.empty((s.size, 4))
    out[:, 0] = np.minimum(1.0, 2.0 - 2.0 * s)
    out[:, 1] = np.minimum(1.0, 2.0 * s)
    out[:, 2] = 0.0
    out[:, 3] = 0.9
    return out


def proximity_markers(points: np.ndarray, sd: SensorDistances, stamp, sensing_range: float,
                      lifetime: float = 0.5, frame_id: str = 'world') -> bytes:
    """The serialized MarkerArray of one reading (module doc); ``points`` (ns,3) [m] and the
    reading finite (as published on /proximity), ``stamp`` a builtin_interfaces/Time, ``lifetime``
    [s]."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    stale = (sd.flags & int(ProximityFlag.STALE_STATE)) != 0
    none = (sd.flags & int(ProximityFlag.NO_OBSTACLE_IN_RANGE)) != 0
    colours = distance_colours(sd.distance, sensing_range)
    sensor_colours = colours.copy()
    sensor_colours[stale] = _GREY
    out = MarkerArrayWriter(stamp, frame_id, lifetime)
    out.add('proximity_sensors', 0, SPHERE_LIST, ADD, scale=(SENSOR_DIAMETER,) * 3, colour=_SENSOR_BLUE,
            points=pts, colours=sensor_colours)
    tips = pts + np.asarray(sd.vector, dtype=float)
    scale = (SHAFT_DIAMETER, HEAD_DIAMETER, HEAD_LENGTH)
    for i, (hidden, colour) in enumerate(zip((none | stale).tolist(), colours.tolist())):
        if hidden:
            out.add('proximity', i, ARROW, DELETE)
        else:
            out.add('proximity', i, ARROW, ADD, scale=scale, colour=colour, points=(pts[i], tips[i]))
    return out.bytes()
