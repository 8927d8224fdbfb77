"""The direct MarkerArray writer and the two marker builders on it, against rclpy's own messages."""
import numpy as np
import pytest
from boom_controller_node.conversions import visualization_markers
from boom_core.geometry.orientation import matrix_to_quat, quat_to_matrix
from boom_core.world.proximity import ProximityFlag, SensorDistances
from boom_ros import cdr
from boom_ros.marker_cdr import ADD, ARROW, DELETE, SPHERE_LIST, MarkerArrayWriter
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point
from proximity_sensor_sim.markers import proximity_markers
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

RNG = np.random.default_rng(11)
STAMP = Time(sec=1797545043, nanosec=999_999_999)


def _reference(stamp, frame_id, lifetime, ns, mid, kind, action, pose, scale, colour, points, colours) -> Marker:
    """The marker built field by field with rclpy (the independent side)."""
    m = Marker(ns=ns, id=mid, type=kind, action=action)
    m.header.stamp, m.header.frame_id = stamp, frame_id
    sec, nsec = cdr.time_parts(lifetime)
    m.lifetime = Duration(sec=sec, nanosec=nsec)
    m.pose.position.x, m.pose.position.y, m.pose.position.z = pose[:3]
    o = m.pose.orientation
    o.x, o.y, o.z, o.w = pose[3:]
    m.scale.x, m.scale.y, m.scale.z = scale
    m.color = ColorRGBA(r=colour[0], g=colour[1], b=colour[2], a=colour[3])
    m.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in points]
    m.colors = [ColorRGBA(r=float(c[0]), g=float(c[1]), b=float(c[2]), a=float(c[3])) for c in colours]
    return m


def _float32(values):
    return tuple(float(np.float32(v)) for v in values)


@pytest.mark.parametrize('frame_id,lifetime', [('world', 0.0), ('', 0.5), ('ö_frame/x', 1.999999999999)])
def test_written_marker_arrays_deserialize_with_rclpy_to_the_markers_rclpy_builds(frame_id, lifetime):
    """Markers with 0-5 points and 0-5 colours (as arrays, float64 colours or lists of rows), ns of 0-4
    characters after a frame_id of 0-10 bytes (the pose's 8-alignment with and without padding),
    DELETE and ADD: rclpy reads the written bytes as the MarkerArray built field by field, and its
    own serialization has the same length."""
    writer = MarkerArrayWriter(STAMP, frame_id, lifetime)
    ref = MarkerArray()
    for mid in range(12):
        ns = 'n' * (mid % 5)
        kind, action = (SPHERE_LIST, ADD) if mid % 3 else (ARROW, DELETE)
        pose = (*RNG.normal(size=3), *matrix_to_quat(quat_to_matrix(RNG.normal(size=4))))
        scale = tuple(RNG.uniform(0.01, 1.0, size=3))
        colour = _float32(RNG.uniform(size=4))
        points = RNG.normal(size=(mid % 6, 3))
        colours = RNG.uniform(size=((mid * 7) % 6, 4)).astype(np.float32)
        given_points = points.tolist() if mid % 4 == 1 else points
        given_colours = colours.astype(float) if mid % 4 == 2 else colours
        writer.add(ns, mid, kind, action, pose=pose, scale=scale, colour=colour, points=given_points,
                   colours=given_colours)
        ref.markers.append(_reference(STAMP, frame_id, lifetime, ns, mid, kind, action, pose, scale, colour,
                                      points, colours))
    data = writer.bytes()
    assert len(writer) == 12
    assert deserialize_message(data, MarkerArray) == ref
    assert len(data) == len(serialize_message(ref))


def test_points_or_colours_of_another_shape_are_refused_not_reinterpreted():
    writer = MarkerArrayWriter(STAMP, 'world')
    with pytest.raises(ValueError, match=r'\(2, 3\)'):
        writer.add('x', 0, points=np.zeros((2, 6)))          # not 4 points
    with pytest.raises(ValueError):
        writer.add('x', 0, colours=np.zeros((3, 3)))


def test_an_empty_writer_is_an_empty_marker_array():
    data = MarkerArrayWriter(STAMP, 'world').bytes()
    assert deserialize_message(data, MarkerArray) == MarkerArray()
    assert data == serialize_message(MarkerArray())


def _reading(ns=6):
    pts = RNG.normal(size=(ns, 3))
    vec = RNG.normal(size=(ns, 3))
    dist = np.linalg.norm(vec, axis=1)
    flags = np.zeros(ns, dtype=int)
    flags[1] = int(ProximityFlag.NO_OBSTACLE_IN_RANGE)
    flags[2] = int(ProximityFlag.STALE_STATE | ProximityFlag.NO_OBSTACLE_IN_RANGE)
    flags[3] = int(ProximityFlag.PENETRATION)
    dist[3] = -0.05
    dist[4] = 10.0                          # beyond the range: green
    return pts, SensorDistances(dist, vec, np.arange(ns), flags, None)


def test_proximity_markers_draw_the_sensors_and_an_arrow_per_sensor_with_an_obstacle_in_range():
    """The SPHERE_LIST holds every sensor point (stale grey, else red at contact -> green at the
    range), each sensor with an obstacle in range an ARROW from its point to point + vector, each
    other sensor a DELETE of its arrow; every marker carries the lifetime."""
    pts, sd = _reading()
    msg = deserialize_message(proximity_markers(pts, sd, STAMP, 5.0, lifetime=0.5), MarkerArray)
    sensors, *arrows = msg.markers
    assert (sensors.ns, sensors.type, sensors.action) == ('proximity_sensors', Marker.SPHERE_LIST, Marker.ADD)
    np.testing.assert_array_equal([[p.x, p.y, p.z] for p in sensors.points], pts)
    rgba = np.array([[c.r, c.g, c.b, c.a] for c in sensors.colors])
    np.testing.assert_allclose(rgba[2], [0.5, 0.5, 0.5, 0.8], atol=1e-7)      # stale
    np.testing.assert_allclose(rgba[3], [1.0, 0.0, 0.0, 0.9], atol=1e-7)      # penetration: red
    np.testing.assert_allclose(rgba[4], [0.0, 1.0, 0.0, 0.9], atol=1e-7)      # beyond the range: green
    s = sd.distance[0] / 5.0
    np.testing.assert_allclose(rgba[0], [min(1, 2 - 2 * s), min(1, 2 * s), 0.0, 0.9], atol=1e-7)
    assert [a.id for a in arrows] == list(range(6)) and {a.ns for a in arrows} == {'proximity'}
    for i, a in enumerate(arrows):
        assert (a.lifetime.sec, a.lifetime.nanosec) == (0, 500_000_000) and a.header.stamp == STAMP
        if i in (1, 2):
            assert a.action == Marker.DELETE
            continue
        assert (a.type, a.action) == (Marker.ARROW, Marker.ADD)
        np.testing.assert_array_equal([[p.x, p.y, p.z] for p in a.points], [pts[i], pts[i] + sd.vector[i]])
        assert (a.scale.x, a.scale.y, a.scale.z) == (0.03, 0.07, 0.10)      # shaft, head diameter, head length
        np.testing.assert_allclose([a.color.r, a.color.g, a.color.b, a.color.a], rgba[i], atol=1e-7)


def test_controller_markers_show_the_setpoint_pose_and_skip_non_finite_sensors():
    rot = quat_to_matrix(np.array([0.1, -0.2, 0.3, 0.9]))
    pts = RNG.normal(size=(4, 3))
    vec = RNG.normal(size=(4, 3))
    vec[2, 1] = np.nan
    in_range = np.array([True, False, True, True])
    msg = deserialize_message(visualization_markers(STAMP, np.array([1.0, 2.0, 3.0]), rot, pts, vec, in_range),
                              MarkerArray)
    tcp, *arrows = msg.markers
    assert tcp.ns == 'tcp_setpoint' and (tcp.pose.position.x, tcp.pose.position.y, tcp.pose.position.z) == (1, 2, 3)
    o = tcp.pose.orientation
    np.testing.assert_allclose(quat_to_matrix(np.array([o.x, o.y, o.z, o.w])), rot, atol=1e-12)
    assert [a.action for a in arrows] == [Marker.ADD, Marker.DELETE, Marker.DELETE, Marker.ADD]
    np.testing.assert_array_equal([[p.x, p.y, p.z] for p in arrows[3].points], [pts[3], pts[3] + vec[3]])
    nan_setpoint = visualization_markers(STAMP, np.array([np.nan, 0, 0]), rot, None, None, None)
    assert deserialize_message(nan_setpoint, MarkerArray).markers == []
