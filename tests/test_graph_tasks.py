"""Issue 15's task classes on the real node graph: `boom launch` of a scenario, recorded, judged from the MCAP.

* ``unreachable_goal``: the goal lies beyond the boom's reach; the planner node says UNREACHABLE with
  the reason before anything moves, publishes no trajectory, and the boom stays at its start.
* ``rotate_in_place``: the brush turns by exactly pi about its own axis where it is; the recorded
  setpoints turn about one axis (the rule at pi), the TCP stays where it is, the goal is reached.
* ``hold_dodge``: the goal is the start pose (a hold); a sphere descends onto the boom and stops
  0.28 m above where arm3 started; the TCP holds while the controller's self-motion moves the boom
  away (paper eq. 4).

As tests/test_graph_paper.py: every node its own process with the params files of config/, the launcher
records every topic, the run is stopped with SIGINT once the task is over, and the recording is judged
by the same boom_core.simulation.metrics code as the lockstep simulation (looser bounds than the
lockstep's: transport, timer jitter and a shared machine act on the graph).
"""
import sys
import time

import numpy as np
import pytest
from harness import NodeProcess, TestNode
from boom_ros.node_utils import LATCHED_QOS
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from boom_core.geometry.orientation import log_so3
from boom_core.robot.kinematics import Kinematics
from boom_core.robot.model import load_model
from boom_core.simulation.metrics import summarize, tcp_poses
from boom_core.simulation.lockstep import goal_pose
from boom_core.world.scenario import load_scenario
from boom_tools.report import read_mcap

#: s, upper bound of a run (the in-place turn takes 11.5 s once the planner is up; a loaded machine longer)
MAX_DURATION = 180.0
#: s a final state must hold before the run is stopped
SETTLE = 3.0
#: m/s, TCP speed below which the boom counts as at rest when a run is stopped (half the judged rest speed)
REST_SPEED = 0.5e-3
pytestmark = pytest.mark.graph


def _held(items, value: str) -> bool:
    """The last messages have been ``value`` without interruption for SETTLE s."""
    i = len(items)
    while i > 0 and items[i - 1].msg.data == value:
        i -= 1
    return i < len(items) and time.monotonic() - items[i].t >= SETTLE


def _run(tmp_path_factory, scenario: str, until):
    """Launch the graph on ``scenario``, wait for ``until(planner_status, controller_status, watcher)``,
    stop it; (bag, exit code, output, planner statuses)."""
    bag = tmp_path_factory.mktemp('graph') / f'{scenario}_graph.mcap'
    launch = NodeProcess(cmd=[sys.executable, '-m', 'boom_tools.cli', 'launch', '--scenario', scenario,
                              '--duration', str(MAX_DURATION), '-o', str(bag)], name='launch')
    launch.start()
    watcher = TestNode('tasks_watcher')
    try:
        planner = watcher.subscribe('/planner/status', String, LATCHED_QOS)
        controller = watcher.subscribe('/boom_controller/status', String, LATCHED_QOS)
        watcher.collect('/joint_states', JointState, 1, timeout=60.0)
        until(planner, controller, watcher)
        code = launch.stop(sigterm_timeout=20.0)
        texts = [r.msg.data for r in planner.items]
    finally:
        watcher.close()
        if launch.running:
            launch.stop()
    return bag, code, launch.output, texts


def _finished(planner_prefix: str, controller_state: str):
    """Wait until the planner has said ``planner_prefix`` and the controller has held
    ``controller_state`` for SETTLE s."""
    def until(planner, controller, watcher):
        planner.wait(lambda items: any(r.msg.data.startswith(planner_prefix) for r in items), timeout=MAX_DURATION)
        controller.wait(lambda items: _held(items, controller_state), timeout=MAX_DURATION)
    return until


@pytest.fixture(scope='module')
def hold_run(tmp_path_factory):
    from boom_ros.obstacle_msgs import apply_marker_array
    from boom_core.world.obstacles import ObstacleSet
    from visualization_msgs.msg import MarkerArray
    final = np.array([10.8, -4.6, 10.3])          # the sphere at the end of hold_dodge's timeline

    def landed(items):          # each /obstacles array is the complete set
        if not items:
            return False
        world, _ = apply_marker_array(ObstacleSet(), items[-1].msg)
        return 1 in world and np.allclose(world.get(1).pose.position, final, atol=1e-6)

    def until(planner, controller, watcher):
        obstacles = watcher.subscribe('/obstacles', MarkerArray, LATCHED_QOS)
        states = watcher.subscribe('/joint_states', JointState)
        _finished('DONE: ', 'TRAJECTORY_DONE')(planner, controller, watcher)
        obstacles.wait(landed, timeout=MAX_DURATION)
        # the self-motion dodges hardest as the sphere arrives: the run is over once the boom has come
        # to rest after the landing (a loaded machine: still 3 mm/s 3 s after it), not at a fixed time
        states.wait(_at_rest_for(SETTLE, load_model()), timeout=MAX_DURATION)
    return _run(tmp_path_factory, 'hold_dodge', until)


def _at_rest_for(period: float, model, speed: float = REST_SPEED):
    """A /joint_states predicate: the TCP speed ||J_lin qd|| of the newest message has stayed below
    ``speed`` [m/s] for ``period`` s of messages received from the first call on."""
    from boom_ros.joint_msgs import joint_state_from_msg
    kin = Kinematics(model)
    since = [None]

    def pred(items) -> bool:
        if not items:
            return False
        sample = joint_state_from_msg(items[-1].msg)
        kin.update(sample.q)
        if since[0] is None or np.linalg.norm(kin.jacobian_tcp()[:3] @ sample.qd) > speed:
            since[0] = items[-1].t
        return items[-1].t - since[0] >= period
    return pred


@pytest.fixture(scope='module')
def unreachable_run(tmp_path_factory):
    return _run(tmp_path_factory, 'unreachable_goal', _finished('UNREACHABLE: ', 'HOLD'))


@pytest.fixture(scope='module')
def rotate_run(tmp_path_factory):
    return _run(tmp_path_factory, 'rotate_in_place', _finished('DONE: ', 'TRAJECTORY_DONE'))


def test_an_unreachable_goal_on_the_graph_is_reported_before_any_motion_and_nothing_moves(unreachable_run):
    bag, code, output, texts = unreachable_run
    assert code == 0, output[-3000:]
    assert texts and all(t.startswith(('PLANNING: waiting', 'UNREACHABLE: ')) for t in texts), texts
    assert texts[-1] == ('UNREACHABLE: goal unreachable: the goal is 30.40 m from the base, beyond the reach '
                         'of 27.64 m'), texts[-1]
    model = load_model()
    scenario = load_scenario('unreachable_goal', model)
    log = read_mcap(bag, 'unreachable_goal')
    assert not log.trajectories and log.t_state
    t, q, qd = log.arrays()
    pos, _, _ = tcp_poses(model, q, qd)
    kin = Kinematics(model)
    kin.update(scenario.q_start)
    assert np.linalg.norm(pos - kin.tcp_position(), axis=1).max() <= 5e-3      # held at the start
    gp, gr = goal_pose(model, scenario, kin)
    s = summarize(model, log, gp, gr, scenario.safety_margin, allowed_contacts=scenario.allowed_contacts)
    assert s.collision_samples == 0 and not s.goal_reached and s.trajectories_received == 0, s


def test_a_half_turn_in_place_on_the_graph_turns_about_one_axis_and_the_tcp_stays(rotate_run):
    bag, code, output, texts = rotate_run
    assert code == 0, output[-3000:]
    assert texts[-1] == 'DONE: goal reached' and not [t for t in texts if t.startswith(('BLOCKED', 'UNREACHABLE'))]
    model = load_model()
    scenario = load_scenario('rotate_in_place', model)
    log = read_mcap(bag, 'rotate_in_place')
    gp, gr = goal_pose(model, scenario, Kinematics(model))
    s = summarize(model, log, gp, gr, scenario.safety_margin, allowed_contacts=scenario.allowed_contacts)
    assert s.collision_samples == 0 and s.goal_reached, s
    # quiet graph run: 0.13 deg; a loaded machine (load 8, 9 STALE_INPUT brakes of the controller) 6.4 deg
    assert s.orientation_tracking_max_deg <= 10.0, s
    t, q, qd = log.arrays()
    pos, _, _ = tcp_poses(model, q, qd)
    assert np.linalg.norm(pos - gp, axis=1).max() <= 50e-3                    # the TCP stays where it is
    kin = Kinematics(model)
    kin.update(scenario.q_start)
    r0 = kin.tcp_rotation()
    tool_axis = r0[:, 0] if r0[np.argmax(np.abs(r0[:, 0])), 0] > 0 else -r0[:, 0]
    rel = np.array([log_so3(r @ r0.T) for _, _, r in log.setpoints])
    ang = np.linalg.norm(rel, axis=1)
    inner = (ang > 0.1) & (ang < np.pi - 0.1)
    assert inner.sum() > 10
    np.testing.assert_allclose(rel[inner] / ang[inner, None], np.broadcast_to(tool_axis, rel[inner].shape),
                               atol=1e-6)
    assert ang.max() == pytest.approx(np.pi, abs=1e-6)


def test_holding_the_start_pose_on_the_graph_the_boom_dodges_a_descending_sphere(hold_run):
    from boom_core.world.distances import capsule_clearance
    bag, code, output, texts = hold_run
    assert code == 0, output[-3000:]
    assert texts[-1] == 'DONE: goal reached', texts
    model = load_model()
    scenario = load_scenario('hold_dodge', model)
    log = read_mcap(bag, 'hold_dodge')
    kin = Kinematics(model)
    gp, gr = goal_pose(model, scenario, kin)
    s = summarize(model, log, gp, gr, scenario.safety_margin, allowed_contacts=scenario.allowed_contacts)
    assert s.collision_samples == 0 and s.goal_reached, s
    t, q, qd = log.arrays()
    pos, _, _ = tcp_poses(model, q, qd)
    assert np.linalg.norm(pos - gp, axis=1).max() <= 50e-3                    # the TCP holds
    world = log.obstacles[-1][1]
    assert np.allclose(world.get(1).pose.position, [10.8, -4.6, 10.3])        # the sphere has landed
    kin.update(scenario.q_start)
    unmoved = capsule_clearance(*kin.link_capsules(), world).minimum
    kin.update(q[-1])
    moved = capsule_clearance(*kin.link_capsules(), world).minimum
    assert moved >= unmoved + 0.2, (unmoved, moved)                           # the boom moved away
