"""The direct MarkerArray writer and the two marker builders on it, against rclpy's own messages."""
import math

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
from visualization_msgs.msg import Marker, MarkerArray, UVCoordinate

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


# -- read_marker_array: the obstacle fields of a serialized MarkerArray, against rclpy -------------------

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_F64 = st.floats(allow_nan=True, allow_infinity=True, width=64)
_F32 = st.floats(allow_nan=False, allow_infinity=False, width=32)
_TEXT = st.text(max_size=12)        # any unicode: UTF-8 of 1-4 bytes, odd lengths shift the alignment
_I32 = st.integers(-2**31, 2**31 - 1)


@st.composite
def _markers(draw) -> Marker:
    m = Marker()
    m.header.stamp = Time(sec=draw(_I32), nanosec=draw(st.integers(0, 999_999_999)))
    m.header.frame_id = draw(st.sampled_from(['', 'world', 'map']) | _TEXT)
    m.ns = draw(_TEXT)
    m.id, m.action = draw(_I32), draw(st.sampled_from([0, 2, 3]) | _I32)
    m.type = draw(st.sampled_from([1, 2, 3]) | _I32)
    for field, names in ((m.pose.position, 'xyz'), (m.pose.orientation, 'xyzw'), (m.scale, 'xyz')):
        for name in names:
            setattr(field, name, draw(_F64))
    m.color = ColorRGBA(r=draw(_F32), g=0.5, b=0.25, a=1.0)
    m.lifetime = Duration(sec=draw(st.integers(0, 100)), nanosec=7)
    m.frame_locked = draw(st.booleans())
    m.points = [Point(x=float(i), y=-1.0, z=2.5) for i in range(draw(st.integers(0, 3)))]
    m.colors = [ColorRGBA(r=0.1, g=0.2, b=0.3, a=0.4)] * draw(st.integers(0, 2))
    m.texture_resource = draw(_TEXT)
    m.texture.header.frame_id = draw(_TEXT)
    m.texture.format = draw(_TEXT)
    m.texture.data = bytes(draw(st.integers(0, 7)))
    m.uv_coordinates = [UVCoordinate(u=0.5, v=0.25)] * draw(st.integers(0, 2))
    m.text = draw(st.sampled_from(['', '{"velocity": [0.1, 0.0, -0.2]}', '{bad']) | _TEXT)
    m.mesh_resource = draw(_TEXT)
    m.mesh_file.filename = draw(_TEXT)
    m.mesh_file.data = bytes(draw(st.integers(0, 5)))
    m.mesh_use_embedded_materials = draw(st.booleans())
    return m


def _fields(m) -> tuple:
    """The fields read_marker_array reads, from an rclpy Marker or a MarkerView (NaN as a marker)."""
    nums = [m.pose.position.x, m.pose.position.y, m.pose.position.z, m.pose.orientation.x,
            m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w, m.scale.x, m.scale.y, m.scale.z]
    return (m.header.frame_id, m.ns, m.id, m.type, m.action, m.text,
            tuple('nan' if math.isnan(v) else v for v in nums))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_markers(), max_size=4))
def test_read_marker_array_gives_the_obstacle_fields_rclpy_deserializes(markers):
    from boom_ros.marker_cdr import read_marker_array
    data = serialize_message(MarkerArray(markers=markers))
    view = read_marker_array(data)
    assert view is not None, 'a serialized MarkerArray was not read'
    ref = deserialize_message(data, MarkerArray)
    assert [_fields(m) for m in view.markers] == [_fields(m) for m in ref.markers]
    assert [(m.header.sec, m.header.nanosec) for m in view.markers] == \
        [(m.header.stamp.sec, m.header.stamp.nanosec) for m in ref.markers]
    for pad in (1, 2, 3):          # the payload as Fast DDS delivers it (padded to 4) is read too
        assert [_fields(m) for m in read_marker_array(data + bytes(pad)).markers] == [_fields(m) for m in view.markers]
    assert read_marker_array(data + bytes(4)) is None
    for cut in range(1, min(len(data) - 4, 40)):   # truncated: refused, never an exception
        assert read_marker_array(data[:len(data) - 3 - cut]) is None


def test_read_marker_array_refuses_other_encodings_and_corrupt_counts():
    from boom_ros.marker_cdr import read_marker_array
    data = serialize_message(MarkerArray(markers=[Marker(ns='a', id=1)]))
    assert read_marker_array(data) is not None
    assert read_marker_array(b'\x00\x00' + data[2:]) is None               # big endian (00 00)
    assert read_marker_array(data[:4] + b'\xff\xff\xff\x7f' + data[8:]) is None   # 2^31 markers
    assert read_marker_array(data[:4]) is None and read_marker_array(b'') is None
    bad_utf8 = bytearray(data)
    at = bytes(data).index(b'a\x00')
    bad_utf8[at] = 0xff                                                    # ns no longer UTF-8
    assert read_marker_array(bytes(bad_utf8)) is None
    nul = bytes(serialize_message(MarkerArray(markers=[Marker(ns='abcd', id=1)])))
    at = nul.index(b'abcd\x00')
    nul = nul[:at + 1] + b'\x00' + nul[at + 2:]                       # ns 'a\0cd': rclpy reads 'a'
    assert deserialize_message(nul, MarkerArray).markers[0].ns == 'a'
    assert read_marker_array(nul) is None                                  # not read otherwise: rclpy decides


def test_applying_the_read_array_gives_the_obstacles_and_rejections_of_the_rclpy_message():
    from boom_core.world.obstacles import Box, ObstacleSet, Pose, Sphere
    from boom_ros.marker_cdr import read_marker_array
    from boom_ros.obstacle_msgs import apply_marker_array, obstacles_to_marker_array
    world = ObstacleSet([Sphere(id=1, radius=0.3, pose=Pose.from_orientation([1.0, 2.0, 3.0]), velocity=[0.1, 0, 0]),
                         Box(id=2, size=[1.0, 2.0, 0.5], group='facade',
                             pose=Pose.from_orientation([0.0, 0.0, 1.0], [0.0, 0.0, 0.38268343, 0.92387953]))])
    msg = obstacles_to_marker_array(world, Time(sec=5))
    bad = Marker(ns='x', id=9, type=Marker.SPHERE, action=Marker.ADD)     # zero scale: rejected
    bad.pose.orientation.w = 1.0
    gone = Marker(ns='', id=1, action=Marker.DELETE)
    msg.markers = [*msg.markers, bad, gone]
    data = serialize_message(msg)
    got, errors = apply_marker_array(ObstacleSet(), read_marker_array(data))
    want, want_errors = apply_marker_array(ObstacleSet(), deserialize_message(data, MarkerArray))
    assert errors == want_errors and len(errors) == 1 and "ns='x' id=9" in errors[0]
    assert [repr(p) for p in got] == [repr(p) for p in want] and got.ids == (2,)
