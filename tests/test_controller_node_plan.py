"""boom_controller follows a /tcp/trajectory through its topics (a kinematic drive in the test node).

The test node plays drive and sensors: it feeds every received /drive/command back as the next
/joint_states (a perfect drive) and publishes "nothing in range" on /proximity. The controller
must track the published trajectory, publish the setpoint it tracks, and end at its final pose.
"""
import pathlib
import threading

import numpy as np
import pytest
from boom_core.world.proximity import no_obstacles
from boom_core.robot.kinematics import Kinematics
from boom_core.geometry.orientation import Geodesic
from boom_core.planning.spline import BezierSpline
from boom_core.planning.tcp_trajectory import TcpTrajectory
from boom_core.planning.timing import TcpLimits, plan_time_law
from boom_ros.joint_msgs import command_from_msg, joint_state_to_msg
from boom_ros.proximity_msgs import proximity_to_msg
from boom_ros.trajectory_msgs import trajectory_to_msg
from geometry_msgs.msg import PoseStamped
from harness import launch_nodes, ros_node  # noqa: F401
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

pytestmark = pytest.mark.graph
PARAMS_FILE = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'boom_controller.yaml'
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class EchoDrive:
    """Publishes /joint_states = the last /drive/command, position and velocity (every 4 ms), and an
    empty /proximity. (A drive reporting zero velocity while it moves made the controller lag the
    plan by up to 0.25 m on a loaded machine: its damping and drift correction acted on a false
    standstill, and the path tolerances stop such a chase.)"""

    def __init__(self, node, model):
        self.node, self.kin = node, Kinematics(model)
        self.q = np.array(model.q_home)
        self.qd = np.zeros(12)
        self.free = no_obstacles(len(model.sensors))
        self.stuck = False          # True: the boom stays where it is (a jammed drive), at rest
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.commands = node.subscribe('/drive/command', JointTrajectory, qos=10)
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        t = 0.0
        while not self._stop.wait(0.004):
            t += 0.004
            with self.commands.cond:
                last = self.commands.items[-1].msg if self.commands.items else None
            with self._lock:
                if self.stuck:
                    self.qd = np.zeros(12)
                elif last is not None:
                    cmd = command_from_msg(last)
                    self.q, self.qd = np.array(cmd.q), np.array(cmd.qd)
                q, qd = self.q.copy(), self.qd.copy()
            self.node.publish('/joint_states', joint_state_to_msg(t, q, qd))
            self.kin.update(q)
            self.node.publish('/proximity', proximity_to_msg(t, self.kin.sensor_points(), self.free))

    def start(self):
        self._thread.start()
        return self

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=5.0)


def _trajectory(model, t0, q=None):
    """0.6 m up and 0.3 m sideways from the TCP pose at ``q`` (default: home) with a 20 deg turn, under
    the TCP limits."""
    kin = Kinematics(model)
    kin.update(model.q_home if q is None else q)
    p0, r0 = kin.tcp_position(), kin.tcp_rotation()
    nodes = p0 + np.outer(np.linspace(0.0, 1.0, 6), [0.0, 0.3, 0.6])
    c, s = np.cos(np.radians(20.0)), np.sin(np.radians(20.0))
    r1 = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ r0
    spline = BezierSpline.from_nodes(nodes)
    geo = Geodesic.between(r0, r1)
    law = plan_time_law(spline, TcpLimits.from_norm_limits(0.3, 0.2, 0.2, 0.2), geo.angle, t0=t0)
    return TcpTrajectory.from_plan(spline, law, geo, 0.1)


def _holding_controller(launch_nodes, ros_node, model):  # noqa: F811
    """The controller node with the echo drive running, once it reports HOLD: (process, drive, status)."""
    proc = launch_nodes('boom_controller_node.controller_node', params_file=PARAMS_FILE)
    ros_node.publisher('/joint_states', JointState)
    ros_node.publisher('/proximity', PointCloud2)
    drive = EchoDrive(ros_node, model)
    status = ros_node.subscribe('/boom_controller/status', String, qos=LATCHED)
    ros_node.wait_for_subscribers('/joint_states', timeout=20.0)
    drive.start()
    try:
        status.wait(lambda items: bool(items) and items[-1].msg.data == 'HOLD', 20.0)
    except BaseException:
        drive.stop()
        raise
    return proc, drive, status


def test_controller_tracks_a_published_trajectory_and_ends_at_its_final_pose(launch_nodes, ros_node, model):  # noqa: F811
    setpoints = ros_node.subscribe('/boom_controller/setpoint', PoseStamped, qos=10)
    proc, drive, status = _holding_controller(launch_nodes, ros_node, model)
    try:
        now = ros_node.node.get_clock().now().nanoseconds * 1e-9
        traj = _trajectory(model, now + 0.5)
        ros_node.publish('/tcp/trajectory', trajectory_to_msg(traj), qos=LATCHED, wait_for_subscribers=1)
        status.wait(lambda items: bool(items) and items[-1].msg.data == 'TRAJECTORY_DONE',
                    traj.duration + 20.0)
        # the published setpoints are samples of the trajectory (the clock may lag, never lead)
        for r in setpoints.items[-50:]:
            p = r.msg.pose.position
            assert np.min(np.linalg.norm(traj.positions - [p.x, p.y, p.z], axis=1)) < 0.05
        kin = Kinematics(model)
        deadline = ros_node.node.get_clock().now().nanoseconds * 1e-9 + 5.0
        while True:   # the echo drive converges within a few control periods
            with drive._lock:
                kin.update(drive.q)
            err = np.linalg.norm(kin.tcp_position() - traj.positions[-1])
            if err < 2e-3 or ros_node.node.get_clock().now().nanoseconds * 1e-9 > deadline:
                break
            drive._stop.wait(0.05)
        assert err < 5e-3, err   # the echo drive lags by its 4 ms publishing period
    finally:
        drive.stop()
    assert proc.stop() == 0


def _shifted_trajectory(model, t0, offset):
    """:func:`_trajectory` moved by ``offset`` [m]: it does not start at the TCP."""
    kin = Kinematics(model)
    kin.update(model.q_home)
    nodes = kin.tcp_position() + np.asarray(offset) + np.outer(np.linspace(0.0, 1.0, 6), [0.0, 0.3, 0.6])
    spline = BezierSpline.from_nodes(nodes)
    geo = Geodesic.between(kin.tcp_rotation(), kin.tcp_rotation())
    law = plan_time_law(spline, TcpLimits.from_norm_limits(0.3, 0.2, 0.2, 0.2), geo.angle, t0=t0)
    return TcpTrajectory.from_plan(spline, law, geo, 0.1)


def test_a_first_trajectory_that_does_not_start_at_the_tcp_is_refused_and_the_boom_holds(
        launch_nodes, ros_node, model):  # noqa: F811
    """A restarted controller gets its predecessor's latched plan, which starts where the boom was
    long ago: following it would pull the boom back along the path. Refused beyond max_start_offset
    (0.1 m): HOLD, counted; a plan that starts at the TCP is then followed."""
    proc, drive, status = _holding_controller(launch_nodes, ros_node, model)
    try:
        now = ros_node.node.get_clock().now().nanoseconds * 1e-9
        far = _shifted_trajectory(model, now + 0.2, [1.0, 0.0, 0.0])
        before = len(status.items)
        ros_node.publish('/tcp/trajectory', trajectory_to_msg(far), qos=LATCHED, wait_for_subscribers=1)
        drive._stop.wait(1.5)
        since = [r.msg.data for r in status.items[before:]]
        assert 'OK' not in since, f'the far plan was followed: statuses since it {since}'
        # (a late joint state of this test's own echo drive on a loaded machine shows as STALE_INPUT
        # meanwhile; holding is the status again once the inputs are fresh)
        status.wait(lambda items: items[-1].msg.data == 'HOLD', 5.0)
        with drive._lock:
            q_held = drive.q.copy()
        np.testing.assert_allclose(q_held, model.q_home, atol=1e-3)   # it did not move towards it
        now = ros_node.node.get_clock().now().nanoseconds * 1e-9
        ros_node.publish('/tcp/trajectory', trajectory_to_msg(_trajectory(model, now + 0.2)), qos=LATCHED)
        status.wait(lambda items: bool(items) and items[-1].msg.data == 'OK', 20.0)
    finally:
        drive.stop()
    assert proc.stop() == 0
    assert 'refused (holding): it starts 1.000 m from the measured TCP' in proc.output


def test_a_controller_stopped_by_its_path_tolerance_takes_a_new_plan_from_where_the_boom_stopped(
        launch_nodes, ros_node, model):  # noqa: F811
    """The drive jams mid-trajectory: the controller stops (PATH_TOLERANCE_VIOLATED, its trajectory
    clock stands still). The drive works again and a new plan from the measured TCP arrives (the
    planner's answer): the controller follows it at once (a plan queued behind the stopped one would
    wait for that clock forever) and finishes it."""
    proc, drive, status = _holding_controller(launch_nodes, ros_node, model)
    try:
        now = ros_node.node.get_clock().now().nanoseconds * 1e-9
        first = _trajectory(model, now + 0.2)
        ros_node.publish('/tcp/trajectory', trajectory_to_msg(first), qos=LATCHED, wait_for_subscribers=1)
        status.wait(lambda items: bool(items) and items[-1].msg.data == 'OK', 20.0)
        drive._stop.wait(0.5)
        drive.stuck = True
        items = status.wait(lambda items: bool(items) and items[-1].msg.data == 'PATH_TOLERANCE_VIOLATED', 20.0)
        stopped_at = len(items) - 1
        drive._stop.wait(0.5)
        since = [i.msg.data for i in status.items[stopped_at:]]
        assert 'OK' not in since, f'the stop is latched: statuses since it {since}'
        # (a late joint state of this test's own echo drive on a loaded machine shows as STALE_INPUT
        # meanwhile; the latched stop is the status again once the inputs are fresh)
        status.wait(lambda items: items[-1].msg.data == 'PATH_TOLERANCE_VIOLATED', 5.0)
        with drive._lock:
            q_stop = drive.q.copy()
        kin = Kinematics(model)
        kin.update(q_stop)
        p_stop = kin.tcp_position()
        drive.stuck = False                   # it works again: it goes where the commands are
        drive._stop.wait(0.3)
        with drive._lock:
            kin.update(drive.q)
        # the commands are where the boom stopped, not up to max_lead ahead (it would lurch there)
        assert np.linalg.norm(kin.tcp_position() - p_stop) < 0.01
        now = ros_node.node.get_clock().now().nanoseconds * 1e-9
        with drive._lock:
            again = _trajectory(model, now + 0.2, drive.q.copy())
        ros_node.publish('/tcp/trajectory', trajectory_to_msg(again), qos=LATCHED)
        status.wait(lambda items: items[-1].msg.data == 'TRAJECTORY_DONE', again.duration + 20.0)
        with drive._lock:
            kin.update(drive.q)
        assert np.linalg.norm(kin.tcp_position() - again.positions[-1]) < 0.02
    finally:
        drive.stop()
    assert proc.stop() == 0
