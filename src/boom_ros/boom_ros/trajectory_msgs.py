"""TCP trajectory samples <-> ``trajectory_msgs/MultiDOFJointTrajectory`` (the /tcp/trajectory topic).

Convention (docs/interfaces.md): ``joint_names = ['tcp']``, ``header.frame_id = "world"``,
``header.stamp`` = trajectory start time t0 [s]; point k carries, all in "world":

===================  ===============================  ==============
field                meaning                          units
===================  ===============================  ==============
transforms[0]        TCP pose: translation, rotation  m, unit quat (x, y, z, w)
velocities[0]        twist: linear, angular           m/s, rad/s
accelerations[0]     linear, angular                  m/s^2, rad/s^2
time_from_start      t_k - t0, strictly increasing    s (ns resolution)
===================  ===============================  ==============

This is the vector :math:`\\hat w_{tcp} = [w, \\dot w, \\ddot w]` of paper Fig. 9 at the
sample times. :class:`TcpPoints` is the array view of one message (the data on the wire,
nothing interpolated); :func:`points_to_msg` / :func:`points_from_msg` round-trip it exactly
(times to the nanosecond). :func:`trajectory_to_msg` / :func:`trajectory_from_msg` do the same
for :class:`boom_core.planning.tcp_trajectory.TcpTrajectory` (the same samples; the controller samples it
between the points). Decoding validates joint names, frame, counts, finiteness,
unit quaternions and increasing times and raises :class:`TrajectoryMsgError` naming the
field, point index and value; nothing non-finite is ever encoded.

:func:`trajectory_bytes` / :func:`trajectory_from_bytes` are the same two conversions on the serialized
message (what the planner publishes and the controller's raw subscription receives): rclpy builds
and serializes ~400 nested point objects in ~50 ms and deserializes them in ~15 ms, enough to use up
a good part of the planner's 0.2 s ``lead_time`` on a loaded machine; the stack's own layout (frame
"world", joint "tcp", one transform and twist per point) is written and read with numpy structured
arrays instead, anything else goes through rclpy's deserializer and :func:`points_from_msg` (the
same checks and messages either way).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from boom_core.planning.tcp_trajectory import TcpTrajectory
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Transform, Twist
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from boom_ros import cdr
from boom_ros.joint_msgs import JointMsgError, sec_to_stamp, stamp_to_sec

FRAME_ID = 'world'
JOINT_NAMES_TCP = ('tcp',)
#: Largest accepted deviation of a quaternion norm from 1 (decoding and encoding).
QUAT_NORM_TOL = 1e-6

_ARRAYS = {'position': 3, 'quaternion': 4, 'velocity': 3, 'angular_velocity': 3,
           'acceleration': 3, 'angular_acceleration': 3}


class TrajectoryMsgError(ValueError):
    """A /tcp/trajectory message (or the data to encode) is malformed; names the field and value."""


@dataclass(frozen=True)
class TcpPoints:
    """Samples of a TCP trajectory, all in "world", n >= 1 points, arrays read-only.

    ``t0`` [s] start time (header.stamp); ``time_from_start`` (n,) [s] strictly increasing, >= 0;
    ``position`` (n,3) [m]; ``quaternion`` (n,4) unit (x, y, z, w); ``velocity`` (n,3) [m/s];
    ``angular_velocity`` (n,3) [rad/s]; ``acceleration`` (n,3) [m/s^2];
    ``angular_acceleration`` (n,3) [rad/s^2]. Validated on construction.
    """

    t0: float
    time_from_start: np.ndarray
    position: np.ndarray
    quaternion: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    acceleration: np.ndarray
    angular_acceleration: np.ndarray

    def __post_init__(self):
        if not (isinstance(self.t0, (int, float)) and math.isfinite(self.t0) and self.t0 >= 0.0):
            raise TrajectoryMsgError(f't0: expected a finite start time >= 0 s, got {self.t0!r}')
        object.__setattr__(self, 't0', float(self.t0))
        t = np.array(self.time_from_start, dtype=float)
        n = t.shape[0] if t.ndim == 1 else -1
        if n < 1:
            raise TrajectoryMsgError(f'time_from_start: expected shape (n >= 1,), got {t.shape}')
        _check_times(t)
        t.setflags(write=False)
        object.__setattr__(self, 'time_from_start', t)
        for name, width in _ARRAYS.items():
            arr = np.array(getattr(self, name), dtype=float)
            if arr.shape != (n, width):
                raise TrajectoryMsgError(f'{name}: expected shape ({n}, {width}), got {arr.shape}')
            bad = ~np.all(np.isfinite(arr), axis=1)
            if bad.any():
                k = int(np.argmax(bad))
                raise TrajectoryMsgError(f'{name}[{k}]: must be finite, got {arr[k].tolist()}')
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        dev = np.abs(np.linalg.norm(self.quaternion, axis=1) - 1.0)
        if dev.max() > QUAT_NORM_TOL:
            k = int(np.argmax(dev))
            raise TrajectoryMsgError(f'quaternion[{k}]: expected a unit quaternion, got '
                                     f'{self.quaternion[k].tolist()} (norm '
                                     f'{float(np.linalg.norm(self.quaternion[k]))!r})')

    @property
    def times(self) -> np.ndarray:
        """Absolute sample times t0 + time_from_start (n,) [s]."""
        return self.t0 + self.time_from_start

    def __len__(self) -> int:
        return int(self.time_from_start.shape[0])


def _check_times(t: np.ndarray) -> None:
    bad = ~np.isfinite(t)
    if bad.any():
        k = int(np.argmax(bad))
        raise TrajectoryMsgError(f'time_from_start[{k}]: must be finite, got {float(t[k])!r}')
    if t[0] < 0.0:
        raise TrajectoryMsgError(f'time_from_start[0]: must be >= 0 s, got {float(t[0])!r}')
    dt = np.diff(t)
    if dt.size and dt.min() <= 0.0:
        k = int(np.argmin(dt)) + 1
        raise TrajectoryMsgError(f'time_from_start[{k}]: times must strictly increase, got '
                                 f'{float(t[k - 1])!r} then {float(t[k])!r} s')


def _stamp_and_times(points: TcpPoints):
    """(header.stamp of ``t0``, time_from_start in whole nanoseconds (n,) int64): times rounded to
    the Duration resolution; rounding that makes two times equal raises :class:`TrajectoryMsgError`."""
    try:
        stamp = sec_to_stamp(points.t0)
    except JointMsgError as exc:
        raise TrajectoryMsgError(f't0: {exc}') from None
    ns = np.rint(points.time_from_start * 1e9).astype(np.int64)
    if np.any(np.diff(ns) <= 0):
        raise TrajectoryMsgError('time_from_start: samples closer than 1 ns collapse in the message')
    return stamp, ns


def _seconds(d: Duration) -> float:
    return d.sec + 1e-9 * d.nanosec


def points_to_msg(points: TcpPoints) -> MultiDOFJointTrajectory:
    """Encode ``points`` (already validated by :class:`TcpPoints`) as a /tcp/trajectory message.

    Times are rounded to the nanosecond (Duration resolution); rounding that would make two
    times equal raises :class:`TrajectoryMsgError`.
    """
    msg = MultiDOFJointTrajectory()
    msg.header.stamp, ns = _stamp_and_times(points)
    msg.header.frame_id = FRAME_ID
    msg.joint_names = list(JOINT_NAMES_TCP)
    durations = [Duration(sec=int(v // 1_000_000_000), nanosec=int(v % 1_000_000_000)) for v in ns.tolist()]
    pts = []
    for k, dur in enumerate(durations):
        p, q = points.position[k].tolist(), points.quaternion[k].tolist()
        tf = Transform()
        tf.translation.x, tf.translation.y, tf.translation.z = p
        tf.rotation.x, tf.rotation.y, tf.rotation.z, tf.rotation.w = q
        vel, acc = Twist(), Twist()
        vel.linear.x, vel.linear.y, vel.linear.z = points.velocity[k].tolist()
        vel.angular.x, vel.angular.y, vel.angular.z = points.angular_velocity[k].tolist()
        acc.linear.x, acc.linear.y, acc.linear.z = points.acceleration[k].tolist()
        acc.angular.x, acc.angular.y, acc.angular.z = points.angular_acceleration[k].tolist()
        pts.append(MultiDOFJointTrajectoryPoint(transforms=[tf], velocities=[vel],
                                                accelerations=[acc], time_from_start=dur))
    msg.points = pts
    return msg


def _vec(v) -> list[float]:
    return [v.x, v.y, v.z]


def points_from_msg(msg: MultiDOFJointTrajectory) -> TcpPoints:
    """Decode and validate a /tcp/trajectory message; raises :class:`TrajectoryMsgError`."""
    if list(msg.joint_names) != list(JOINT_NAMES_TCP):
        raise TrajectoryMsgError(f'joint_names: expected {list(JOINT_NAMES_TCP)}, got {list(msg.joint_names)}')
    if msg.header.frame_id != FRAME_ID:
        raise TrajectoryMsgError(f'header.frame_id: expected {FRAME_ID!r}, got {msg.header.frame_id!r}')
    if len(msg.points) == 0:
        raise TrajectoryMsgError('points: expected at least 1 point, got 0')
    cols = {name: [] for name in _ARRAYS}
    times = []
    for k, pt in enumerate(msg.points):
        for field in ('transforms', 'velocities', 'accelerations'):
            if len(getattr(pt, field)) != 1:
                raise TrajectoryMsgError(f'points[{k}].{field}: expected exactly 1 entry (joint "tcp"), '
                                         f'got {len(getattr(pt, field))}')
        tf, vel, acc = pt.transforms[0], pt.velocities[0], pt.accelerations[0]
        r = tf.rotation
        cols['position'].append(_vec(tf.translation))
        cols['quaternion'].append([r.x, r.y, r.z, r.w])
        cols['velocity'].append(_vec(vel.linear))
        cols['angular_velocity'].append(_vec(vel.angular))
        cols['acceleration'].append(_vec(acc.linear))
        cols['angular_acceleration'].append(_vec(acc.angular))
        times.append(_seconds(pt.time_from_start))
    return TcpPoints(t0=stamp_to_sec(msg.header.stamp), time_from_start=np.array(times),
                     **{name: np.array(v) for name, v in cols.items()})


def _points_of(tr: TcpTrajectory) -> TcpPoints:
    """The samples of ``tr`` as :class:`TcpPoints` (validated)."""
    return TcpPoints(
        t0=tr.t0, time_from_start=tr.times, position=tr.positions, quaternion=tr.quaternions,
        velocity=tr.velocities, angular_velocity=tr.angular_velocities, acceleration=tr.accelerations,
        angular_acceleration=tr.angular_accelerations)


def trajectory_to_msg(trajectory: TcpTrajectory) -> MultiDOFJointTrajectory:
    """Encode the samples of a :class:`TcpTrajectory` (t0 = header.stamp); validates like :class:`TcpPoints`."""
    return points_to_msg(_points_of(trajectory))


def trajectory_from_msg(msg: MultiDOFJointTrajectory) -> TcpTrajectory:
    """Decode and validate a /tcp/trajectory message into a :class:`TcpTrajectory`.

    The first point must have ``time_from_start = 0`` (the trajectory starts at header.stamp).
    Raises :class:`TrajectoryMsgError` naming the field.
    """
    return _trajectory(points_from_msg(msg))


def _trajectory(pts: TcpPoints) -> TcpTrajectory:
    if pts.time_from_start[0] != 0.0:
        raise TrajectoryMsgError(f'time_from_start[0]: expected 0 (start at header.stamp), got '
                                 f'{float(pts.time_from_start[0])!r} s')
    try:
        return TcpTrajectory(
            t0=pts.t0, times=pts.time_from_start, positions=pts.position, quaternions=pts.quaternion,
            velocities=pts.velocity, accelerations=pts.acceleration,
            angular_velocities=pts.angular_velocity, angular_accelerations=pts.angular_acceleration)
    except ValueError as exc:
        raise TrajectoryMsgError(str(exc)) from None


# -- serialized form (module docstring) ------------------------------------------------------------
# One point of the stack's layout: transforms (count 1, Transform = 7 doubles), velocities (count 1,
# Twist = 6 doubles), accelerations (the same), time_from_start (int32 sec, uint32 nanosec). The
# points sequence begins at body offset 36 (stamp, "world", ["tcp"], count): the first point's
# doubles are 8-aligned right after its count, every later point starts 8-aligned and pads 4 bytes
# after each count.
_FIRST = np.dtype([('c1', '<u4'), ('tf', '<f8', 7), ('c2', '<u4'), ('p2', '<u4'), ('vel', '<f8', 6),
                   ('c3', '<u4'), ('p3', '<u4'), ('acc', '<f8', 6), ('sec', '<i4'), ('nsec', '<u4')])
_NEXT = np.dtype([('c1', '<u4'), ('p1', '<u4'), ('tf', '<f8', 7), ('c2', '<u4'), ('p2', '<u4'),
                  ('vel', '<f8', 6), ('c3', '<u4'), ('p3', '<u4'), ('acc', '<f8', 6), ('sec', '<i4'),
                  ('nsec', '<u4')])


def _header_parts() -> tuple[bytes, bytes, bytes]:
    """(frame_id string, padding, joint_names sequence) as they follow the stamp."""
    w = cdr.Writer()
    w.string(FRAME_ID)
    frame = bytes(w.body)
    w.align(4)
    return frame, bytes(w.body[len(frame):]), cdr.string_sequence(JOINT_NAMES_TCP)


_FRAME, _PAD, _NAMES = _header_parts()
_HEADER = _FRAME + _PAD + _NAMES
_NAMES_AT = 4 + 8 + len(_FRAME) + len(_PAD)     # after encapsulation, stamp, frame_id, padding
_POINTS_AT = _NAMES_AT + len(_NAMES)            # the points count (then 4-aligned: no padding)
assert (_POINTS_AT - 4) % 4 == 0 and (_POINTS_AT - 4 + 8) % 8 == 0, \
    'the first point layout assumes 8-aligned doubles after its count'


def points_bytes(points: TcpPoints) -> bytes:
    """The serialized /tcp/trajectory message of ``points`` (what rclpy's serializer makes of
    :func:`points_to_msg`, padding zero); the same rounding and the same error for collapsing times."""
    stamp, ns = _stamp_and_times(points)
    n = len(points)
    first, rest = np.zeros(1, _FIRST), np.zeros(n - 1, _NEXT)
    tf = np.hstack((points.position, points.quaternion))
    vel = np.hstack((points.velocity, points.angular_velocity))
    acc = np.hstack((points.acceleration, points.angular_acceleration))
    for table, rows in ((first, slice(0, 1)), (rest, slice(1, n))):
        table['c1'] = table['c2'] = table['c3'] = 1
        table['tf'], table['vel'], table['acc'] = tf[rows], vel[rows], acc[rows]
        table['sec'], table['nsec'] = ns[rows] // 1_000_000_000, ns[rows] % 1_000_000_000
    return b''.join((cdr.ENCAPSULATION_LE, cdr.STAMP.pack(stamp.sec, stamp.nanosec), _HEADER,
                     n.to_bytes(4, 'little'), first.tobytes(), rest.tobytes()))


def trajectory_bytes(trajectory: TcpTrajectory) -> bytes:
    """:func:`trajectory_to_msg`, serialized (:func:`points_bytes`)."""
    return points_bytes(_points_of(trajectory))


def _direct_points(data: bytes) -> TcpPoints | None:
    """The points of a serialized message in the stack's own layout, None for any other (or a count
    per point other than 1: the validating path names it)."""
    # padding is not compared (Fast CDR leaves it uninitialised)
    if (data[:4] != cdr.ENCAPSULATION_LE or data[12:12 + len(_FRAME)] != _FRAME
            or data[_NAMES_AT:_POINTS_AT] != _NAMES or len(data) < _POINTS_AT + 4):
        return None
    n = int.from_bytes(data[_POINTS_AT:_POINTS_AT + 4], 'little')
    if n < 1 or len(data) != _POINTS_AT + 4 + _FIRST.itemsize + (n - 1) * _NEXT.itemsize:
        return None
    first = np.frombuffer(data, _FIRST, 1, _POINTS_AT + 4)
    rest = np.frombuffer(data, _NEXT, n - 1, _POINTS_AT + 4 + _FIRST.itemsize)
    if any(first[c][0] != 1 or np.any(rest[c] != 1) for c in ('c1', 'c2', 'c3')):
        return None
    tf, vel, acc, secs, nsecs = (np.concatenate((first[f], rest[f])) for f in ('tf', 'vel', 'acc', 'sec', 'nsec'))
    sec, nsec = cdr.STAMP.unpack_from(data, 4)
    times = secs.astype(float) + 1e-9 * nsecs
    return TcpPoints(t0=sec + 1e-9 * nsec, time_from_start=times, position=tf[:, :3], quaternion=tf[:, 3:],
                     velocity=vel[:, :3], angular_velocity=vel[:, 3:], acceleration=acc[:, :3],
                     angular_acceleration=acc[:, 3:])


def points_from_bytes(data: bytes) -> TcpPoints:
    """:func:`points_from_msg` of a serialized message: directly for the stack's own layout, else
    through rclpy's deserializer; the same values and :class:`TrajectoryMsgError` either way."""
    points = _direct_points(data)
    if points is not None:
        return points
    return points_from_msg(cdr.deserialize(data, MultiDOFJointTrajectory, TrajectoryMsgError))


def trajectory_from_bytes(data: bytes) -> TcpTrajectory:
    """:func:`trajectory_from_msg` of a serialized message (:func:`points_from_bytes`)."""
    return _trajectory(points_from_bytes(data))
