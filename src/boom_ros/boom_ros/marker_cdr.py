"""Direct CDR of MarkerArrays: writing the stack's own /visualization, reading /obstacles.

rclpy builds a ``Marker`` field by field through Python property setters and converts it field by
field again on publish: the proximity node's 17 markers cost 2.3-2.8 ms per array that way (ten a
second), the controller's 1.0-1.6 ms (every 50th tick at 500 Hz). :class:`MarkerArrayWriter` writes the
serialized form (what a raw publisher sends) from plain numbers and numpy arrays, in the layout of
:mod:`boom_ros.cdr` (XCDR1 little endian, alignment relative to the byte after the encapsulation).

Only the fields the stack sets are parameters (header, ns, id, type, action, pose, scale, colour,
lifetime, points, per-point colours); the rest are written empty (no texture, no uv coordinates, no
text, no mesh), as a default-constructed ``Marker`` has them. tests/test_marker_cdr.py checks that
rclpy deserializes the bytes to the message built field by field with rclpy.

:func:`read_marker_array` is the reverse for the fields an obstacle needs (``header.frame_id``,
``ns``, ``id``, ``type``, ``action``, ``pose``, ``scale``, ``text``: what
:func:`boom_ros.obstacle_msgs.apply_marker_array` reads), skipping the rest (points, colours, texture,
uv coordinates, mesh) without converting it: rclpy builds ~15 Python message objects per marker
(a one-sphere array: ~130 us against ~21 us here, ``benchmarks/bench_messages.py``). It returns
None for any layout it does not read exactly (big endian, truncated, trailing bytes beyond the
4-byte padding, invalid UTF-8): the caller then uses rclpy's deserializer. tests/test_marker_cdr.py
checks it against rclpy on generated arrays.
"""
from __future__ import annotations

import struct
from typing import NamedTuple

import numpy as np

from boom_ros import cdr

ARROW = 0            # visualization_msgs/Marker constants
LINE_STRIP = 4
SPHERE_LIST = 7
ADD = 0
DELETE = 2

_IDS = struct.Struct('<iii')             # id, type, action
_POSE = struct.Struct('<7d')             # pose.position, pose.orientation (x, y, z, w)
_SCALE = struct.Struct('<3d')
_COLOUR = struct.Struct('<4f')           # r, g, b, a
_U32 = struct.Struct('<I')
_IDENTITY = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)


def _tail() -> bytes:
    """The empty fields after ``colors`` (texture_resource, texture, uv_coordinates, text,
    mesh_resource, mesh_file, mesh_use_embedded_materials), starting at a 4-aligned offset: only
    4-byte items, so the bytes do not depend on where they start."""
    w = cdr.Writer()
    w.string('')                 # texture_resource
    w.u32(0)                     # texture.header.stamp
    w.u32(0)
    w.string('')                 # texture.header.frame_id
    w.string('')                 # texture.format
    w.u32(0)                     # texture.data
    w.u32(0)                     # uv_coordinates
    w.string('')                 # text
    w.string('')                 # mesh_resource
    w.string('')                 # mesh_file.filename
    w.u32(0)                     # mesh_file.data
    w.body.append(0)             # mesh_use_embedded_materials
    return bytes(w.body)


_TAIL = _tail()


def _sequence(w: cdr.Writer, rows, dtype: str, width: int) -> None:
    """A sequence of ``width``-number structs (Point: 3 float64, ColorRGBA: 4 float32): uint32 count,
    then the rows, aligned to the element size. ``rows`` must be (n, width): anything else raises
    ValueError (a (n, 6) array is not 2 n points)."""
    w.align(4)
    if rows is None or len(rows) == 0:
        w.body += _U32.pack(0)
        return
    table = np.ascontiguousarray(rows, dtype=dtype)
    if table.shape != (len(rows), width):
        raise ValueError(f'expected ({len(rows)}, {width}) rows, got shape {table.shape}')
    w.body += _U32.pack(table.shape[0])
    w.align(table.itemsize)
    w.body += table.tobytes()


class MarkerArrayWriter:
    """A serialized ``visualization_msgs/MarkerArray``, one :meth:`add` per marker; every marker
    shares the header (``stamp``: a ``builtin_interfaces/Time``-like object with ``sec`` and
    ``nanosec``; ``frame_id``) and the ``lifetime`` [s]."""

    def __init__(self, stamp, frame_id: str, lifetime: float = 0.0):
        self._w = cdr.Writer()
        self._w.u32(0)                                    # the marker count, set by bytes()
        self._count = 0
        head = cdr.Writer()
        head.body += cdr.STAMP.pack(int(stamp.sec), int(stamp.nanosec))
        head.string(frame_id)
        self._header = bytes(head.body)                  # 4-byte items only: position independent
        self._lifetime = cdr.STAMP.pack(*cdr.time_parts(lifetime)) + b'\x00'   # + frame_locked

    def add(self, ns: str, mid: int, kind: int = ARROW, action: int = ADD,
            pose: tuple = _IDENTITY, scale: tuple = (0.0, 0.0, 0.0), colour: tuple = (0.0, 0.0, 0.0, 0.0),
            points: np.ndarray | None = None, colours: np.ndarray | None = None) -> None:
        """One marker. ``pose`` (x, y, z, qx, qy, qz, qw) [m], ``scale`` (3,) [m], ``colour`` (r, g, b,
        a) in 0..1; ``points`` (n, 3) [m] and ``colours`` (m, 4) optional (arrays or sequences of rows).
        Values are written as given: the caller keeps them finite (a Marker with NaN draws nothing
        useful). A pose, scale or colour of another length raises ``struct.error``, points or colours
        of another shape ``ValueError``."""
        w = self._w
        w.align(4)
        body = w.body
        body += self._header
        w.string(ns)
        w.align(4)
        body += _IDS.pack(mid, kind, action)
        w.align(8)
        body += _POSE.pack(*pose)
        body += _SCALE.pack(*scale)
        body += _COLOUR.pack(*colour)
        body += self._lifetime
        _sequence(w, points, '<f8', 3)
        _sequence(w, colours, '<f4', 4)
        w.align(4)
        body += _TAIL
        self._count += 1

    def __len__(self) -> int:
        return self._count

    def bytes(self) -> bytes:
        """The serialized MarkerArray (encapsulation + body) of the markers added so far."""
        _U32.pack_into(self._w.body, 0, self._count)
        return self._w.bytes()


class Xyz(NamedTuple):
    """``geometry_msgs/Point`` or ``Vector3`` as read (floats)."""
    x: float
    y: float
    z: float


class Quat(NamedTuple):
    x: float
    y: float
    z: float
    w: float


class PoseView(NamedTuple):
    position: Xyz
    orientation: Quat


class HeaderView(NamedTuple):
    sec: int
    nanosec: int
    frame_id: str


class MarkerView(NamedTuple):
    """The fields of a ``visualization_msgs/Marker`` that an obstacle needs, under the message's names."""
    header: HeaderView
    ns: str
    id: int
    type: int
    action: int
    pose: PoseView
    scale: Xyz
    text: str


class MarkerArrayView(NamedTuple):
    markers: list[MarkerView]


_POSE_SCALE = struct.Struct('<10d')      # pose (x y z qx qy qz qw), scale (x y z)


def _read_marker(c: cdr.Reader) -> MarkerView:
    c.align(4)
    sec, nanosec = cdr.STAMP.unpack_from(c.data, c.pos)
    c.pos += 8
    frame_id = c.string()
    ns = c.string()
    c.align(4)
    mid, kind, action = _IDS.unpack_from(c.data, c.pos)
    c.pos += 12
    c.align(8)
    x, y, z, qx, qy, qz, qw, sx, sy, sz = _POSE_SCALE.unpack_from(c.data, c.pos)
    c.pos += 80 + 16 + 8 + 1            # pose, scale; colour (4 float32); lifetime; frame_locked
    c.skip(c.u32(), 24, 8)              # points
    c.skip(c.u32(), 16, 4)              # colors
    c.skip_string()                     # texture_resource
    c.align(4)
    c.pos += 8                          # texture.header.stamp
    c.skip_string()                     # texture.header.frame_id
    c.skip_string()                     # texture.format
    c.skip(c.u32(), 1, 1)               # texture.data
    c.skip(c.u32(), 8, 4)               # uv_coordinates
    text = c.string()
    c.skip_string()                     # mesh_resource
    c.skip_string()                     # mesh_file.filename
    c.skip(c.u32(), 1, 1)               # mesh_file.data
    c.pos += 1                          # mesh_use_embedded_materials
    return MarkerView(HeaderView(sec, nanosec, frame_id), ns, mid, kind, action,
                      PoseView(Xyz(x, y, z), Quat(qx, qy, qz, qw)), Xyz(sx, sy, sz), text)


def read_marker_array(data: bytes) -> MarkerArrayView | None:
    """The obstacle fields of every marker of a serialized ``visualization_msgs/MarkerArray`` (module
    docstring), or None when ``data`` is not exactly such an array in XCDR1 little endian (then
    rclpy's deserializer decides). Never raises."""
    c = cdr.reader(data)
    if c is None:
        return None
    try:
        count = c.u32()
        if count > len(data) // 64:      # a marker takes >= 200 bytes: a corrupt count
            return None
        markers = [_read_marker(c) for _ in range(count)]
    except (struct.error, IndexError, UnicodeDecodeError):
        return None
    return MarkerArrayView(markers) if len(data) - 3 <= c.pos <= len(data) else None
