"""The direct CDR codec of /joint_states and /drive/command against rclpy's own serializer."""
import numpy as np
import pytest
from boom_core.robot.model import JOINT_NAMES
from boom_ros import cdr
from boom_ros.joint_msgs import (JointMsgError, command_bytes, command_from_bytes, command_to_msg,
                                 joint_state_bytes, joint_state_from_bytes, joint_state_from_msg,
                                 joint_state_to_msg)
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

RNG = np.random.default_rng(3)
NAMES = cdr.encoded_names(JOINT_NAMES)


def _arrays(k=3):
    return [RNG.normal(size=12) for _ in range(k)]


@pytest.mark.parametrize('stamp', [0.0, 12.345678901, 1797545043.999999999])
def test_encoded_joint_states_and_commands_deserialize_with_rclpy_to_the_same_values(stamp):
    q, qd, qdd = _arrays()
    js = deserialize_message(joint_state_bytes(stamp, q, qd), JointState)
    ref = joint_state_to_msg(stamp, q, qd)
    assert js.header.stamp == ref.header.stamp and list(js.name) == list(JOINT_NAMES)
    assert np.array_equal(js.position, q) and np.array_equal(js.velocity, qd) and len(js.effort) == 0
    cmd = deserialize_message(command_bytes(stamp, q, qd, qdd), JointTrajectory)
    ref = command_to_msg(stamp, q, qd, qdd)
    assert cmd.header.stamp == ref.header.stamp and list(cmd.joint_names) == list(JOINT_NAMES)
    (p,) = cmd.points
    assert np.array_equal(p.positions, q) and np.array_equal(p.velocities, qd)
    assert np.array_equal(p.accelerations, qdd) and (p.time_from_start.sec, p.time_from_start.nanosec) == (0, 0)


def test_rclpy_serialized_messages_decode_directly_to_the_same_values():
    q, qd, qdd = _arrays()
    fast = cdr.decode_joint_state(serialize_message(joint_state_to_msg(3.25, q, qd)), NAMES, 12)
    assert fast is not None and fast[0] == 3.25 and np.array_equal(fast[1], q) and np.array_equal(fast[2], qd)
    fast = cdr.decode_command(serialize_message(command_to_msg(3.25, q, qd, qdd)), NAMES, 12)
    assert fast is not None and np.array_equal(fast[3], qdd)


def test_other_layouts_take_the_validating_path_with_the_same_result_or_error():
    q, qd = _arrays(2)
    msg = joint_state_to_msg(1.0, q, qd)
    order = list(range(12))[::-1]
    msg.name = [JOINT_NAMES[i] for i in order]            # reordered: the fast decoder declines
    msg.position = [float(q[i]) for i in order]
    msg.velocity = [float(qd[i]) for i in order]
    data = serialize_message(msg)
    assert cdr.decode_joint_state(data, NAMES, 12) is None
    s = joint_state_from_bytes(data)
    assert np.array_equal(s.q, joint_state_from_msg(msg).q) and np.array_equal(s.q, q)
    msg = joint_state_to_msg(1.0, q, qd)
    msg.position[4] = float('nan')
    data = serialize_message(msg)
    assert cdr.decode_joint_state(data, NAMES, 12) is None
    with pytest.raises(JointMsgError, match=r'position\[s5\]'):
        joint_state_from_bytes(data)
    cmd = command_to_msg(1.0, q, qd, qd)
    cmd.points[0].velocities = []                          # optional: zeros, through the validating path
    data = serialize_message(cmd)
    assert cdr.decode_command(data, NAMES, 12) is None
    assert not command_from_bytes(data).qd.any()
    with pytest.raises(JointMsgError):
        command_bytes(1.0, q, np.full(12, np.inf), qd)
    assert cdr.decode_command(b'\x00\x01\x00\x00\x01', NAMES, 12) is None    # truncated


def test_effort_round_trips_in_commands_and_joint_states():
    q, qd, qdd, effort = _arrays(4)
    s = command_from_bytes(command_bytes(2.0, q, qd, qdd, effort=effort))
    assert np.array_equal(s.effort, effort)
    ref = deserialize_message(command_bytes(2.0, q, qd, qdd, effort=effort), JointTrajectory)
    assert np.array_equal(ref.points[0].effort, effort)
    assert command_from_bytes(command_bytes(2.0, q, qd, qdd)).effort is None
    js = deserialize_message(joint_state_bytes(2.0, q, qd, effort=effort), JointState)
    assert np.array_equal(js.effort, effort)


def _decoders():
    from boom_ros.joint_msgs import JointMsgError, command_from_bytes, joint_state_from_bytes
    from boom_ros.proximity_msgs import ProximityMsgError, proximity_from_bytes
    from boom_ros.trajectory_msgs import TrajectoryMsgError, points_from_bytes
    return [(joint_state_from_bytes, JointMsgError), (command_from_bytes, JointMsgError),
            (lambda data: proximity_from_bytes(data, 16), ProximityMsgError), (points_from_bytes, TrajectoryMsgError)]


@pytest.mark.parametrize('data', [b'', b'\x00\x01\x00\x00', b'\x00\x01\x00\x00' + b'\xff' * 64, b'not cdr at all'])
def test_bytes_that_are_no_message_are_refused_with_the_decoders_own_error(data):
    """A raw publisher may send any bytes: each decoder refuses them like a malformed message (rclpy's
    RMWError would end the node that called it)."""
    for decode, error in _decoders():
        with pytest.raises(error, match='not a serialized'):
            decode(data)


def test_time_parts_round_to_the_nanosecond_and_carry_into_the_seconds():
    assert cdr.time_parts(0.5) == (0, 500_000_000)
    assert cdr.time_parts(1.9999999999) == (2, 0)
    assert cdr.time_parts(3.0) == (3, 0)
    assert cdr.time_parts(1797545043.25) == (1797545043, 250_000_000)
    for t in RNG.uniform(0.0, 2e9, 200):        # in range and within 1 us of t (float64 at 2e9 s)
        sec, nsec = cdr.time_parts(float(t))
        assert 0 <= nsec < 1_000_000_000 and abs(sec + 1e-9 * nsec - t) <= 1e-6


@pytest.mark.parametrize('stamp', [0.0, 0.9999999999, 12.345678901, 1797545043.999999999])
@pytest.mark.parametrize('with_effort', [False, True])
def test_the_command_encoder_writes_the_bytes_of_encode_command(stamp, with_effort):
    """The cut template (CommandEncoder, what command_bytes uses) against the writer it was cut from,
    and against rclpy for the effort case."""
    arrays = _arrays(4 if with_effort else 3)
    names = cdr.string_sequence(JOINT_NAMES)
    fast = cdr.CommandEncoder(names, 12).encode(stamp, arrays)
    assert fast == cdr.encode_command(stamp, *arrays[:3], names, arrays[3] if with_effort else None)
    ref = command_to_msg(stamp, *arrays[:3], effort=arrays[3] if with_effort else None)
    assert deserialize_message(fast, JointTrajectory) == ref
