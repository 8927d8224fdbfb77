"""The paper scenario on the real node graph (issue 8): `boom launch`, recorded, judged from the MCAP.

Every node runs as its own process (drive, proximity sensors, controller, planner, obstacle
publisher, joystick) with the params files of config/, exactly as `make demo` runs them; the
launcher records every topic. The recording is then read back and judged by the same
boom_core.metrics code as the lockstep simulation. Bounds for the real graph (transport delays,
timer jitter, a shared 2-core machine) are looser than the lockstep ones and stated here:
tracking RMS <= 40 mm and max <= 300 mm. Measured on this machine (docs/benchmarks.md): RMS
1.9-3.3 mm and max 8.6-16 mm in three runs of the final code, up to RMS 7.2 mm / max 75 mm in runs
with a 50-150 ms stall of every process; an earlier run had a 0.1-0.16 s stall of every process at once
(all topics show the gap), the drive timed out and held, and the recovery gave RMS 29.7 mm and
max 189 mm - still collision free and at the goal, which are the hard requirements here.
"""
import sys

import numpy as np
import pytest
from harness import NodeProcess, TestNode
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from boom_core.kinematics import Kinematics
from boom_core.metrics import summarize
from boom_core.model import load_model
from boom_core.scenario import load_scenario
from boom_core.sim import goal_pose
from boom_tools.report import read_mcap

DURATION = 60.0   # s: the motion takes ~41 s after the planner is up, then it settles (margin for load)
pytestmark = pytest.mark.graph


@pytest.fixture(scope='module')
def recording(tmp_path_factory):
    bag = tmp_path_factory.mktemp('graph') / 'paper_graph.mcap'
    launch = NodeProcess(cmd=[sys.executable, '-m', 'boom_tools.cli', 'launch', '--scenario', 'paper',
                              '--duration', str(DURATION), '-o', str(bag)], name='launch')
    launch.start()
    watcher = TestNode('graph_watcher')
    try:
        # the graph comes up: the controller commands the drive, the drive publishes joint states
        watcher.wait_for_publishers('/drive/command', 1, timeout=30.0)
        watcher.wait_for_subscribers('/drive/command', 1, timeout=30.0)
        first = watcher.collect('/joint_states', JointState, 1, timeout=30.0)
        commands = watcher.collect('/drive/command', JointTrajectory, 5, timeout=30.0)
        code = launch.wait_for_exit(timeout=DURATION + 60.0)
    finally:
        watcher.close()
        if launch.running:
            launch.stop()
    return bag, code, launch.output, first, commands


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
    assert len(log.t_state) > 200 * (DURATION - 10) and log.setpoints and log.obstacles
    gp, gr = goal_pose(model, scenario, Kinematics(model))
    s = summarize(model, log, gp, gr, scenario.safety_margin)
    assert s.collision_samples == 0 and s.min_boom_clearance_m >= scenario.safety_margin, s
    assert s.goal_reached, s
    assert s.tracking_rms_m <= 40e-3 and s.tracking_max_m <= 300e-3, s
    assert s.orientation_tracking_max_deg <= 5.0, s
    # obstacle 1 moved to 1' during the run and the recording shows it
    p_first = log.obstacles[0][1].get(1).pose.position
    p_last = log.obstacles[-1][1].get(1).pose.position
    assert np.linalg.norm(p_last - p_first) > 5.0


def test_nothing_non_finite_reached_the_drive(recording):
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message
    with open(recording[0], 'rb') as fh:
        n = 0
        for _, _, message in make_reader(fh).iter_messages(topics=['/drive/command']):
            point = deserialize_message(message.data, JointTrajectory).points[0]
            values = np.concatenate((point.positions, point.velocities, point.accelerations))
            assert np.all(np.isfinite(values))
            n += 1
    assert n > 400 * (DURATION - 10)
