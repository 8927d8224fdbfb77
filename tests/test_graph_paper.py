"""The paper scenario on the real node graph (issue 8): `boom launch`, recorded, judged from the MCAP.

Every node runs as its own process (drive, proximity sensors, controller, planner, obstacle
publisher, joystick) with the params files of config/, exactly as `make demo` runs them; the
launcher records every topic. The run lasts until the controller has finished the trajectory (a
loaded machine makes it longer: brakes on stale inputs stop the trajectory clock), then the launcher
gets SIGINT as from a user's Ctrl-C. The recording is read back and judged by the same
boom_core.simulation.metrics code as the lockstep simulation. Collision free and at the goal are the
hard requirements; the tracking bounds here (RMS <= 40 mm, max <= 300 mm) are looser than the
lockstep ones because transport delays, timer jitter and a shared 2-core machine act on the graph
(the figures of quiet and loaded runs are in docs/benchmarks.md, not asserted here).
"""
import sys
import time

import numpy as np
import pytest
from harness import NodeProcess, TestNode
from boom_ros.node_utils import LATCHED_QOS
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from boom_core.robot.kinematics import Kinematics
from boom_core.simulation.metrics import summarize
from boom_core.robot.model import load_model
from boom_core.world.scenario import load_scenario
from boom_core.simulation.lockstep import goal_pose
from boom_tools.report import read_mcap

#: s, upper bound of the whole run: on a quiet machine the motion takes ~41 s after the planner is up;
#: on a loaded one brakes on stale inputs stop the trajectory clock and the run takes longer
MAX_DURATION = 240.0
#: s the controller must report TRAJECTORY_DONE without interruption before the run is stopped
SETTLE = 3.0
#: s, largest gap allowed in the recorded /joint_states and /drive/command streams during the run: a
#: longer one means a node stopped working (the controller's and the drive's timeouts are 0.1 s)
MAX_GAP = 1.0
pytestmark = pytest.mark.graph


def _settled(items) -> bool:
    """The controller's status (published on change and republished periodically) has been
    TRAJECTORY_DONE without interruption for SETTLE s."""
    i = len(items)
    while i > 0 and items[i - 1].msg.data == 'TRAJECTORY_DONE':
        i -= 1
    return i < len(items) and time.monotonic() - items[i].t >= SETTLE


@pytest.fixture(scope='module')
def recording(tmp_path_factory):
    bag = tmp_path_factory.mktemp('graph') / 'paper_graph.mcap'
    launch = NodeProcess(cmd=[sys.executable, '-m', 'boom_tools.cli', 'launch', '--scenario', 'paper',
                              '--duration', str(MAX_DURATION), '-o', str(bag)], name='launch')
    launch.start()
    watcher = TestNode('graph_watcher')
    try:
        status = watcher.subscribe('/boom_controller/status', String, LATCHED_QOS)
        # the graph comes up: the controller commands the drive, the drive publishes joint states
        watcher.wait_for_publishers('/drive/command', 1, timeout=30.0)
        watcher.wait_for_subscribers('/drive/command', 1, timeout=30.0)
        first = watcher.collect('/joint_states', JointState, 1, timeout=30.0)
        commands = watcher.collect('/drive/command', JointTrajectory, 5, timeout=30.0)
        # the run ends when the controller has finished the trajectory and stayed done (SIGINT to the
        # launcher, as a user's Ctrl-C: every node stops cleanly); MAX_DURATION bounds it
        status.wait(_settled, timeout=MAX_DURATION)
        code = launch.stop(sigterm_timeout=20.0)
    finally:
        watcher.close()
        if launch.running:
            launch.stop()
    return bag, code, launch.output, first, commands


def _largest_gap(stamps, t_from: float, t_to: float) -> float:
    """Largest interval [s] between successive stamps within [t_from, t_to] (the ends included)."""
    s = np.asarray(stamps, float)
    s = np.concatenate(([t_from], s[(s > t_from) & (s < t_to)], [t_to]))
    return float(np.max(np.diff(s)))


def test_the_launch_brings_every_node_up_and_down_cleanly(recording):
    bag, code, output, first, commands = recording
    assert code == 0, output[-3000:]
    assert len(first[0].msg.name) == 12 and len(commands) >= 5
    for node in ('drive', 'proximity', 'controller', 'planner', 'obstacles', 'joy'):
        assert f'started {node}' in output
    assert 'LOST' not in output, output[-2000:]
    assert bag.exists() and bag.stat().st_size > 0


def test_the_recorded_paper_run_is_collision_free_reaches_the_goal_and_tracks(recording):
    bag = recording[0]
    model = load_model()
    scenario = load_scenario('paper', model)
    log = read_mcap(bag, 'paper')
    assert log.setpoints and log.obstacles and log.trajectories
    gp, gr = goal_pose(model, scenario, Kinematics(model))
    s = summarize(model, log, gp, gr, scenario.safety_margin, allowed_contacts=scenario.allowed_contacts)
    assert s.collision_samples == 0 and s.min_boom_clearance_m >= scenario.safety_margin, s
    assert s.goal_reached, s
    # the recording holds the whole motion: joint states from before its start to after the goal
    t0 = log.trajectories[0][1].t0
    assert log.t_state[0] <= t0 and log.t_state[-1] >= t0 + s.duration_s, (log.t_state[0], log.t_state[-1], s)
    assert _largest_gap(log.t_state, t0, t0 + s.duration_s) <= MAX_GAP
    assert s.tracking_rms_m <= 40e-3 and s.tracking_max_m <= 300e-3, s
    assert s.orientation_tracking_max_deg <= 5.0, s
    # obstacle 1 moved to 1' during the run and the recording shows it
    p_first = log.obstacles[0][1].get(1).pose.position
    p_last = log.obstacles[-1][1].get(1).pose.position
    assert np.linalg.norm(p_last - p_first) > 5.0


def test_every_drive_command_was_finite_and_inside_the_limits_throughout_the_run(recording):
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message
    model = load_model()
    stamps = []
    with open(recording[0], 'rb') as fh:
        for _, _, message in make_reader(fh).iter_messages(topics=['/drive/command']):
            cmd = deserialize_message(message.data, JointTrajectory)
            point = cmd.points[0]
            q, qd, qdd = (np.asarray(v, float) for v in (point.positions, point.velocities, point.accelerations))
            assert np.all(np.isfinite(np.concatenate((q, qd, qdd))))
            assert np.all(q >= model.q_min) and np.all(q <= model.q_max), q
            assert np.all(np.abs(qd) <= model.qd_max * (1 + 1e-9)), qd
            assert np.all(np.abs(qdd) <= model.qdd_max * (1 + 1e-9)), qdd
            stamps.append(cmd.header.stamp.sec + 1e-9 * cmd.header.stamp.nanosec)
    # commands flowed during the whole run, not only at its start
    assert len(stamps) >= 2 and _largest_gap(stamps, stamps[0], stamps[-1]) <= MAX_GAP
