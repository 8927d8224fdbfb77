"""ObstacleSet -> visualization_msgs/MarkerArray on /obstacles (convention of .team/API.md).

Uses ``boom_ros.obstacle_msgs.obstacles_to_marker_array`` when the obstacles
package provides it; otherwise this local equivalent: SPHERE (scale.x =
diameter), CUBE (scale = size), CYLINDER (scale.x = diameter, scale.z =
height, axis = marker z); a plane is a CUBE in ns ``plane`` whose top face is
the plane (half-space below), :data:`PLANE_EXTENT` wide and
:data:`PLANE_THICKNESS` thick; marker id = obstacle id, ns = group
(``obstacles`` when empty). Every array starts with a DELETEALL marker, so an
array is the complete current set.
"""
from __future__ import annotations

from boom_core.obstacles import ObstacleSet
from geometry_msgs.msg import Pose as PoseMsg
from visualization_msgs.msg import Marker, MarkerArray

PLANE_EXTENT = 50.0  # m
PLANE_THICKNESS = 0.02  # m


def _pose(position, quaternion_xyzw) -> PoseMsg:
    p = PoseMsg()
    p.position.x, p.position.y, p.position.z = (float(v) for v in position)
    (p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w) = (float(v) for v in quaternion_xyzw)
    return p


def marker_array(obstacles: ObstacleSet, stamp, frame_id: str = 'world') -> MarkerArray:
    """The MarkerArray of ``obstacles`` (see the module docstring)."""
    try:
        from boom_ros.obstacle_msgs import obstacles_to_marker_array
    except ImportError:
        pass
    else:
        return obstacles_to_marker_array(obstacles, stamp, frame_id)
    clear = Marker(action=Marker.DELETEALL)
    clear.header.stamp, clear.header.frame_id = stamp, frame_id
    out = [clear]
    for ob in obstacles:
        m = Marker(id=ob.id, ns=ob.group or 'obstacles', action=Marker.ADD)
        m.header.stamp, m.header.frame_id = stamp, frame_id
        m.color.r, m.color.g, m.color.b, m.color.a = 0.8, 0.3, 0.2, 0.6
        position = ob.pose.position
        if ob.kind == 'sphere':
            m.type = Marker.SPHERE
            m.scale.x = m.scale.y = m.scale.z = 2.0 * ob.radius
        elif ob.kind == 'cylinder':
            m.type = Marker.CYLINDER
            m.scale.x = m.scale.y = 2.0 * ob.radius
            m.scale.z = ob.height
        elif ob.kind == 'box':
            m.type = Marker.CUBE
            m.scale.x, m.scale.y, m.scale.z = (float(s) for s in ob.size)
        else:  # plane: solid below local z = 0
            m.type, m.ns = Marker.CUBE, 'plane'
            m.scale.x = m.scale.y = PLANE_EXTENT
            m.scale.z = PLANE_THICKNESS
            position = position - 0.5 * PLANE_THICKNESS * ob.pose.rotation[:, 2]
        m.pose = _pose(position, ob.pose.quaternion())
        out.append(m)
    return MarkerArray(markers=out)
