"""Direct CDR (de)serialization of the two high-rate messages: /joint_states and /drive/command.

rclpy converts every message between C and Python objects field by field (~40-60 us for a
JointState or a one-point JointTrajectory each way); the stack sends ~750 of them per second. This
module reads and writes their serialized form (what ``rclpy.serialization`` produces and raw
publishers / subscriptions carry) with numpy: XCDR1 little endian (encapsulation ``00 01 00 00``),
every primitive aligned to its size relative to the byte after the 4-byte encapsulation header,
strings as uint32 length (including the NUL) + bytes + NUL, sequences as uint32 count + elements.

Only the layouts this stack publishes take the fast path: the decoders return None for anything
else (big endian, names in another order, a sequence of another length, a non-finite value, a
truncated buffer), and the caller falls back to rclpy's deserializer and the validating converters
of :mod:`boom_ros.joint_msgs`, which give the detailed reason. tests/test_cdr.py checks both
directions byte for byte against rclpy's serializer.
"""
from __future__ import annotations

import math
import struct

import numpy as np

ENCAPSULATION_LE = b'\x00\x01\x00\x00'
_U32 = struct.Struct('<I')
STAMP = struct.Struct('<iI')


def _pad(n: int, align: int) -> int:
    """Padding bytes that align body offset ``n`` to ``align``."""
    return (-n) % align


def is_payload_of(data: bytes, n: int) -> bool:
    """Whether ``data`` is a serialized message of ``n`` bytes as it arrives: exactly ``n`` (rclpy's
    serializer) or padded to a multiple of 4 (``n + _pad(n, 4)``: Fast DDS pads the payload it
    sends, so a 1397-byte /proximity arrives as 1400 bytes)."""
    return len(data) == n or len(data) == n + _pad(n, 4)


def time_parts(t: float) -> tuple[int, int]:
    """``builtin_interfaces/Time`` or ``Duration`` (sec, nanosec) of ``t`` [s] (finite):
    ``sec = floor(t)``, ``nanosec = round((t - sec) 1e9)`` carried into ``sec`` at 1e9, so
    ``0 <= nanosec < 1e9``."""
    sec = math.floor(t)
    nsec = round((t - sec) * 1e9)
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    return int(sec), int(nsec)


def string_sequence(names) -> bytes:
    """CDR body bytes of a ``sequence<string>`` starting at a 4-aligned offset (ends 4-unaligned at most)."""
    out = bytearray(_U32.pack(len(names)))
    for name in names:
        out += b'\x00' * _pad(len(out), 4)
        raw = name.encode('utf-8') + b'\x00'
        out += _U32.pack(len(raw)) + raw
    return bytes(out)


class Writer:
    def __init__(self):
        self.body = bytearray()

    def align(self, n: int) -> None:
        self.body += b'\x00' * _pad(len(self.body), n)

    def stamp(self, t: float) -> None:
        self.body += STAMP.pack(*time_parts(t))

    def string(self, text: str) -> None:
        """A CDR string: uint32 length (with the NUL), the UTF-8 bytes, NUL."""
        raw = text.encode('utf-8') + b'\x00'
        self.u32(len(raw))
        self.body += raw

    def raw4(self, blob: bytes) -> None:
        """Bytes that start 4-aligned (a string, a string sequence)."""
        self.align(4)
        self.body += blob

    def doubles(self, values: np.ndarray) -> None:
        self.align(4)
        self.body += _U32.pack(len(values))
        if len(values):
            self.align(8)
            self.body += np.ascontiguousarray(values, dtype='<f8').tobytes()

    def u32(self, v: int) -> None:
        self.align(4)
        self.body += _U32.pack(v)

    def bytes(self) -> bytes:
        return ENCAPSULATION_LE + bytes(self.body)


_EMPTY_STRING = _U32.pack(1) + b'\x00'


def deserialize(data: bytes, msg_type, error: type[ValueError]):
    """``rclpy.serialization.deserialize_message``, its RMWError for bytes that are no serialized
    ``msg_type`` (truncated, garbage: a raw publisher may send any bytes) raised as ``error`` (the
    caller's malformed-message error), which every consumer counts and refuses like any other
    malformed message instead of ending the node."""
    from rclpy.serialization import deserialize_message
    try:
        return deserialize_message(data, msg_type)
    except RuntimeError as exc:
        raise error(f'not a serialized {msg_type.__name__} ({len(data)} bytes): '
                    f'{str(exc).split(",")[0]}') from None


def encode_joint_state(stamp: float, q: np.ndarray, qd: np.ndarray, names_blob: bytes,
                       effort: np.ndarray | None = None) -> bytes:
    """Serialized ``sensor_msgs/JointState``: header (``stamp`` [s], frame_id ''), names
    (``names_blob`` = :func:`string_sequence`), position ``q``, velocity ``qd``, ``effort`` (None: empty)."""
    w = Writer()
    w.stamp(stamp)
    w.raw4(_EMPTY_STRING)
    w.raw4(names_blob)
    w.doubles(q)
    w.doubles(qd)
    w.doubles(np.zeros(0) if effort is None else effort)
    return w.bytes()


def encode_command(stamp: float, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, names_blob: bytes,
                   effort: np.ndarray | None = None) -> bytes:
    """Serialized one-point ``trajectory_msgs/JointTrajectory``: header (``stamp``, frame_id ''),
    joint_names (``names_blob``), one point (positions, velocities, accelerations, ``effort`` (None:
    empty), time_from_start 0)."""
    w = Writer()
    w.stamp(stamp)
    w.raw4(_EMPTY_STRING)
    w.raw4(names_blob)
    w.u32(1)
    w.doubles(q)
    w.doubles(qd)
    w.doubles(qdd)
    w.doubles(np.zeros(0) if effort is None else effort)
    w.align(4)
    w.body += STAMP.pack(0, 0)
    return w.bytes()


class CommandEncoder:
    """:func:`encode_command` for one ``names_blob`` and ``n`` joints, from pieces cut once: with
    the names fixed every offset and padding byte is too, so an encoding is the stamp written into
    the head and the arrays' bytes joined with the fixed bytes between them (the same bytes as
    :func:`encode_command`; ~3x fewer Python operations)."""

    def __init__(self, names_blob: bytes, n: int):
        self._pieces = {}
        for k in (3, 4):
            marks = [np.arange(n) + 1000.0 * (i + 1) + 0.25 for i in range(k)]
            data = encode_command(0.0, *marks[:3], names_blob, marks[3] if k == 4 else None)
            pieces, pos = [], 0
            for m in marks:
                raw = m.astype('<f8').tobytes()
                at = data.index(raw, pos)
                pieces.append(data[pos:at])
                pos = at + len(raw)
            pieces.append(data[pos:])
            self._pieces[k] = pieces

    def encode(self, stamp: float, arrays) -> bytes:
        """``arrays``: (q, qd, qdd) or (q, qd, qdd, effort), each (n,) float64 (checked by the caller)."""
        pieces = self._pieces[len(arrays)]
        head = bytearray(pieces[0])
        STAMP.pack_into(head, 4, *time_parts(stamp))
        out = [head]
        for a, piece in zip(arrays, pieces[1:], strict=True):
            out.append(a.astype('<f8', copy=False).tobytes())
            out.append(piece)
        return b''.join(out)


class Reader:
    def __init__(self, data: bytes):
        self.data = data
        self.pos = 4       # body offset 0

    def align(self, n: int) -> None:
        self.pos += _pad(self.pos - 4, n)

    def u32(self) -> int:
        self.align(4)
        v = _U32.unpack_from(self.data, self.pos)[0]
        self.pos += 4
        return v

    def stamp(self) -> float:
        self.align(4)
        sec, nsec = STAMP.unpack_from(self.data, self.pos)
        self.pos += 8
        return sec + 1e-9 * nsec

    def skip_string(self) -> None:
        length = self.u32()
        self.pos += length

    def string(self) -> str:
        """A string (uint32 length including the NUL, UTF-8 bytes, NUL); IndexError when it runs past
        the data, lacks its NUL or has a NUL inside (rclpy cuts such a string at its first NUL: the
        caller falls back to rclpy rather than read it otherwise), UnicodeDecodeError for bytes that
        are no UTF-8."""
        n = self.u32()
        end = self.pos + n
        if n < 1 or end > len(self.data) or self.data[end - 1] != 0 or self.data.find(0, self.pos, end - 1) != -1:
            raise IndexError('string beyond the data, without its NUL or with a NUL inside')
        text = self.data[self.pos:end - 1].decode('utf-8')
        self.pos = end
        return text

    def skip(self, count: int, size: int, align: int) -> None:
        """Skip ``count`` elements of ``size`` bytes, aligned to ``align`` when there are any (a
        sequence's elements); IndexError when they run past the data."""
        if count:
            self.align(align)
            self.pos += count * size
            if self.pos > len(self.data):
                raise IndexError('sequence beyond the data')

    def expect_strings(self, names: tuple[bytes, ...]) -> bool:
        """A ``sequence<string>`` equal to ``names`` (each encoded with its NUL); padding is not compared
        (Fast CDR leaves it uninitialised)."""
        if self.u32() != len(names):
            return False
        data = self.data
        for raw in names:
            if self.u32() != len(raw):
                return False
            end = self.pos + len(raw)
            if data[self.pos:end] != raw:
                return False
            self.pos = end
        return True

    def doubles(self, n: int) -> np.ndarray | None:
        """``n`` finite doubles (None: another count or a non-finite value)."""
        if self.u32() != n:
            return None
        self.align(8)
        end = self.pos + 8 * n
        if end > len(self.data):
            return None
        arr = np.frombuffer(self.data, '<f8', n, self.pos)
        self.pos = end
        return arr.copy() if np.isfinite(arr).all() else None


def reader(data: bytes) -> Reader | None:
    return Reader(data) if data[:4] == ENCAPSULATION_LE else None


def encoded_names(names) -> tuple[bytes, ...]:
    """``names`` as the decoders compare them (UTF-8 with the terminating NUL)."""
    return tuple(n.encode('utf-8') + b'\x00' for n in names)


def decode_joint_state(data: bytes, names: tuple[bytes, ...], n: int):
    """(stamp [s], q, qd) of a serialized JointState whose names are exactly ``names``
    (:func:`encoded_names`) and whose
    position and velocity hold ``n`` finite values each; None otherwise (use the full decoder)."""
    try:
        r = reader(data)
        if r is None:
            return None
        stamp = r.stamp()
        r.skip_string()
        if not r.expect_strings(names):
            return None
        q = r.doubles(n)
        qd = r.doubles(n) if q is not None else None
        return None if qd is None else (stamp, q, qd)
    except struct.error:
        return None


def decode_command(data: bytes, names: tuple[bytes, ...], n: int):
    """(stamp [s], q, qd, qdd, effort) of a serialized one-point JointTrajectory with exactly ``names``,
    ``n`` finite values in positions, velocities and accelerations and an effort that is empty (None)
    or ``n`` finite values; None otherwise."""
    try:
        r = reader(data)
        if r is None:
            return None
        stamp = r.stamp()
        r.skip_string()
        if not r.expect_strings(names) or r.u32() != 1:
            return None
        q = r.doubles(n)
        qd = r.doubles(n) if q is not None else None
        qdd = r.doubles(n) if qd is not None else None
        if qdd is None:
            return None
        pos = r.pos
        if r.u32() == 0:
            return stamp, q, qd, qdd, None
        r.pos = pos
        effort = r.doubles(n)
        return None if effort is None else (stamp, q, qd, qdd, effort)
    except struct.error:
        return None
