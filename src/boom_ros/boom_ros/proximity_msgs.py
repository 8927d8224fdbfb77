"""Proximity readings <-> ``sensor_msgs/PointCloud2`` (the /proximity topic).

Convention (docs/interfaces.md): one point per sensor, ``height = 1``,
``width = ns``, little-endian, nine FLOAT64 fields (``count = 1``) at offsets
0, 8, ..., 64 (``point_step = 72``):

========  =====  ============================================================
field     units  meaning
========  =====  ============================================================
x y z     m      sensor point in "world"
dx dy dz  m      vector sensor -> nearest obstacle point, world (0 if flag 1)
distance  m      signed shortest distance, < 0 = penetration depth
                 (= sensing range when flag 1 is set)
id        -      sensor index in ``BoomModel.sensor_names`` (integral value)
flags     -      :class:`boom_core.world.proximity.ProximityFlag` bits (integral):
                 1 no obstacle within range, 2 penetration, 4 stale joint_states
========  =====  ============================================================

``header.stamp`` is the stamp of the /joint_states configuration the points were
computed from; ``header.frame_id = "world"``. Nothing non-finite is ever put on the
wire: :func:`proximity_to_msg` refuses it. :func:`proximity_from_msg` (the
controller's side) locates the fields by name, so extra fields or another field
order are accepted, and raises :class:`ProximityMsgError` naming the bad field,
sensor and value.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from boom_core.world.proximity import ProximityFlag, SensorDistances
from sensor_msgs.msg import PointCloud2, PointField

from boom_ros import cdr
from boom_ros.joint_msgs import JointMsgError, sec_to_stamp, stamp_to_sec

FRAME_ID = 'world'
FIELDS = ('x', 'y', 'z', 'dx', 'dy', 'dz', 'distance', 'id', 'flags')
POINT_STEP = 8 * len(FIELDS)
_ALL_FLAGS = int(ProximityFlag.NO_OBSTACLE_IN_RANGE | ProximityFlag.PENETRATION
                 | ProximityFlag.STALE_STATE)


class ProximityMsgError(ValueError):
    """A /proximity message (or the data to encode) is malformed; names the field and value."""


@dataclass(frozen=True)
class ProximityReading:
    """A decoded /proximity message, rows sorted by sensor index.

    ``stamp`` [s] of the configuration used; ``sensor_id`` (ns,) int = 0..ns-1;
    ``points`` (ns,3) [m] world; ``vector`` (ns,3) [m] sensor -> nearest obstacle point;
    ``distance`` (ns,) [m] signed; ``flags`` (ns,) int ProximityFlag bits. Arrays read-only.
    """

    stamp: float
    sensor_id: np.ndarray
    points: np.ndarray
    vector: np.ndarray
    distance: np.ndarray
    flags: np.ndarray

    def sensor_distances(self) -> SensorDistances:
        """As the core's :class:`SensorDistances` (``obstacle_id`` is not on the wire: -1); built once
        per reading (a control loop asks for it every tick), its arrays read-only."""
        cached = self.__dict__.get('_sensor_distances')
        if cached is None:
            cached = SensorDistances(self.distance, self.vector,
                                     _readonly(np.full(self.distance.shape, -1, dtype=int)), self.flags)
            object.__setattr__(self, '_sensor_distances', cached)
        return cached

    def valid(self) -> np.ndarray:
        """(ns,) bool: sensors whose distance may be used (not stale, an obstacle in range)."""
        bad = int(ProximityFlag.STALE_STATE | ProximityFlag.NO_OBSTACLE_IN_RANGE)
        return (self.flags & bad) == 0


def _fields() -> list[PointField]:
    return [PointField(name=n, offset=8 * i, datatype=PointField.FLOAT64, count=1)
            for i, n in enumerate(FIELDS)]


def _finite(name: str, arr: np.ndarray, shape: tuple) -> np.ndarray:
    a = np.asarray(arr, dtype=float)
    if a.shape != shape:
        raise ProximityMsgError(f'{name}: expected shape {shape}, got {a.shape}')
    bad = ~np.isfinite(a)
    if bad.any():
        i = np.argwhere(bad)[0]
        raise ProximityMsgError(f'{name}[sensor {int(i[0])}]: refusing to publish non-finite '
                                f'value {float(a[tuple(i)])!r}')
    return a


def _wire_table(stamp: float, points, distances: SensorDistances):
    """(stamp as ``builtin_interfaces/Time``, (ns, 9) little-endian float64 table) of one update, checked
    as :func:`proximity_to_msg` documents."""
    pts = np.asarray(points, dtype=float)
    ns = pts.shape[0] if pts.ndim == 2 else -1
    if ns < 0:
        raise ProximityMsgError(f'points: expected shape (ns, 3), got {pts.shape}')
    cols = np.empty((ns, len(FIELDS)), dtype='<f8')
    cols[:, 0:3] = _finite('points', pts, (ns, 3))
    cols[:, 3:6] = _finite('vector', distances.vector, (ns, 3))
    cols[:, 6] = _finite('distance', distances.distance, (ns,))
    cols[:, 7] = np.arange(ns)
    flags = np.asarray(distances.flags)
    if flags.shape != (ns,):
        raise ProximityMsgError(f'flags: expected shape ({ns},), got {flags.shape}')
    if ((flags < 0) | (flags > _ALL_FLAGS)).any():
        i = int(np.argmax((flags < 0) | (flags > _ALL_FLAGS)))
        raise ProximityMsgError(f'flags[sensor {i}]: {flags[i].item()!r} is not a bitmask of 1|2|4')
    cols[:, 8] = flags
    try:
        header_stamp = sec_to_stamp(float(stamp))
    except JointMsgError as exc:
        raise ProximityMsgError(str(exc)) from None
    return header_stamp, cols


def proximity_to_msg(stamp: float, points, distances: SensorDistances,
                     frame_id: str = FRAME_ID) -> PointCloud2:
    """The /proximity PointCloud2 of one update.

    :param stamp: [s] stamp of the joint_states configuration used (finite, >= 0).
    :param points: (ns,3) [m] sensor points in world.
    :param distances: ``distance`` (ns,), ``vector`` (ns,3), ``flags`` (ns,) for the same sensors
        (``obstacle_id`` is not transmitted). Row i is sensor index i.
    :raises ProximityMsgError: wrong shapes, non-finite values, flags outside 0..7.
    """
    header_stamp, cols = _wire_table(stamp, points, distances)
    ns = cols.shape[0]
    msg = PointCloud2()
    msg.header.stamp = header_stamp
    msg.header.frame_id = frame_id
    msg.height = 1
    msg.width = ns
    msg.fields = _fields()
    msg.is_bigendian = False
    msg.point_step = POINT_STEP
    msg.row_step = POINT_STEP * ns
    msg.is_dense = True
    msg.data = cols.tobytes()
    return msg


# -- the serialized form (raw publish / subscription): rclpy converts a PointCloud2 field by field
#    (~0.3-0.4 ms per message each way in the loaded graph); the stack's own layout is written and read
#    directly. XCDR1 little endian: 4-byte encapsulation, header.stamp (int32 sec, uint32 nanosec),
#    then everything up to the data bytes is fixed for a given frame_id and width (the template, with
#    zero padding: Fast CDR leaves its padding uninitialised), then the data, then is_dense.
_HEAD = len(cdr.ENCAPSULATION_LE) + cdr.STAMP.size


@functools.lru_cache(maxsize=16)
def _wire_template(ns: int, frame_id: str) -> bytes:
    """The serialized bytes between header.stamp and the data of a stack-layout cloud of ``ns`` points
    (written with :mod:`boom_ros.cdr`'s writer; alignment relative to the byte after the encapsulation)."""
    w = cdr.Writer()
    w.stamp(0.0)
    w.string(frame_id)
    w.u32(1)                                 # height
    w.u32(ns)                                # width
    w.u32(len(FIELDS))
    for i, name in enumerate(FIELDS):        # PointField: name, offset, datatype (uint8), count
        w.string(name)
        w.u32(8 * i)
        w.body.append(PointField.FLOAT64)
        w.u32(1)
    w.body.append(0)                         # is_bigendian
    w.u32(POINT_STEP)
    w.u32(POINT_STEP * ns)                   # row_step
    w.u32(POINT_STEP * ns)                   # data: sequence<uint8> length
    return w.bytes()[_HEAD:]


def proximity_bytes(stamp: float, points, distances: SensorDistances, frame_id: str = FRAME_ID) -> bytes:
    """:func:`proximity_to_msg` serialized (for a raw publish; what rclpy's ``serialize_message`` of
    that message gives, padding zeroed), the same checks."""
    header_stamp, cols = _wire_table(stamp, points, distances)
    return b''.join((cdr.ENCAPSULATION_LE, cdr.STAMP.pack(header_stamp.sec, header_stamp.nanosec),
                     _wire_template(cols.shape[0], frame_id), cols.tobytes(), b'\x01'))


def proximity_from_bytes(data: bytes, n_sensors: int, frame_id: str = FRAME_ID) -> ProximityReading:
    """:func:`proximity_from_msg` of a serialized PointCloud2: read directly when everything but the
    stamp, the data and is_dense is byte for byte the stack's own layout of ``n_sensors`` points, else
    through rclpy's deserializer (a foreign layout, another padding); the same values, the same checks
    and :class:`ProximityMsgError` either way."""
    template = _wire_template(n_sensors, frame_id)
    end = _HEAD + len(template)
    if (cdr.is_payload_of(data, end + POINT_STEP * n_sensors + 1) and data[:4] == cdr.ENCAPSULATION_LE
            and data[_HEAD:end] == template):
        sec, nsec = cdr.STAMP.unpack_from(data, 4)
        table = np.frombuffer(data, '<f8', n_sensors * len(FIELDS), end).reshape(n_sensors, len(FIELDS))
        return _reading(sec + 1e-9 * nsec, table.astype(float))
    return proximity_from_msg(cdr.deserialize(data, PointCloud2, ProximityMsgError), n_sensors, frame_id)


def _layout(msg: PointCloud2) -> np.dtype:
    """Structured dtype of one point, from the message's field list (validated)."""
    by_name = {}
    for f in msg.fields:
        if f.name in by_name:
            raise ProximityMsgError(f'fields: duplicate field {f.name!r}')
        by_name[f.name] = f
    missing = [n for n in FIELDS if n not in by_name]
    if missing:
        raise ProximityMsgError(f'fields: missing {missing}; expected {list(FIELDS)}, '
                                f'got {[f.name for f in msg.fields]}')
    for n in FIELDS:
        f = by_name[n]
        if f.datatype != PointField.FLOAT64 or f.count != 1:
            raise ProximityMsgError(f'fields[{n}]: expected FLOAT64 (datatype {PointField.FLOAT64}) '
                                    f'count 1, got datatype {f.datatype} count {f.count}')
        if f.offset + 8 > msg.point_step:
            raise ProximityMsgError(f'fields[{n}]: offset {f.offset} does not fit point_step '
                                    f'{msg.point_step}')
    endian = '>' if msg.is_bigendian else '<'
    return np.dtype({'names': list(FIELDS), 'formats': [endian + 'f8'] * len(FIELDS),
                     'offsets': [by_name[n].offset for n in FIELDS], 'itemsize': msg.point_step})


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def proximity_from_msg(msg: PointCloud2, n_sensors: int | None = None,
                       frame_id: str = FRAME_ID) -> ProximityReading:
    """Decode and validate a /proximity message.

    Checks: ``header.frame_id == frame_id``; the nine fields present as FLOAT64 count 1;
    ``height == 1``; ``width`` == ``n_sensors`` (when given); ``row_step`` and ``len(data)``
    consistent with ``point_step * width``; every value finite; ``id`` a permutation of
    0..ns-1 (rows are returned sorted by it); ``flags`` integral bitmasks of 1|2|4.

    :raises ProximityMsgError: naming the field, sensor and value.
    """
    if msg.header.frame_id != frame_id:
        raise ProximityMsgError(f'header.frame_id: expected {frame_id!r}, got {msg.header.frame_id!r}')
    layout = _layout(msg)
    if msg.height != 1:
        raise ProximityMsgError(f'height: expected 1 (unordered cloud), got {msg.height}')
    ns = int(msg.width)
    if n_sensors is not None and ns != n_sensors:
        raise ProximityMsgError(f'width: expected {n_sensors} points (one per sensor), got {ns}')
    if msg.row_step != msg.point_step * ns:
        raise ProximityMsgError(f'row_step: expected point_step * width = {msg.point_step * ns}, '
                                f'got {msg.row_step}')
    data = bytes(msg.data)
    if len(data) != msg.row_step:
        raise ProximityMsgError(f'data: expected {msg.row_step} bytes, got {len(data)}')
    rec = np.frombuffer(data, dtype=layout, count=ns)
    table = np.stack([rec[n].astype(float) for n in FIELDS], axis=1) if ns else np.zeros((0, 9))
    return _reading(stamp_to_sec(msg.header.stamp), table)


def _reading(stamp: float, table: np.ndarray) -> ProximityReading:
    """The checked :class:`ProximityReading` of a decoded (ns, 9) table in :data:`FIELDS` order."""
    ns = table.shape[0]
    bad = ~np.isfinite(table)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise ProximityMsgError(f'{FIELDS[j]}[point {int(i)}]: must be finite, got {float(table[i, j])!r}')
    ids = table[:, 7]
    if not np.array_equal(ids, np.arange(ns)):          # the stack's own order needs no sorting
        if (ids != np.round(ids)).any() or not np.array_equal(np.sort(ids), np.arange(ns)):
            raise ProximityMsgError(f'id: expected each sensor index 0..{ns - 1} exactly once, '
                                    f'got {ids.tolist()}')
        table = table[np.argsort(ids, kind='stable')]
    flags = table[:, 8]
    bad = (flags != np.round(flags)) | (flags < 0) | (flags > _ALL_FLAGS)
    if bad.any():
        i = int(np.argmax(bad))
        raise ProximityMsgError(f'flags[sensor {i}]: {float(flags[i])!r} is not an integral bitmask of 1|2|4')
    return ProximityReading(
        stamp=stamp,
        sensor_id=_readonly(np.arange(ns)),
        points=_readonly(table[:, 0:3]),
        vector=_readonly(table[:, 3:6]),
        distance=_readonly(table[:, 6]),
        flags=_readonly(flags.astype(int)),
    )
