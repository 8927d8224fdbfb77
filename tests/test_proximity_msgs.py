"""/proximity PointCloud2 <-> proximity readings (boom_ros.proximity_msgs)."""
import math
import struct

import numpy as np
import pytest
from boom_core.world.proximity import SensorDistances
from boom_ros import proximity_msgs
from boom_ros.proximity_msgs import (
    FIELDS,
    ProximityMsgError,
    proximity_bytes,
    proximity_from_bytes,
    proximity_from_msg,
    proximity_to_msg,
)
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2, PointField

NS = 16


@pytest.fixture
def rng():
    return np.random.default_rng(11)


def _reading(rng, ns=NS):
    points = rng.uniform(-5, 5, (ns, 3))
    vector = rng.standard_normal((ns, 3))
    distance = rng.uniform(-0.2, 2.0, ns)
    flags = rng.integers(0, 8, ns)
    return points, SensorDistances(distance, vector, np.full(ns, 3), flags)


def test_round_trip_through_serialisation_is_bit_exact(rng):
    points, sd = _reading(rng)
    msg = deserialize_message(serialize_message(proximity_to_msg(7.25, points, sd)), PointCloud2)
    r = proximity_from_msg(msg, n_sensors=NS)
    np.testing.assert_array_equal(r.points, points)
    np.testing.assert_array_equal(r.vector, sd.vector)
    np.testing.assert_array_equal(r.distance, sd.distance)
    np.testing.assert_array_equal(r.flags, sd.flags)
    np.testing.assert_array_equal(r.sensor_id, np.arange(NS))
    assert r.stamp == 7.25
    assert msg.header.frame_id == 'world'


def test_wire_layout_matches_the_convention_read_with_struct(rng):
    points, sd = _reading(rng, 3)
    msg = proximity_to_msg(1.0, points, sd)
    assert [(f.name, f.offset, f.datatype, f.count) for f in msg.fields] == [
        (n, 8 * i, PointField.FLOAT64, 1) for i, n in enumerate(FIELDS)]
    assert (msg.height, msg.width, msg.point_step, msg.row_step) == (1, 3, 72, 216)
    assert not msg.is_bigendian and msg.is_dense
    data = bytes(msg.data)
    for i in range(3):
        row = struct.unpack_from('<9d', data, 72 * i)
        assert row[:3] == tuple(points[i]) and row[3:6] == tuple(sd.vector[i])
        assert row[6] == sd.distance[i] and row[7] == i and row[8] == sd.flags[i]


def test_decoder_accepts_permuted_fields_and_rows_and_sorts_by_id(rng):
    points, sd = _reading(rng, 4)
    order = [8, 2, 0, 7, 5, 6, 1, 4, 3]          # field storage order
    perm = np.array([2, 0, 3, 1])                # row order on the wire
    cols = {'x': points[:, 0], 'y': points[:, 1], 'z': points[:, 2], 'dx': sd.vector[:, 0],
            'dy': sd.vector[:, 1], 'dz': sd.vector[:, 2], 'distance': sd.distance,
            'id': np.arange(4.0), 'flags': sd.flags.astype(float)}
    msg = PointCloud2(height=1, width=4, point_step=80, row_step=320, is_bigendian=False)
    msg.header.frame_id = 'world'
    msg.fields = [PointField(name=FIELDS[k], offset=8 * j, datatype=PointField.FLOAT64, count=1)
                  for j, k in enumerate(order)]
    data = bytearray(320)
    for r, i in enumerate(perm):
        struct.pack_into('<9d', data, 80 * r, *(cols[FIELDS[k]][i] for k in order))
    msg.data = bytes(data)
    r = proximity_from_msg(msg)
    np.testing.assert_array_equal(r.points, points)
    np.testing.assert_array_equal(r.distance, sd.distance)
    np.testing.assert_array_equal(r.flags, sd.flags)


@pytest.mark.parametrize('field,index', [('points', (2, 1)), ('vector', (0, 2)), ('distance', (5,))])
@pytest.mark.parametrize('bad', [math.nan, math.inf])
def test_encoder_refuses_non_finite_values_naming_field_and_sensor(rng, field, index, bad):
    points, sd = _reading(rng)
    arrays = {'points': points.copy(), 'vector': sd.vector.copy(), 'distance': sd.distance.copy()}
    arrays[field][index] = bad
    sd2 = SensorDistances(arrays['distance'], arrays['vector'], sd.obstacle_id, sd.flags)
    with pytest.raises(ProximityMsgError, match=rf'{field}\[sensor {index[0]}\]'):
        proximity_to_msg(0.0, arrays['points'], sd2)


def test_encoder_refuses_bad_flags_and_shapes(rng):
    points, sd = _reading(rng)
    flags = sd.flags.copy()
    flags[4] = 8
    with pytest.raises(ProximityMsgError, match=r'flags\[sensor 4\]'):
        proximity_to_msg(0.0, points, SensorDistances(sd.distance, sd.vector, sd.obstacle_id, flags))
    with pytest.raises(ProximityMsgError, match='vector: expected shape'):
        proximity_to_msg(0.0, points, SensorDistances(sd.distance, sd.vector[:-1], sd.obstacle_id, sd.flags))
    with pytest.raises(ProximityMsgError, match='stamp'):
        proximity_to_msg(-1.0, points, sd)


def _good(rng):
    points, sd = _reading(rng, 5)
    return proximity_to_msg(2.0, points, sd)


def _set(msg, sensor, field, value):
    data = bytearray(msg.data)
    struct.pack_into('<d', data, 72 * sensor + 8 * FIELDS.index(field), value)
    msg.data = bytes(data)
    return msg


@pytest.mark.parametrize('mutate,match', [
    (lambda m: setattr(m.header, 'frame_id', 'map'), "frame_id: expected 'world', got 'map'"),
    (lambda m: setattr(m, 'fields', m.fields[:-1]), r"fields: missing \['flags'\]"),
    (lambda m: setattr(m.fields[6], 'datatype', PointField.FLOAT32), r'fields\[distance\]: expected FLOAT64'),
    (lambda m: setattr(m.fields[0], 'count', 3), r'fields\[x\]: expected FLOAT64 .* count 3'),
    (lambda m: setattr(m, 'height', 5), 'height: expected 1'),
    (lambda m: setattr(m, 'row_step', 10), 'row_step: expected'),
    (lambda m: setattr(m, 'data', bytes(m.data)[:-8]), 'data: expected 360 bytes, got 352'),
    (lambda m: _set(m, 3, 'distance', math.nan), r'distance\[point 3\]: must be finite'),
    (lambda m: _set(m, 1, 'dy', -math.inf), r'dy\[point 1\]: must be finite'),
    (lambda m: _set(m, 2, 'id', 0.0), 'id: expected each sensor index 0..4 exactly once'),
    (lambda m: _set(m, 2, 'id', 2.5), 'id: expected each sensor index'),
    (lambda m: _set(m, 0, 'flags', 1.5), r'flags\[sensor 0\]: 1.5'),
    (lambda m: _set(m, 4, 'flags', 9.0), r'flags\[sensor 4\]: 9.0'),
])
def test_decoder_rejects_malformed_messages_with_a_named_field(rng, mutate, match):
    msg = _good(rng)
    mutate(msg)
    with pytest.raises(ProximityMsgError, match=match):
        proximity_from_msg(msg)


def test_decoder_checks_the_expected_sensor_count(rng):
    with pytest.raises(ProximityMsgError, match='width: expected 16 points .* got 5'):
        proximity_from_msg(_good(rng), n_sensors=16)


def test_valid_mask_excludes_stale_and_out_of_range_sensors(rng):
    points, sd = _reading(rng, 8)
    flags = np.arange(8)
    r = proximity_from_msg(proximity_to_msg(0.0, points, SensorDistances(
        sd.distance, sd.vector, sd.obstacle_id, flags)))
    np.testing.assert_array_equal(r.valid(), [(f & 1) == 0 and (f & 4) == 0 for f in range(8)])
    np.testing.assert_array_equal(r.sensor_distances().obstacle_id, -1)


# -- the serialized form (raw publish and subscription) ---------------------------------------------

def _same(a, b):
    assert a.stamp == b.stamp
    for f in ('sensor_id', 'points', 'vector', 'distance', 'flags'):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))


@pytest.mark.parametrize('ns', [0, 1, 5, 16])
@pytest.mark.parametrize('stamp', [0.0, 7.25, 1798129056.298516])
def test_serialized_encoder_is_the_message_rclpy_deserializes_and_decodes_like_rclpy(rng, ns, stamp):
    points, sd = _reading(rng, ns)
    data = proximity_bytes(stamp, points, sd)
    msg = proximity_to_msg(stamp, points, sd)
    assert deserialize_message(data, PointCloud2) == msg
    assert len(data) == len(serialize_message(msg))
    _same(proximity_from_bytes(data, ns), proximity_from_msg(msg, ns))
    # rclpy's own serialization (uninitialised padding: either path) decodes to the same reading
    _same(proximity_from_bytes(serialize_message(msg), ns), proximity_from_msg(msg, ns))


@pytest.mark.parametrize('ns', [1, 5, 12, 16])
def test_a_reading_padded_to_four_bytes_as_fast_dds_delivers_it_is_read_directly(rng, ns, monkeypatch):
    """A 16-sensor /proximity is 1397 bytes when serialized and arrives as 1400 (recorded in the demo's
    MCAP): the direct decoder takes both; rclpy's deserializer is not called."""
    points, sd = _reading(rng, ns)
    data = proximity_bytes(3.5, points, sd)
    expected = proximity_from_bytes(data, ns)
    padded = data + b'\x00' * (-len(data) % 4)

    def fail(*args):
        raise AssertionError('the direct decoder fell back to rclpy')
    monkeypatch.setattr(proximity_msgs.cdr, 'deserialize', fail)
    _same(proximity_from_bytes(padded, ns), expected)
    _same(proximity_from_bytes(data, ns), expected)
    with pytest.raises(AssertionError, match='fell back'):        # 4 bytes more is no padding
        proximity_from_bytes(padded + b'\x00' * 4, ns)


@pytest.mark.parametrize('sensor,field,value,match', [
    (3, 'distance', math.nan, r'distance\[point 3\]: must be finite'),
    (1, 'dy', -math.inf, r'dy\[point 1\]: must be finite'),
    (2, 'id', 0.0, 'id: expected each sensor index 0..4 exactly once'),
    (0, 'flags', 1.5, r'flags\[sensor 0\]: 1.5'),
])
def test_direct_decoder_refuses_bad_values_as_the_validating_decoder(rng, sensor, field, value, match):
    points, sd = _reading(rng, 5)
    data = bytearray(proximity_bytes(2.0, points, sd))
    struct.pack_into('<d', data, len(data) - 1 - 72 * 5 + 72 * sensor + 8 * FIELDS.index(field), value)
    with pytest.raises(ProximityMsgError, match=match):
        proximity_from_bytes(bytes(data), 5)
    with pytest.raises(ProximityMsgError, match=match):
        proximity_from_msg(deserialize_message(bytes(data), PointCloud2), 5)


def test_foreign_layouts_take_the_validating_path(rng):
    """Another field order (located by name: the same reading), a wrong width, a wrong frame."""
    points, sd = _reading(rng, 5)
    msg = proximity_to_msg(2.0, points, sd)
    msg.fields = list(reversed(msg.fields))
    _same(proximity_from_bytes(serialize_message(msg), 5), proximity_from_msg(proximity_to_msg(2.0, points, sd), 5))
    with pytest.raises(ProximityMsgError, match='width: expected 16 points .* got 5'):
        proximity_from_bytes(proximity_bytes(2.0, points, sd), 16)
    with pytest.raises(ProximityMsgError, match="frame_id: expected 'world', got 'map'"):
        proximity_from_bytes(proximity_bytes(2.0, points, sd, frame_id='map'), 5)
