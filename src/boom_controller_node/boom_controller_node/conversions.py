"""Message <-> array helpers of the controller node: joystick twist, visualization markers.

Joint states, drive commands, proximity and trajectories use the shared converters of
``boom_ros`` (joint_msgs, proximity_msgs, trajectory_msgs).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from boom_core.geometry.orientation import matrix_to_quat
from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

FRAME_ID = 'world'


def joy_twist(axes: Sequence[float], buttons: Sequence[int], axis_map: Sequence[int], deadman: int,
              linear_scale: float, angular_scale: float) -> np.ndarray | None:
    """TCP twist [vx vy vz wx wy wz] (world, m/s and rad/s) from a Joy message, or None.

    ``axis_map[k]`` is the Joy axis for twist component k (-1: unused); axis values are
    clipped to [-1, 1] and scaled by ``linear_scale`` / ``angular_scale``. None when the
    deadman button (index ``deadman``; -1: no deadman) is not held, or any used axis is
    missing or non-finite.
    """
    if deadman >= 0 and (deadman >= len(buttons) or not buttons[deadman]):
        return None
    twist = np.zeros(6)
    for k, ax in enumerate(axis_map):
        if ax < 0:
            continue
        if ax >= len(axes) or not np.isfinite(axes[ax]):
            return None
        twist[k] = float(np.clip(axes[ax], -1.0, 1.0)) * (linear_scale if k < 3 else angular_scale)
    return twist


def _marker(ns: str, mid: int, kind: int, stamp, rgba: tuple) -> Marker:
    m = Marker()
    m.header.frame_id = FRAME_ID
    m.header.stamp = stamp
    m.ns, m.id, m.type, m.action = ns, mid, kind, Marker.ADD
    m.color.r, m.color.g, m.color.b, m.color.a = rgba
    m.pose.orientation.w = 1.0
    return m


def _point(p) -> Point:
    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def visualization_markers(stamp, setpoint_p: np.ndarray | None, setpoint_r: np.ndarray | None,
                          sensor_points: np.ndarray | None, vectors: np.ndarray | None,
                          in_range: np.ndarray | None) -> MarkerArray:
    """Markers: the TCP setpoint (ARROW along the tool x axis, ns ``tcp_setpoint``) and one ARROW
    per sensor from the sensor point to its nearest obstacle point (ns ``sensor_distance``;
    DELETE for sensors with nothing in range). Non-finite data is skipped."""
    out = MarkerArray()
    if setpoint_p is not None and np.all(np.isfinite(setpoint_p)) and np.all(np.isfinite(setpoint_r)):
        m = _marker('tcp_setpoint', 0, Marker.ARROW, stamp, (0.1, 0.9, 0.1, 1.0))
        m.pose.position = _point(setpoint_p)
        x, y, z, w = matrix_to_quat(setpoint_r)
        m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = x, y, z, w
        m.scale.x, m.scale.y, m.scale.z = 0.5, 0.06, 0.06
        out.markers.append(m)
    if sensor_points is not None:
        pts, vec = np.asarray(sensor_points, dtype=float), np.asarray(vectors, dtype=float)
        show = (np.asarray(in_range, dtype=bool) & np.isfinite(pts).all(axis=1)
                & np.isfinite(vec).all(axis=1)).tolist()
        for i, (p, q, ok) in enumerate(zip(pts.tolist(), (pts + vec).tolist(), show)):
            m = _marker('sensor_distance', i, Marker.ARROW, stamp, (0.9, 0.5, 0.1, 1.0))
            if not ok:
                m.action = Marker.DELETE
            else:
                m.points = [Point(x=p[0], y=p[1], z=p[2]), Point(x=q[0], y=q[1], z=q[2])]
                m.scale.x, m.scale.y, m.scale.z = 0.03, 0.06, 0.1
            out.markers.append(m)
    return out
