"""``boom launch``: config parsing, graph up and recorded, SIGINT -> all down with 0, a killed node -> non-zero."""
import os
import re
import signal
import sys

import pytest
from boom_tools.launcher import (
    LaunchConfigError,
    load_launch_config,
    node_command,
    scenario_path,
    select_nodes,
)
from boom_tools.process import mapped_shm_segments, remove_shm_segments
from harness import NodeProcess, ros_node  # noqa: F401
from mcap.reader import make_reader
from sensor_msgs.msg import Joy


def test_the_repository_launch_file_lists_the_whole_graph_and_selection_checks_names():
    cfg = load_launch_config()
    assert {(n.package, n.executable) for n in cfg.nodes} >= {
        ('boom_planner_node', 'planner_node'), ('boom_controller_node', 'controller_node'),
        ('proximity_sensor_sim', 'proximity_node'), ('hydraulic_drive_sim', 'drive_node'),
        ('boom_teleop', 'obstacle_publisher'), ('boom_teleop', 'joy_teleop')}
    assert [n.name for n in select_nodes(cfg.nodes, only=['joy', 'obstacles'])] == ['obstacles', 'joy']
    assert 'joy' not in [n.name for n in select_nodes(cfg.nodes, exclude=['joy'])]
    with pytest.raises(LaunchConfigError, match='nope'):
        select_nodes(cfg.nodes, only=['nope'])
    with pytest.raises(LaunchConfigError, match='no file'):
        scenario_path(cfg.config_dir, 'does_not_exist')
    joy = select_nodes(cfg.nodes, only=['joy'])[0]
    cmd = node_command(joy, cfg.config_dir, scenario_path(cfg.config_dir, 'teleop_demo'))
    assert cmd[cmd.index('--params-file') + 1].endswith('boom_teleop.yaml')
    assert any(a.startswith('timeline_file:=') and a.endswith('teleop_demo.yaml') for a in cmd)


def _launch(*args) -> NodeProcess:
    return NodeProcess(cmd=[sys.executable, '-m', 'boom_tools.cli', 'launch', '--only', 'obstacles,joy',
                            '--scenario', 'teleop_demo', '--sigterm-timeout', '2', *args]).start()


def _pids(proc) -> dict:
    out = {}
    for name in ('obstacles', 'joy'):
        out[name] = int(proc.wait_for_output(rf'started {name} \(pid (\d+)\)').group(1))
    return out


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.graph
def test_launched_graph_is_connected_recorded_and_sigint_stops_every_node_with_exit_0(
        ros_node, tmp_path):  # noqa: F811
    bag = tmp_path / 'launch.mcap'
    proc = _launch('-o', str(bag))
    pids = _pids(proc)
    ros_node.wait_for_nodes(['obstacle_publisher', 'joy_teleop'])
    ros_node.wait_for_publishers('/obstacles')
    col = ros_node.subscribe('/joy', Joy)
    ros_node.wait_for_subscribers('/joy', 2)  # the test node and the launcher's recorder
    ros_node.wait_for_subscribers('/obstacles', 1)
    col.wait(len(col.items) + 10)  # 0.2 s at 50 Hz with the recorder subscribed
    proc.wait_for_output(r'^\[joy\s*\] .*joy source: timeline', timeout=5.0)
    assert proc.stop() == 0, proc.tail()
    assert proc.stop_result.escalation == 'SIGINT'
    assert not any(_alive(p) for p in pids.values())
    m = re.search(r'recorded (\d+)/(\d+) messages', proc.output)
    assert m and m.group(1) == m.group(2) and int(m.group(1)) > 0
    with open(bag, 'rb') as f:
        summary = make_reader(f).get_summary()
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    assert counts.get('/joy', 0) >= 1 and counts.get('/obstacles', 0) >= 1


@pytest.mark.graph
def test_a_killed_required_node_brings_the_graph_down_with_a_nonzero_exit_code(ros_node):  # noqa: F811
    proc = _launch('--no-record')
    pids = _pids(proc)
    ros_node.wait_for_nodes(['obstacle_publisher', 'joy_teleop'])
    proc.wait_for_output(r'obstacles: tracking \d+ shared-memory segments')
    private = {s for s in mapped_shm_segments(pids['obstacles']) if '_port' not in s}
    os.kill(pids['obstacles'], signal.SIGKILL)
    try:
        assert proc.wait_for_exit(15.0) == 1
    finally:
        remove_shm_segments(private, pids['obstacles'])  # no leak even if the test fails
    assert re.search(r'required node obstacles exited \(-9\)', proc.output)
    assert re.search(r'obstacles: removed [1-9]\d* stale shared-memory files', proc.output), proc.output
    assert private and not any(os.path.exists(s) for s in private)
    assert not _alive(pids['joy'])
