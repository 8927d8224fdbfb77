"""TcpPoints <-> MultiDOFJointTrajectory (boom_ros.trajectory_msgs)."""
import math

import numpy as np
import pytest
from boom_ros.trajectory_msgs import (
    TcpPoints,
    TrajectoryMsgError,
    points_from_msg,
    points_from_samples,
    points_to_msg,
    sample_times,
)
from rclpy.serialization import deserialize_message, serialize_message
from scipy.spatial.transform import Rotation
from trajectory_msgs.msg import MultiDOFJointTrajectory


def _random_points(rng, n=7, t0=12.25):
    q = rng.standard_normal((n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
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


def test_samples_from_rotation_matrices_match_scipy_quaternions(rng):
    rots = Rotation.random(4, random_state=3)
    z = np.zeros((4, 3))
    pts = points_from_samples(1.0, 1.0 + np.arange(4) * 0.1, z, rots.as_matrix(), z, z, z, z)
    want = rots.as_quat()
    want *= np.where(want[:, 3:4] < 0, -1.0, 1.0)
    np.testing.assert_allclose(pts.quaternion, want, atol=1e-12)
    np.testing.assert_allclose(pts.time_from_start, np.arange(4) * 0.1, atol=1e-15)


def test_sample_times_end_exactly_at_the_end():
    t = sample_times(2.0, 2.25, 0.1)
    np.testing.assert_allclose(t, [2.0, 2.1, 2.2, 2.25])
    assert sample_times(2.0, 2.0, 0.1).tolist() == [2.0]
    with pytest.raises(TrajectoryMsgError, match='dt'):
        sample_times(0.0, 1.0, 0.0)


@pytest.mark.parametrize('edit, field', [
    (lambda m: setattr(m, 'joint_names', ['tool']), 'joint_names'),
    (lambda m: setattr(m.header, 'frame_id', 'map'), 'frame_id'),
    (lambda m: setattr(m, 'points', []), 'points'),
    (lambda m: setattr(m.points[2].transforms[0].translation, 'x', math.nan), r'position\[2\]'),
    (lambda m: setattr(m.points[1].velocities[0].angular, 'y', math.inf), r'angular_velocity\[1\]'),
    (lambda m: setattr(m.points[3].transforms[0].rotation, 'w', 2.0), r'quaternion\[3\]'),
    (lambda m: setattr(m.points[2], 'time_from_start', m.points[1].time_from_start), r'time_from_start\[2\]'),
    (lambda m: m.points[0].accelerations.append(m.points[0].accelerations[0]), r'points\[0\].accelerations'),
])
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
    with pytest.raises(TrajectoryMsgError, match=r'quaternion\[0\]'):
        TcpPoints(good.t0, good.time_from_start, good.position, 1.1 * good.quaternion, good.velocity,
                  good.angular_velocity, good.acceleration, good.angular_acceleration)
    with pytest.raises(TrajectoryMsgError, match='strictly increase'):
        TcpPoints(good.t0, good.time_from_start[::-1], good.position, good.quaternion, good.velocity,
                  good.angular_velocity, good.acceleration, good.angular_acceleration)
