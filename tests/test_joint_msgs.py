"""JointState / JointTrajectory <-> array conversion (boom_ros.joint_msgs)."""
import math

import numpy as np
import pytest
from boom_core.robot.model import JOINT_NAMES
from boom_ros.joint_msgs import (
    JointMsgError,
    command_from_msg,
    command_to_msg,
    joint_state_from_msg,
    joint_state_to_msg,
    sec_to_stamp,
    stamp_to_sec,
)
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

N = len(JOINT_NAMES)


@pytest.fixture
def rng():
    return np.random.default_rng(7)


def test_joint_state_round_trips_through_serialisation(rng):
    q, qd = rng.standard_normal(N), rng.standard_normal(N)
    msg = joint_state_to_msg(12.345678901, q, qd)
    back = deserialize_message(serialize_message(msg), JointState)
    sample = joint_state_from_msg(back)
    np.testing.assert_array_equal(sample.q, q)
    np.testing.assert_array_equal(sample.qd, qd)
    assert sample.stamp == pytest.approx(12.345678901, abs=1e-9)
    assert list(back.name) == list(JOINT_NAMES)


def test_command_round_trips_with_one_point_and_zero_time_from_start(rng):
    q, qd, qdd = (rng.standard_normal(N) for _ in range(3))
    msg = deserialize_message(serialize_message(command_to_msg(3.5, q, qd, qdd)), JointTrajectory)
    assert len(msg.points) == 1
    assert msg.points[0].time_from_start.sec == 0 and msg.points[0].time_from_start.nanosec == 0
    sample = command_from_msg(msg)
    for got, want in ((sample.q, q), (sample.qd, qd), (sample.qdd, qdd)):
        np.testing.assert_array_equal(got, want)
    assert sample.stamp == 3.5


def test_permuted_joint_names_are_reordered_by_name(rng):
    q, qd = rng.standard_normal(N), rng.standard_normal(N)
    perm = rng.permutation(N)
    msg = JointState()
    msg.name = [JOINT_NAMES[i] for i in perm]
    msg.position = q[perm].tolist()
    msg.velocity = qd[perm].tolist()
    sample = joint_state_from_msg(msg)
    np.testing.assert_array_equal(sample.q, q)
    np.testing.assert_array_equal(sample.qd, qd)
    cmd = command_to_msg(0.0, q, qd, qd)
    cmd.joint_names = [JOINT_NAMES[i] for i in perm]
    cmd.points[0].positions = q[perm].tolist()
    cmd.points[0].velocities = qd[perm].tolist()
    cmd.points[0].accelerations = []
    got = command_from_msg(cmd)
    np.testing.assert_array_equal(got.q, q)
    np.testing.assert_array_equal(got.qd, qd)
    np.testing.assert_array_equal(got.qdd, np.zeros(N))


def _command(**point):
    msg = command_to_msg(1.0, np.zeros(N), np.zeros(N), np.zeros(N))
    for k, v in point.items():
        if k == 'joint_names':
            msg.joint_names = v
        elif k == 'points':
            msg.points = v
        else:
            setattr(msg.points[0], k, v)
    return msg


@pytest.mark.parametrize('kwargs, needle', [
    ({'positions': [0.0] * (N - 1)}, 'positions: expected 12 values, got 11'),
    ({'positions': [0.0] * 5 + [math.nan] + [0.0] * 6}, 'positions[s6]: must be finite, got nan'),
    ({'velocities': [0.0] * 7 + [math.inf] + [0.0] * 4}, 'velocities[beta2]: must be finite, got inf'),
    ({'accelerations': [0.0] * 3}, 'accelerations: expected 12 values (or none), got 3'),
    ({'joint_names': list(JOINT_NAMES[:-1]) + ['s7']}, "missing ['beta6'], unknown ['s7']"),
    ({'joint_names': list(JOINT_NAMES[:-1]) + ['s1']}, "duplicate joint name(s) ['s1']"),
    ({'points': []}, 'points: expected exactly 1 point, got 0'),
])
def test_malformed_command_is_refused_naming_the_field(kwargs, needle):
    with pytest.raises(JointMsgError) as info:
        command_from_msg(_command(**kwargs))
    assert needle in str(info.value)


def test_joint_state_without_velocity_is_refused_unless_optional():
    msg = JointState(name=list(JOINT_NAMES), position=[0.0] * N)
    with pytest.raises(JointMsgError, match='velocity: expected 12 values, got 0'):
        joint_state_from_msg(msg)
    np.testing.assert_array_equal(joint_state_from_msg(msg, require_velocity=False).qd, np.zeros(N))


def test_outgoing_non_finite_or_mis_shaped_arrays_are_never_published():
    q = np.zeros(N)
    q[2] = math.nan
    with pytest.raises(JointMsgError, match='non-finite'):
        joint_state_to_msg(0.0, q, np.zeros(N))
    with pytest.raises(JointMsgError, match=r'expected shape \(12,\)'):
        command_to_msg(0.0, np.zeros(3), np.zeros(N), np.zeros(N))


@pytest.mark.parametrize('t', [0.0, 1.5, 1e9 + 0.999999999, 0.9999999996])
def test_stamp_conversion_is_exact_to_a_nanosecond(t):
    st = sec_to_stamp(t)
    assert 0 <= st.nanosec < 1_000_000_000
    assert stamp_to_sec(st) == pytest.approx(t, abs=1e-9 * max(1.0, t * 1e-7))


def test_negative_or_nan_stamp_is_refused():
    for t in (-1.0, math.nan):
        with pytest.raises(JointMsgError, match='stamp'):
            sec_to_stamp(t)
