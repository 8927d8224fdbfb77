"""``sensor_msgs/JointState`` and ``trajectory_msgs/JointTrajectory`` <-> arrays.

Conventions (docs/interfaces.md): 12 coordinates named ``JOINT_NAMES`` (paper
eq. 1 order), SI units (m, rad, per s, per s^2); ``header.stamp`` is the
time of the sample. Incoming messages may list the joints in any order:
they are reordered by name. Parsing validates names (exactly the expected
set, no duplicates), lengths and finiteness, and raises
:class:`JointMsgError` whose message names the bad field and value; node
callbacks catch it, count and report (never publish or integrate it).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from boom_core.robot.model import JOINT_NAMES
from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from boom_ros import cdr


class JointMsgError(ValueError):
    """A joint message is malformed; the message names the field and value."""


@dataclass(frozen=True)
class JointSample:
    """Arrays of one joint message in ``names`` order, shape (n,) each.

    ``stamp`` [s] from ``header.stamp``; ``qd``/``qdd`` are zeros when the
    message left them empty (see the parsing functions); ``effort`` [N | N m] None when empty.
    """

    stamp: float
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    effort: np.ndarray | None = None


def stamp_to_sec(stamp: Time) -> float:
    """``builtin_interfaces/Time`` -> seconds [s]."""
    return stamp.sec + 1e-9 * stamp.nanosec


def _check_stamp(t: float) -> None:
    if not math.isfinite(t) or t < 0.0:
        raise JointMsgError(f'stamp: must be finite and >= 0, got {t!r} s')


def sec_to_stamp(t: float) -> Time:
    """Seconds [s] (finite, >= 0) -> ``builtin_interfaces/Time``."""
    _check_stamp(t)
    sec, nsec = cdr.time_parts(t)
    return Time(sec=sec, nanosec=nsec)


def _order(names: Sequence[str], expected: Sequence[str], field: str) -> np.ndarray:
    """Index array ``idx`` with ``msg_values[idx]`` in ``expected`` order."""
    names = list(names)
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise JointMsgError(f'{field}: duplicate joint name(s) {dup}')
    if set(names) != set(expected):
        missing = [n for n in expected if n not in names]
        unknown = [n for n in names if n not in expected]
        raise JointMsgError(f'{field}: expected the joints {list(expected)}; missing {missing}, '
                            f'unknown {unknown}')
    if tuple(names) == tuple(expected):
        return np.arange(len(expected))
    pos = {n: i for i, n in enumerate(names)}
    return np.array([pos[n] for n in expected])


def _values(values: Sequence[float], n: int, field: str, idx: np.ndarray,
            optional: bool, msg_names: Sequence[str]) -> np.ndarray:
    """``values`` as a finite float array of length ``n`` in expected order."""
    arr = np.asarray(values, dtype=float)
    if arr.size == 0 and optional:
        return np.zeros(n)
    if arr.shape != (n,):
        raise JointMsgError(f'{field}: expected {n} values{" (or none)" if optional else ""}, '
                            f'got {arr.size}')
    bad = ~np.isfinite(arr)
    if bad.any():
        i = int(np.argmax(bad))
        raise JointMsgError(f'{field}[{msg_names[i]}]: must be finite, got {float(arr[i])!r}')
    return arr[idx]


def _array(values, n: int, field: str) -> list[float]:
    """Outgoing values: shape (n,), finite; as a list for the message."""
    arr = np.asarray(values, dtype=float)
    if arr.shape != (n,):
        raise JointMsgError(f'{field}: expected shape ({n},), got {arr.shape}')
    if not np.isfinite(arr).all():
        raise JointMsgError(f'{field}: refusing to publish non-finite values {arr.tolist()}')
    return arr.tolist()


def joint_state_to_msg(stamp: float, q, qd, names: Sequence[str] = JOINT_NAMES, effort=None) -> JointState:
    """A ``JointState`` with ``name = names``, ``position = q``, ``velocity = qd``
    (shape (n,) each, finite, else :class:`JointMsgError`), ``header.stamp``
    = ``stamp`` [s]; ``effort`` the actuator forces [N | N m] (n,) or empty (None)."""
    msg = JointState()
    msg.header.stamp = sec_to_stamp(stamp)
    msg.name = list(names)
    msg.position = _array(q, len(names), 'position')
    msg.velocity = _array(qd, len(names), 'velocity')
    if effort is not None:
        msg.effort = _array(effort, len(names), 'effort')
    return msg


def joint_state_from_msg(msg: JointState, names: Sequence[str] = JOINT_NAMES,
                         require_velocity: bool = True) -> JointSample:
    """Positions and velocities of ``msg`` reordered to ``names``.

    ``velocity`` may be empty only when ``require_velocity`` is False (then
    zeros). ``qdd`` is always zeros. Raises :class:`JointMsgError`.
    """
    idx = _order(msg.name, names, 'name')
    n = len(names)
    q = _values(msg.position, n, 'position', idx, False, msg.name)
    qd = _values(msg.velocity, n, 'velocity', idx, not require_velocity, msg.name)
    return JointSample(stamp_to_sec(msg.header.stamp), q, qd, np.zeros(n))


def command_to_msg(stamp: float, q, qd, qdd, names: Sequence[str] = JOINT_NAMES, effort=None) -> JointTrajectory:
    """The drive command of docs/interfaces.md: ``joint_names = names``, exactly one
    point with positions ``q``, velocities ``qd``, accelerations ``qdd``
    (shape (n,) each, finite), ``effort`` the feedforward actuator forces [N | N m] (n,) or empty
    (None), ``time_from_start = 0``, stamp ``stamp`` [s]."""
    n = len(names)
    msg = JointTrajectory()
    msg.header.stamp = sec_to_stamp(stamp)
    msg.joint_names = list(names)
    point = JointTrajectoryPoint()
    point.positions = _array(q, n, 'positions')
    point.velocities = _array(qd, n, 'velocities')
    point.accelerations = _array(qdd, n, 'accelerations')
    if effort is not None:
        point.effort = _array(effort, n, 'effort')
    msg.points = [point]
    return msg


def command_from_msg(msg: JointTrajectory, names: Sequence[str] = JOINT_NAMES) -> JointSample:
    """``(q, qd, qdd, effort)`` of a one-point ``JointTrajectory`` reordered to ``names``.

    Exactly one point; ``positions`` n finite values; ``velocities`` and
    ``accelerations`` n finite values or empty (zeros); ``effort`` n finite values or empty
    (None: no feedforward force). Raises :class:`JointMsgError`.
    """
    if len(msg.points) != 1:
        raise JointMsgError(f'points: expected exactly 1 point, got {len(msg.points)}')
    idx = _order(msg.joint_names, names, 'joint_names')
    n = len(names)
    point = msg.points[0]
    q = _values(point.positions, n, 'positions', idx, False, msg.joint_names)
    qd = _values(point.velocities, n, 'velocities', idx, True, msg.joint_names)
    qdd = _values(point.accelerations, n, 'accelerations', idx, True, msg.joint_names)
    effort = None
    if len(point.effort):
        effort = _values(point.effort, n, 'effort', idx, False, msg.joint_names)
    return JointSample(stamp_to_sec(msg.header.stamp), q, qd, qdd, effort)


# -- serialized form (raw publishers and subscriptions, boom_ros.cdr) --------------------------------

_NAMES_BLOB = cdr.string_sequence(JOINT_NAMES)
_NAMES_ENCODED = cdr.encoded_names(JOINT_NAMES)
_COMMAND = cdr.CommandEncoder(_NAMES_BLOB, len(JOINT_NAMES))


def _finite_array(values, n: int, field: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.shape != (n,):
        raise JointMsgError(f'{field}: expected shape ({n},), got {arr.shape}')
    if not np.isfinite(arr).all():
        raise JointMsgError(f'{field}: refusing to publish non-finite values {arr.tolist()}')
    return arr


def joint_state_bytes(stamp: float, q, qd, effort=None) -> bytes:
    """:func:`joint_state_to_msg` (names ``JOINT_NAMES``) serialized, for a raw publish; same checks."""
    n = len(JOINT_NAMES)
    _check_stamp(stamp)
    return cdr.encode_joint_state(stamp, _finite_array(q, n, 'position'), _finite_array(qd, n, 'velocity'),
                                  _NAMES_BLOB, None if effort is None else _finite_array(effort, n, 'effort'))


def command_bytes(stamp: float, q, qd, qdd, effort=None) -> bytes:
    """:func:`command_to_msg` (names ``JOINT_NAMES``) serialized, for a raw publish; same checks."""
    n = len(JOINT_NAMES)
    _check_stamp(stamp)
    arrays = [np.asarray(v, dtype=float) for v in ((q, qd, qdd) if effort is None else (q, qd, qdd, effort))]
    if not (all(a.shape == (n,) for a in arrays) and np.isfinite(arrays).all()):   # one check for the usual case
        arrays = [_finite_array(v, n, f) for v, f in zip(arrays, ('positions', 'velocities', 'accelerations', 'effort'),
                                                         strict=False)]
    return _COMMAND.encode(stamp, arrays)


def joint_state_from_bytes(data: bytes, require_velocity: bool = True) -> JointSample:
    """:func:`joint_state_from_msg` of a serialized JointState (names ``JOINT_NAMES``): the direct
    decoder when the message has the stack's own layout, else rclpy's deserializer and the full
    validation (same result, same :class:`JointMsgError`)."""
    fast = cdr.decode_joint_state(data, _NAMES_ENCODED, len(JOINT_NAMES))
    if fast is not None:
        stamp, q, qd = fast
        return JointSample(stamp, q, qd, np.zeros(len(JOINT_NAMES)))
    return joint_state_from_msg(cdr.deserialize(data, JointState, JointMsgError), require_velocity=require_velocity)


def command_from_bytes(data: bytes) -> JointSample:
    """:func:`command_from_msg` of a serialized one-point JointTrajectory (fast path as
    :func:`joint_state_from_bytes`)."""
    fast = cdr.decode_command(data, _NAMES_ENCODED, len(JOINT_NAMES))
    if fast is not None:
        return JointSample(*fast)
    return command_from_msg(cdr.deserialize(data, JointTrajectory, JointMsgError))
