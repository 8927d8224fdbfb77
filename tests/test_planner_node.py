"""boom_planner node as a process: scenario task, /obstacles in, /tcp/trajectory out, replanning, exit codes."""
import itertools
import pathlib

import numpy as np
import pytest
from boom_core.config.schema import node_values
from boom_core.world.distances import point_distances
from boom_core.robot.kinematics import forward_tcp
from boom_core.world.obstacles import ObstacleSet, Pose, Sphere
from boom_ros.obstacle_msgs import obstacles_to_marker_array
from boom_ros.trajectory_msgs import trajectory_from_msg
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from harness import launch_nodes, ros_node  # noqa: F401
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

pytestmark = pytest.mark.graph

PARAMS_FILE = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'boom_planner.yaml'
MODULE = 'boom_planner_node.planner_node'
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture
def scenario(tiny_scenario):
    """A short slew (beta1 +0.15 rad, s2 -0.1 m) from home; obstacles come from the topic."""
    return tiny_scenario


def _publish_obstacles(node, obstacles):
    node.publish('/obstacles', obstacles_to_marker_array(obstacles, Time()), qos=LATCHED)


def _start_planner(launch_nodes, ros_node, path, controller_status):  # noqa: F811
    """The planner on the scenario ``path``, the test node playing its controller (reporting
    ``controller_status``) and publishing one far-away obstacle; (process, /tcp/trajectory collector,
    /planner/status collector)."""
    name = ros_node.node.get_name()
    ros_node.publish(f'/{name}/status', String(data=controller_status), qos=LATCHED)
    traj_col = ros_node.subscribe('/tcp/trajectory', MultiDOFJointTrajectory, qos=LATCHED)
    status = ros_node.subscribe('/planner/status', String, qos=LATCHED)
    proc = launch_nodes(MODULE, params_file=PARAMS_FILE, params={'scenario': str(path), 'wait_for_controller': name})
    ros_node.publisher('/obstacles', MarkerArray, LATCHED)
    ros_node.wait_for_subscribers('/obstacles', 1, timeout=20.0)
    _publish_obstacles(ros_node, ObstacleSet([Sphere(id=3, pose=Pose([0.0, 0.0, -80.0]), radius=0.5)]))
    return proc, traj_col, status


def _trajectories(collector):
    return [trajectory_from_msg(r.msg) for r in collector.items]


def test_planner_publishes_and_replans_continuously_then_exits_cleanly(launch_nodes, ros_node, scenario, model):  # noqa: F811
    path, q0, q1 = scenario
    # the test node plays the controller: the planner waits until that node subscribes and reports
    # a status in which it can follow
    ros_node.publish(f'/{ros_node.node.get_name()}/status', String(data='HOLD'), qos=LATCHED)
    proc = launch_nodes(MODULE, params_file=PARAMS_FILE,
                        params={'scenario': str(path), 'wait_for_controller': ros_node.node.get_name()})
    traj_col = ros_node.subscribe('/tcp/trajectory', MultiDOFJointTrajectory, qos=LATCHED)
    status = ros_node.subscribe('/planner/status', String, qos=LATCHED)
    obstacles = ObstacleSet([Sphere(id=3, pose=Pose([0.0, 0.0, -80.0]), radius=0.5)])
    ros_node.publisher('/obstacles', MarkerArray, LATCHED)
    ros_node.wait_for_subscribers('/obstacles', 1, timeout=20.0)
    _publish_obstacles(ros_node, obstacles)
    traj_col.wait(1, timeout=20.0)
    first = _trajectories(traj_col)[0]
    p0, r0 = forward_tcp(model, q0)
    p1, r1 = forward_tcp(model, q1)
    np.testing.assert_allclose(first.positions[0], p0, atol=1e-9)
    np.testing.assert_allclose(first.positions[-1], p1, atol=1e-9)
    np.testing.assert_allclose(first.state_at(first.t0).R, r0, atol=1e-9)
    np.testing.assert_allclose(first.state_at(first.t0 + first.duration).R, r1, atol=1e-9)
    assert np.abs(first.velocities[0]).max() < 1e-12 and np.abs(first.velocities[-1]).max() < 1e-6
    for arr in (first.positions, first.quaternions, first.velocities, first.accelerations):
        assert np.all(np.isfinite(arr))

    # move the obstacle onto the path ahead of the TCP: a new trajectory must avoid it and
    # agree with its predecessor at its start time
    ahead = first.state_at(first.t0 + 0.6 * first.duration).p
    obstacles.move(3, Pose(ahead + [0.0, 0.0, 0.1]))
    _publish_obstacles(ros_node, obstacles)
    margin = node_values('boom_planner', PARAMS_FILE)['safety_margin']

    def avoided(items):
        last = trajectory_from_msg(items[-1].msg)
        return len(items) >= 2 and point_distances(last.positions, obstacles)[0].min() >= margin

    traj_col.wait(avoided, timeout=20.0)
    trajs = _trajectories(traj_col)
    for prev, new in itertools.pairwise(trajs):
        a, b = prev.state_at(new.t0), new.state_at(new.t0)
        np.testing.assert_allclose(b.p, a.p, rtol=0, atol=1e-6)
        np.testing.assert_allclose(b.v, a.v, rtol=0, atol=1e-6)
    assert any(r.msg.data.startswith(('REPLANNED', 'BLOCKED', 'OK')) for r in status.items)
    assert proc.stop() == 0



def test_planning_waits_until_the_controller_reports_that_it_can_follow(launch_nodes, ros_node, scenario):  # noqa: F811
    """The test node plays a controller that subscribes /tcp/trajectory but reports STALE_INPUT (no
    joint state yet): the planner says it is waiting and publishes nothing; once the status is
    HOLD it plans. (A trajectory planned for a controller that cannot follow it yet would start
    late on the controller's clock.)"""
    path, _, _ = scenario
    name = ros_node.node.get_name()
    status_topic = f'/{name}/status'
    proc, traj_col, status = _start_planner(launch_nodes, ros_node, path, 'STALE_INPUT')
    status.wait(lambda items: any(r.msg.data == f'PLANNING: waiting for {name} (STALE_INPUT)' for r in items),
                timeout=20.0)
    assert not traj_col.items
    ros_node.publish(status_topic, String(data='HOLD'), qos=LATCHED)
    traj_col.wait(1, timeout=20.0)
    assert proc.stop() == 0

def test_a_controller_that_stops_following_the_plan_gets_a_new_plan_from_where_the_boom_stopped(
        launch_nodes, ros_node, scenario, model):  # noqa: F811
    """The test node plays the controller: it follows the first trajectory (OK), then reports
    PATH_TOLERANCE_VIOLATED (it stopped, its trajectory clock stopped: the plan would never end) with
    the boom somewhere along it; the planner plans again, from the measured TCP to the goal. After
    MAX_TOLERANCE_REPLANS such plans the next stop is a fault, not a plan to retry: UNREACHABLE,
    nothing more is published."""
    import time
    from boom_planner_node.planner_node import MAX_TOLERANCE_REPLANS
    from boom_ros.joint_msgs import joint_state_to_msg
    path, q0, q1 = scenario
    name = ros_node.node.get_name()
    proc, traj_col, status = _start_planner(launch_nodes, ros_node, path, 'HOLD')
    traj_col.wait(1, timeout=20.0)
    goal = forward_tcp(model, q1)[0]
    for k in range(1, MAX_TOLERANCE_REPLANS + 1):
        ros_node.publish(f'/{name}/status', String(data='OK'), qos=LATCHED)
        status.wait(lambda items: items[-1].msg.data.startswith('OK'), timeout=20.0)
        n = len(traj_col.items)
        ros_node.publish(f'/{name}/status', String(data='PATH_TOLERANCE_VIOLATED'), qos=LATCHED)
        q_stop = q0 + k / (MAX_TOLERANCE_REPLANS + 2) * (q1 - q0)
        deadline = time.monotonic() + 20.0
        if k == 1:                            # still braking: no plan from there
            moving = np.zeros(12)
            moving[0] = 0.05
            while not status.items[-1].msg.data.endswith('m/s)'):   # 'for the boom to come to rest (... m/s)'
                assert time.monotonic() < deadline, status.items[-1].msg.data
                ros_node.publish('/joint_states', joint_state_to_msg(0.0, q_stop, moving))
                time.sleep(0.05)
            assert 'to come to rest' in status.items[-1].msg.data and len(traj_col.items) == n
        deadline = time.monotonic() + 20.0
        while len(traj_col.items) == n:       # the planner subscribes /joint_states again: publish until it plans
            assert time.monotonic() < deadline, (k, [r.msg.data for r in status.items])
            ros_node.publish('/joint_states', joint_state_to_msg(0.0, q_stop, np.zeros(12)))
            time.sleep(0.05)
        again = _trajectories(traj_col)[-1]
        np.testing.assert_allclose(again.positions[0], forward_tcp(model, q_stop)[0], atol=1e-9)
        np.testing.assert_allclose(again.positions[-1], goal, atol=1e-9)
        assert np.abs(again.velocities[0]).max() < 1e-12                  # from rest, where it stopped
    ros_node.publish(f'/{name}/status', String(data='OK'), qos=LATCHED)
    status.wait(lambda items: items[-1].msg.data.startswith('OK'), timeout=20.0)
    n = len(traj_col.items)
    ros_node.publish(f'/{name}/status', String(data='PATH_TOLERANCE_VIOLATED'), qos=LATCHED)
    status.wait(lambda items: items[-1].msg.data.startswith('UNREACHABLE: the controller stopped following'),
                timeout=20.0)
    ros_node.publish('/joint_states', joint_state_to_msg(0.0, q0, np.zeros(12)))
    status.wait(lambda items: time.monotonic() - items[-1].t > 1.0, timeout=5.0)
    assert len(traj_col.items) == n
    assert proc.stop() == 0


def test_inconsistent_parameters_exit_1_with_the_reason(launch_nodes, scenario):  # noqa: F811
    path, _, _ = scenario
    proc = launch_nodes(MODULE, params_file=PARAMS_FILE, expected_returncodes=(1,),
                        params={'scenario': str(path), 'safety_margin': 2.0, 'd0': 1.0})
    assert proc.wait_for_exit(timeout=20.0) == 1
    assert 'safety_margin' in proc.output


def test_a_goal_beyond_reach_is_reported_unreachable_and_nothing_is_published(launch_nodes, ros_node):  # noqa: F811
    """config/scenarios/unreachable_goal.yaml (30.4 m from the base, the reach is 27.64 m): the status
    says UNREACHABLE with the reason, as the other statuses are published, and no trajectory comes."""
    path = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'scenarios' / 'unreachable_goal.yaml'
    proc, traj_col, status = _start_planner(launch_nodes, ros_node, path, 'HOLD')
    status.wait(lambda items: any(r.msg.data.startswith('UNREACHABLE: ') for r in items), timeout=30.0)
    text = next(r.msg.data for r in status.items if r.msg.data.startswith('UNREACHABLE: '))
    assert text == ('UNREACHABLE: goal unreachable: the goal is 30.40 m from the base, beyond the reach '
                    'of 27.64 m'), text
    # the planner itself reports, after being UNREACHABLE, that it has published no trajectory (WARN)

    def unreachable_report(items):
        return [st for r in items for st in r.msg.status
                if st.name == '/boom_planner' and st.message.startswith('UNREACHABLE: ')]
    diags = ros_node.collect('/diagnostics', DiagnosticArray, lambda items: bool(unreachable_report(items)),
                             timeout=30.0)
    report = unreachable_report(diags)[0]
    assert {kv.key: kv.value for kv in report.values}['trajectories'] == '0'
    assert report.level == DiagnosticStatus.WARN
    assert not traj_col.items
    assert all(r.msg.data.startswith(('PLANNING: waiting', 'UNREACHABLE: ')) for r in status.items), \
        [r.msg.data for r in status.items]
    assert proc.stop() == 0


def test_a_restarted_planner_lets_the_active_trajectory_finish_then_plans_from_the_measured_state():
    """resume_decision: fresh start (no status, HOLD) plans as usual; a controller that follows a
    trajectory this process did not make is waited for; once it is done (or holds without it), DONE at
    the goal, else a plan from where the boom is."""
    from boom_planner_node.planner_node import AT_GOAL, resume_decision
    goal = np.array([10.0, 0.0, 5.0])
    assert resume_decision(None, False, False, None, goal) == 'normal'
    assert resume_decision('HOLD', False, False, goal, goal) == 'normal'
    assert resume_decision('OK', True, False, goal, goal) == 'normal'          # its own trajectory
    assert resume_decision('OK', False, False, goal, goal) == 'wait'
    assert resume_decision('DECELERATE_NEAR_OBSTACLE', False, True, goal, goal) == 'wait'
    assert resume_decision('TRAJECTORY_DONE', False, True, None, goal) == 'wait'  # no joint state yet
    assert resume_decision('TRAJECTORY_DONE', False, True, goal + [0.5 * AT_GOAL, 0, 0], goal) == 'done'
    assert resume_decision('TRAJECTORY_DONE', False, True, goal + [2 * AT_GOAL, 0, 0], goal) == 'plan'
    # a restarted controller holds without the plan: plan again from where the boom is
    assert resume_decision('HOLD', False, True, goal + [1.0, 0, 0], goal) == 'plan'
    assert resume_decision('STALE_INPUT', False, True, goal + [1.0, 0, 0], goal) == 'wait'
    # the controller stopped following the plan (path tolerance): plan again from where it stopped
    assert resume_decision('PATH_TOLERANCE_VIOLATED', False, True, goal + [1.0, 0, 0], goal) == 'plan'
    assert resume_decision('PATH_TOLERANCE_VIOLATED', False, True, None, goal) == 'wait'
    # ... once the boom has come to rest (a plan from where it brakes would start off where it stops)
    assert resume_decision('PATH_TOLERANCE_VIOLATED', False, True, goal + [1.0, 0, 0], goal, at_rest=False) == 'wait'
    assert resume_decision('TRAJECTORY_DONE', False, True, goal, goal, at_rest=False) == 'wait'


def test_a_global_path_is_refused_when_not_finite_too_short_or_beyond_the_boom_s_reach(model):
    """A finite 1e308 m coordinate (fault 7 drew one) is no path of this boom: before this check such a
    path replaced the finished task's and the planner dropped its goal."""
    from boom_core.planning.reachability import reach_radius
    from boom_planner_node.planner_node import path_positions
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path

    def path(points):
        msg = Path()
        for p in points:
            ps = PoseStamped()
            ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = p
            msg.poses.append(ps)
        return msg
    reach = reach_radius(model)
    good = [[10.0, 0.0, 5.0], [12.0, 1.0, 6.0]]
    np.testing.assert_allclose(path_positions(path(good), reach), good)
    with pytest.raises(ValueError, match='beyond twice its reach'):
        path_positions(path([*good, [0.0, 0.0, 1e308]]), reach)
    with pytest.raises(ValueError, match='finite'):
        path_positions(path([*good, [0.0, float('nan'), 0.0]]), reach)
    with pytest.raises(ValueError, match='>= 2'):
        path_positions(path(good[:1]), reach)
