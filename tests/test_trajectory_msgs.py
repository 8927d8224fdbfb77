"""TcpPoints <-> MultiDOFJointTrajectory (boom_ros.trajectory_msgs)."""
import math

import numpy as np
import pytest
from boom_core.planning.tcp_trajectory import TcpTrajectory
from boom_ros.trajectory_msgs import (
    TcpPoints,
    TrajectoryMsgError,
    points_bytes,
    points_from_bytes,
    points_from_msg,
    points_to_msg,
    trajectory_bytes,
    trajectory_from_bytes,
    trajectory_from_msg,
    trajectory_to_msg,
)
from rclpy.serialization import deserialize_message, serialize_message
from scipy.spatial.transform import Rotation
from trajectory_msgs.msg import MultiDOFJointTrajectory


def _random_points(rng, n=7, t0=12.25):
    q = Rotation.from_rotvec(np.cumsum(0.3 * rng.standard_normal((n, 3)), axis=0)).as_quat()
    dt = rng.uniform(0.01, 0.2, n)
    t = np.cumsum(dt) - dt[0]
    t = np.round(t * 1e9) * 1e-9          # on the nanosecond grid of Duration
    return TcpPoints(t0=t0, time_from_start=t, position=rng.standard_normal((n, 3)), quaternion=q,
                     velocity=rng.standard_normal((n, 3)), angular_velocity=rng.standard_normal((n, 3)),
                     acceleration=rng.standard_normal((n, 3)),
                     angular_acceleration=rng.standard_normal((n, 3)))


def _wire(msg):
    return deserialize_message(serialize_message(msg), MultiDOFJointTrajectory)


@pytest.fixture
def rng():
    return np.random.default_rng(11)


def test_points_round_trip_through_serialisation_exactly(rng):
    pts = _random_points(rng)
    back = points_from_msg(_wire(points_to_msg(pts)))
    for name in ('position', 'quaternion', 'velocity', 'angular_velocity', 'acceleration',
                 'angular_acceleration'):
        np.testing.assert_array_equal(getattr(back, name), getattr(pts, name))
    np.testing.assert_allclose(back.time_from_start, pts.time_from_start, rtol=0, atol=1e-12)
    assert back.t0 == pts.t0


def test_message_round_trips_exactly(rng):
    msg = _wire(points_to_msg(_random_points(rng)))
    again = points_to_msg(points_from_msg(msg))
    assert again == msg


def test_message_layout_follows_the_convention(rng):
    pts = _random_points(rng, n=3, t0=5.5)
    msg = points_to_msg(pts)
    assert list(msg.joint_names) == ['tcp']
    assert msg.header.frame_id == 'world'
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (5, 500_000_000)
    p = msg.points[1]
    assert len(p.transforms) == len(p.velocities) == len(p.accelerations) == 1
    assert p.transforms[0].translation.y == pts.position[1, 1]
    assert p.transforms[0].rotation.w == pts.quaternion[1, 3]
    assert p.velocities[0].angular.z == pts.angular_velocity[1, 2]
    assert p.accelerations[0].linear.x == pts.acceleration[1, 0]


def test_tcp_trajectory_round_trips_and_samples_identically(rng):
    pts = _random_points(rng, n=5)
    traj = TcpTrajectory(t0=pts.t0, times=pts.time_from_start, positions=pts.position,
                         quaternions=pts.quaternion, velocities=pts.velocity,
                         accelerations=pts.acceleration, angular_velocities=pts.angular_velocity,
                         angular_accelerations=pts.angular_acceleration)
    back = trajectory_from_msg(_wire(trajectory_to_msg(traj)))
    assert back.t0 == traj.t0
    np.testing.assert_array_equal(back.positions, traj.positions)
    np.testing.assert_array_equal(back.quaternions, traj.quaternions)
    t_mid = traj.t0 + 0.5 * (traj.times[1] + traj.times[2])
    got, want = back.state_at(t_mid), traj.state_at(t_mid)
    for name in ('p', 'R', 'v', 'a', 'omega', 'omega_dot'):
        np.testing.assert_allclose(getattr(got, name), getattr(want, name), rtol=0, atol=1e-9)


def test_trajectory_must_start_at_its_stamp(rng):
    msg = _wire(points_to_msg(_random_points(rng)))
    msg.points = msg.points[1:]
    with pytest.raises(TrajectoryMsgError, match=r'time_from_start\[0\]'):
        trajectory_from_msg(msg)


#: (edit of a valid message, the field the error names)
MALFORMED = [
    (lambda m: setattr(m, 'joint_names', ['tool']), 'joint_names'),
    (lambda m: setattr(m.header, 'frame_id', 'map'), 'frame_id'),
    (lambda m: setattr(m, 'points', []), 'points'),
    (lambda m: setattr(m.points[2].transforms[0].translation, 'x', math.nan), r'position\[2\]'),
    (lambda m: setattr(m.points[1].velocities[0].angular, 'y', math.inf), r'angular_velocity\[1\]'),
    (lambda m: setattr(m.points[3].transforms[0].rotation, 'w', 2.0), r'quaternion\[3\]'),
    (lambda m: setattr(m.points[2], 'time_from_start', m.points[1].time_from_start), r'time_from_start\[2\]'),
    (lambda m: m.points[0].accelerations.append(m.points[0].accelerations[0]), r'points\[0\].accelerations'),
    (lambda m: m.points[4].transforms.clear(), r'points\[4\].transforms'),
]


@pytest.mark.parametrize('edit, field', MALFORMED)
def test_malformed_messages_are_refused_naming_the_field(rng, edit, field):
    msg = _wire(points_to_msg(_random_points(rng)))
    edit(msg)
    with pytest.raises(TrajectoryMsgError, match=field):
        points_from_msg(msg)


def test_non_finite_or_non_unit_data_is_never_encoded(rng):
    good = _random_points(rng, n=3)
    vel = np.array(good.velocity)
    vel[1, 0] = math.nan
    with pytest.raises(TrajectoryMsgError, match=r'velocity\[1\]'):
        TcpPoints(good.t0, good.time_from_start, good.position, good.quaternion, vel,
                  good.angular_velocity, good.acceleration, good.angular_acceleration)
    quat = np.array(good.quaternion)
    quat[1] *= 1.1
    with pytest.raises(TrajectoryMsgError, match=r'quaternion\[1\]'):
        TcpPoints(good.t0, good.time_from_start, good.position, quat, good.velocity,
                  good.angular_velocity, good.acceleration, good.angular_acceleration)
    with pytest.raises(TrajectoryMsgError, match='strictly increase'):
        TcpPoints(good.t0, good.time_from_start[::-1], good.position, good.quaternion, good.velocity,
                  good.angular_velocity, good.acceleration, good.angular_acceleration)


def _assert_points_equal(a, b):
    assert a.t0 == b.t0
    for name in ('time_from_start', 'position', 'quaternion', 'velocity', 'angular_velocity', 'acceleration',
                 'angular_acceleration'):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


@pytest.mark.parametrize('n, t0', [(1, 0.0), (2, 12.25), (7, 1798139697.4499004), (64, 3.000000001)])
def test_the_direct_writer_makes_the_message_rclpy_serializes(rng, n, t0):
    pts = _random_points(rng, n=n, t0=t0)
    data = points_bytes(pts)
    assert deserialize_message(data, MultiDOFJointTrajectory) == _wire(points_to_msg(pts))
    assert len(data) == len(serialize_message(points_to_msg(pts)))


@pytest.mark.parametrize('n, t0', [(1, 0.0), (2, 12.25), (7, 1798139697.4499004), (64, 3.000000001)])
def test_the_direct_reader_gives_what_the_validating_reader_gives(rng, n, t0):
    pts = _random_points(rng, n=n, t0=t0)
    from boom_ros.trajectory_msgs import _direct_points
    for data in (serialize_message(points_to_msg(pts)), points_bytes(pts)):     # rclpy's and its own bytes
        assert _direct_points(data) is not None                                 # the direct path read it
        _assert_points_equal(points_from_bytes(data),
                             points_from_msg(deserialize_message(data, MultiDOFJointTrajectory)))
    traj = trajectory_from_bytes(trajectory_bytes(trajectory_from_msg(_wire(points_to_msg(pts)))))
    np.testing.assert_array_equal(traj.positions, pts.position)


@pytest.mark.parametrize('edit, field', MALFORMED)
def test_serialized_malformed_messages_are_refused_naming_the_field(rng, edit, field):
    msg = _wire(points_to_msg(_random_points(rng)))
    edit(msg)
    with pytest.raises(TrajectoryMsgError, match=field):
        points_from_bytes(serialize_message(msg))


def test_the_direct_writer_refuses_what_the_message_path_refuses(rng):
    pts = _random_points(rng, n=3)
    close = TcpPoints(pts.t0, np.array([0.0, 1.0, 1.0 + 2e-10]), pts.position, pts.quaternion, pts.velocity,
                      pts.angular_velocity, pts.acceleration, pts.angular_acceleration)
    for encode in (points_to_msg, points_bytes):
        with pytest.raises(TrajectoryMsgError, match='collapse'):
            encode(close)
