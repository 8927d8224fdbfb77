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
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

SHAFT_DIAMETER = 0.03   # m
HEAD_DIAMETER = 0.07    # m
HEAD_LENGTH = 0.10      # m
SENSOR_DIAMETER = 0.12  # m
_GREY = ColorRGBA(r=0.5, g=0.5, b=0.5, a=0.8)


def distance_colour(distance: float, sensing_range: float) -> ColorRGBA:
    """Red (d <= 0) -> yellow -> green (d >= range), linear in d / range."""
    s = float(np.clip(distance / sensing_range, 0.0, 1.0))
    return ColorRGBA(r=min(1.0, 2.0 - 2.0 * s), g=min(1.0, 2.0 * s), b=0.0, a=0.9)


def _point(p) -> Point:
    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def proximity_markers(points: np.ndarray, sd: SensorDistances, stamp, sensing_range: float,
                      lifetime: float = 0.5, frame_id: str = 'world') -> MarkerArray:
    """Markers of one reading (module doc); ``points`` (ns,3) [m], ``lifetime`` [s]."""
    life = Duration(sec=int(lifetime), nanosec=round((lifetime % 1.0) * 1e9))
    stale = (sd.flags & int(ProximityFlag.STALE_STATE)) != 0
    none = (sd.flags & int(ProximityFlag.NO_OBSTACLE_IN_RANGE)) != 0
    sensors = Marker(ns='proximity_sensors', id=0, type=Marker.SPHERE_LIST, action=Marker.ADD,
                     lifetime=life)
    sensors.header.stamp, sensors.header.frame_id = stamp, frame_id
    sensors.pose.orientation.w = 1.0
    sensors.scale.x = sensors.scale.y = sensors.scale.z = SENSOR_DIAMETER
    sensors.color = ColorRGBA(r=0.2, g=0.4, b=1.0, a=0.9)
    sensors.points = [_point(p) for p in points]
    sensors.colors = [_GREY if stale[i] else distance_colour(sd.distance[i], sensing_range)
                      for i in range(len(points))]
    out = [sensors]
    for i, p in enumerate(points):
        m = Marker(ns='proximity', id=i, lifetime=life)
        m.header.stamp, m.header.frame_id = stamp, frame_id
        if none[i] or stale[i]:
            m.action = Marker.DELETE
        else:
            m.type, m.action = Marker.ARROW, Marker.ADD
            m.pose.orientation.w = 1.0
            m.points = [_point(p), _point(p + sd.vector[i])]
            m.scale.x, m.scale.y, m.scale.z = SHAFT_DIAMETER, HEAD_DIAMETER, HEAD_LENGTH
            m.color = distance_colour(sd.distance[i], sensing_range)
        out.append(m)
    return MarkerArray(markers=out)
