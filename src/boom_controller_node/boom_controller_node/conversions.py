"""Message <-> array helpers of the controller node: joystick twist, visualization markers.

Joint states, drive commands, proximity and trajectories use the shared converters of
``boom_ros`` (joint_msgs, proximity_msgs, trajectory_msgs).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from boom_core.geometry.orientation import matrix_to_quat
from boom_ros.marker_cdr import ADD, ARROW, DELETE, MarkerArrayWriter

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


SETPOINT_COLOUR = (0.1, 0.9, 0.1, 1.0)
DISTANCE_COLOUR = (0.9, 0.5, 0.1, 1.0)


def visualization_markers(stamp, setpoint_p: np.ndarray | None, setpoint_r: np.ndarray | None,
                          sensor_points: np.ndarray | None, vectors: np.ndarray | None,
                          in_range: np.ndarray | None) -> bytes:
    """The serialized MarkerArray (``stamp`` a builtin_interfaces/Time, frame ``world``): the TCP
    setpoint (ARROW along the tool x axis, ns ``tcp_setpoint``) and one ARROW per sensor from the
    sensor point to its nearest obstacle point (ns ``sensor_distance``; DELETE for sensors with
    nothing in range). Non-finite data is skipped."""
    out = MarkerArrayWriter(stamp, FRAME_ID)
    if setpoint_p is not None and np.all(np.isfinite(setpoint_p)) and np.all(np.isfinite(setpoint_r)):
        p = np.asarray(setpoint_p, dtype=float).tolist()
        out.add('tcp_setpoint', 0, ARROW, ADD, pose=(*p, *matrix_to_quat(setpoint_r)), scale=(0.5, 0.06, 0.06),
                colour=SETPOINT_COLOUR)
    if sensor_points is not None:
        pts, vec = np.asarray(sensor_points, dtype=float), np.asarray(vectors, dtype=float)
        show = (np.asarray(in_range, dtype=bool) & np.isfinite(pts).all(axis=1)
                & np.isfinite(vec).all(axis=1)).tolist()
        tips = pts + vec
        for i, ok in enumerate(show):
            if ok:
                out.add('sensor_distance', i, ARROW, ADD, scale=(0.03, 0.06, 0.1), colour=DISTANCE_COLOUR,
                        points=(pts[i], tips[i]))
            else:
                out.add('sensor_distance', i, ARROW, DELETE, colour=DISTANCE_COLOUR)
    return out.bytes()
