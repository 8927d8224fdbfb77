"""Malformed messages for every topic the nodes subscribe to, generated with hypothesis (fault 7).

Each strategy draws messages that a consumer must refuse: non-finite or absurd numbers (NaN, Inf,
1e308), wrong lengths, wrong or repeated names, huge point clouds and trajectories, unknown marker
types and actions, negative scales, bad JSON, negative times. Every drawn message is malformed on
purpose (a well-formed foreign message would be a different fault): markers never DELETE real
obstacles, trajectories, goals and paths always carry a non-finite value, joysticks never hold the
deadman with finite axes.

The foreign node is its own process (``python -m boom_tools.faults.malformed``, :func:`main`): drawing
examples is CPU-bound Python, and in the runner's process it would hold the GIL against the runner's
relays (fault 7 relays the controller's commands), delaying them past the drive's command timeout.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time

from hypothesis import strategies as st

BAD = st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308])
ANY = st.one_of(BAD, st.floats(allow_nan=True, allow_infinity=True, width=64))


def _bad_list(min_size: int = 0, max_size: int = 14):
    """A float list with at least one non-finite or absurd value (or of a wrong length)."""
    return st.one_of(
        st.lists(ANY, min_size=min_size, max_size=max_size).map(lambda xs: [*xs, math.nan]),
        st.lists(st.floats(-1e3, 1e3), min_size=0, max_size=max_size).filter(lambda xs: len(xs) != 12))


@st.composite
def joint_state(draw):
    from boom_core.robot.model import JOINT_NAMES
    from sensor_msgs.msg import JointState
    names = draw(st.one_of(st.just(list(JOINT_NAMES)), st.permutations(list(JOINT_NAMES)),
                           st.lists(st.text(max_size=8), max_size=14),
                           st.just([*JOINT_NAMES[:6], *JOINT_NAMES[:6]])))
    msg = JointState(name=names, position=draw(_bad_list()), velocity=draw(_bad_list()))
    msg.header.stamp.sec = draw(st.integers(0, 2**31 - 1))
    return msg


@st.composite
def drive_command(draw):
    from boom_core.robot.model import JOINT_NAMES
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    names = draw(st.one_of(st.just(list(JOINT_NAMES)), st.lists(st.text(max_size=8), max_size=14)))
    points = [JointTrajectoryPoint(positions=draw(_bad_list()), velocities=draw(_bad_list()),
                                   accelerations=draw(_bad_list()),
                                   time_from_start=Duration(sec=draw(st.integers(-2**31, 2**31 - 1))))
              for _ in range(draw(st.integers(0, 3)))]
    return JointTrajectory(joint_names=names, points=points)


@st.composite
def proximity(draw):
    from sensor_msgs.msg import PointCloud2, PointField
    n = draw(st.sampled_from([0, 1, 16, 17, 100_000]))         # 10^5 points: a huge cloud
    step = draw(st.sampled_from([0, 4, 16, 24, 28]))
    fields = [PointField(name=draw(st.sampled_from(['x', 'y', 'z', 'distance', 'flags', '', 'x'])),
                         offset=draw(st.integers(0, 64)), datatype=draw(st.integers(0, 9)),
                         count=draw(st.integers(0, 3))) for _ in range(draw(st.integers(0, 6)))]
    data = draw(st.one_of(st.binary(max_size=64), st.just(b'\xff' * (n * step if n < 1000 else n * 16))))
    msg = PointCloud2(height=draw(st.integers(0, 2)), width=n, fields=fields, point_step=step,
                      row_step=n * step, data=data, is_dense=draw(st.booleans()))
    msg.header.frame_id = draw(st.sampled_from(['world', '', 'other']))
    return msg


@st.composite
def tcp_trajectory(draw):
    from builtin_interfaces.msg import Duration
    from geometry_msgs.msg import Transform
    from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint
    n = draw(st.sampled_from([0, 1, 2, 5, 5000]))               # 5000 points: a huge trajectory
    bad = draw(st.integers(0, max(n - 1, 0)))
    points = []
    for k in range(n):
        tr = Transform()
        tr.rotation.w = 1.0
        tr.translation.x = draw(ANY) if k == bad else float(k)
        sec = draw(st.integers(-10, 10)) if k == bad else k
        points.append(MultiDOFJointTrajectoryPoint(transforms=[tr], time_from_start=Duration(sec=sec)))
    msg = MultiDOFJointTrajectory(joint_names=['tcp'], points=points)
    msg.header.frame_id = draw(st.sampled_from(['world', '']))
    if n and not math.isnan(points[bad].transforms[0].translation.x):
        points[bad].transforms[0].rotation.w = math.nan                  # always malformed
    return msg


@st.composite
def obstacles(draw):
    from visualization_msgs.msg import Marker, MarkerArray
    markers = []
    for _ in range(draw(st.integers(1, 4))):
        m = Marker(type=draw(st.integers(-5, 20)), id=draw(st.integers(1000, 2**31 - 1)),
                   ns=draw(st.text(max_size=12)), action=draw(st.sampled_from([Marker.ADD, 1, 4, 5, 99])),
                   text=draw(st.one_of(st.text(max_size=20), st.just('{"velocity": [1, '), st.just('{"velocity": "x"}'))))
        m.header.frame_id = draw(st.sampled_from(['world', '', 'map']))
        m.pose.position.x = draw(ANY)
        m.pose.orientation.w = draw(st.one_of(st.just(1.0), ANY))
        m.scale.x, m.scale.y = draw(st.floats(-10, -1e-9)), draw(ANY)      # negative scale: never valid
        markers.append(m)
    return MarkerArray(markers=markers)


@st.composite
def joy(draw):
    from sensor_msgs.msg import Joy
    # every axis non-finite (or too few axes): with the deadman held and finite axes it is a valid
    # manual command, which takes over from the trajectory as it should
    axes = draw(st.lists(st.sampled_from([math.nan, math.inf, -math.inf]), max_size=10))
    return Joy(axes=axes, buttons=draw(st.lists(st.integers(-2**31, 2**31 - 1), max_size=12)))


@st.composite
def goal(draw):
    from geometry_msgs.msg import PoseStamped
    msg = PoseStamped()
    msg.header.frame_id = draw(st.sampled_from(['world', '', 'map']))
    msg.pose.position.x, msg.pose.position.y = draw(BAD), draw(ANY)
    msg.pose.orientation.w = draw(ANY)
    return msg


@st.composite
def global_path(draw):
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path
    poses = [PoseStamped() for _ in range(draw(st.integers(1, 50)))]
    poses[draw(st.integers(0, len(poses) - 1))].pose.position.z = draw(BAD)
    msg = Path(poses=poses)
    msg.header.frame_id = draw(st.sampled_from(['world', '']))
    return msg


def topics():
    """topic -> (message type, QoS, strategy): every topic a node of the graph subscribes to."""
    from boom_ros.node_utils import LATCHED_QOS
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path
    from sensor_msgs.msg import JointState, Joy, PointCloud2
    from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory
    from visualization_msgs.msg import MarkerArray
    return {'/joint_states': (JointState, 10, joint_state()),
            '/drive/command': (JointTrajectory, 10, drive_command()),
            '/proximity': (PointCloud2, 10, proximity()),
            '/tcp/trajectory': (MultiDOFJointTrajectory, LATCHED_QOS, tcp_trajectory()),
            '/obstacles': (MarkerArray, LATCHED_QOS, obstacles()),
            '/joy': (Joy, 10, joy()),
            '/planner/goal': (PoseStamped, 10, goal()),
            '/planner/global_path': (Path, 10, global_path())}


def _sender(pub, count: list, strategy, examples: int, repeat: int):
    """A hypothesis test that publishes every drawn message ``repeat`` times (count: published, refused
    by rclpy itself: a value it cannot serialize never reaches a node)."""
    from hypothesis import HealthCheck, given, settings

    @settings(max_examples=examples, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(strategy)
    def send(msg):
        for _ in range(repeat):
            try:
                pub.publish(msg)
                count[0] += 1
            except Exception:  # noqa: BLE001
                count[1] += 1
            time.sleep(0.001)
    return send


def send_all(examples: int, repeat: int, name: str = 'malformed_publisher') -> dict:
    """Publish ``examples`` drawn messages ``repeat`` times on every topic of :func:`topics` from a node
    ``name`` of this process (the ROS domain of the environment); topic -> [published, refused by rclpy]."""
    from boom_tools.faults.graph import FaultNode
    fn = FaultNode(name)
    sent: dict = {}
    try:
        for topic, (typ, qos, strategy) in topics().items():
            pub = fn.publisher(typ, topic, qos)
            _sender(pub, sent.setdefault(topic, [0, 0]), strategy, examples, repeat)()
    finally:
        fn.close()
    return sent


def main(argv=None) -> int:
    """``python -m boom_tools.faults.malformed --examples N --repeat R``: :func:`send_all`, then one
    JSON line ``{topic: [published, refused]}`` on stdout."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--examples', type=int, default=150, help='drawn messages per topic [150]')
    ap.add_argument('--repeat', type=int, default=2, help='times each is published [2]')
    args = ap.parse_args(argv)
    print(json.dumps(send_all(args.examples, args.repeat)), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
