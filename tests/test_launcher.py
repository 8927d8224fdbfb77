"""``boom launch``: the launch file's graph up and recorded, SIGINT -> all down with 0, a killed required
node -> non-zero, a killed respawning node comes back with the same command."""
import os
import re
import signal
import sys
import threading
import time

import pytest
import yaml
from boom_tools.launch_file import ParamFile, read_launch_file
from boom_tools.launcher import (
    LaunchConfigError,
    check_files,
    default_launch_file,
    node_command,
    recorder_declarations,
    recorder_exclude,
    scenario_arguments,
    select_nodes,
)
from boom_tools.process import mapped_shm_segments, remove_shm_segments
from boom_tools.qos import profiles_from_yaml
from boom_tools.recorder import salvage
from harness import NodeProcess, ros_node  # noqa: F401
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from sensor_msgs.msg import Joy
from std_msgs.msg import String

GRAPH = {('boom_planner_node', 'planner_node'), ('boom_controller_node', 'controller_node'),
         ('proximity_sensor_sim', 'proximity_node'), ('hydraulic_drive_sim', 'drive_node'),
         ('boom_teleop', 'obstacle_publisher'), ('boom_teleop', 'joy_teleop'),
         ('boom_bringup', 'robot_description')}


def test_the_installed_launch_file_starts_the_whole_graph_and_selection_checks_names():
    nodes = read_launch_file(default_launch_file()).evaluate(scenario_arguments('teleop_demo'))
    assert {(n.package, n.executable) for n in nodes} == GRAPH        # view:=false by default
    assert [n.label for n in select_nodes(nodes, only=['joy', 'obstacles'])] == ['obstacles', 'joy']
    assert 'joy' not in [n.label for n in select_nodes(nodes, exclude=['joy'])]
    with pytest.raises(LaunchConfigError, match='nope'):
        select_nodes(nodes, only=['nope'])
    joy = select_nodes(nodes, only=['joy'])[0]
    cmd = node_command(joy)
    assert cmd[cmd.index('--params-file') + 1].endswith('share/boom_teleop/config/boom_teleop.yaml')
    assert any(a.startswith('timeline_file:=') and a.endswith('scenarios/teleop_demo.yaml') for a in cmd)
    assert cmd[cmd.index('-r') + 1] == '__node:=joy_teleop'
    check_files(nodes, {})
    with pytest.raises(LaunchConfigError, match=r"scenario 'does_not_exist': no file .*does_not_exist.yaml"):
        check_files(read_launch_file(default_launch_file()).evaluate(scenario_arguments('does_not_exist')),
                    {'scenario': 'does_not_exist'})
    required = {n.label for n in nodes if n.required}
    assert required == {'drive', 'controller', 'planner', 'obstacles'}
    assert {n.label for n in nodes if n.respawn} == {'proximity', 'description'}


def test_view_argument_adds_the_foxglove_relay():
    nodes = read_launch_file(default_launch_file()).evaluate({'view': 'true'})
    assert ('boom_tools', 'boom_view') in {(n.package, n.executable) for n in nodes}


def test_recorder_config_declares_the_topics_of_the_launched_nodes():
    declared = recorder_declarations()
    nodes = read_launch_file(default_launch_file()).evaluate()
    assert set(declared) <= {n.name for n in nodes}
    by_topic = {t.name: t for specs in declared.values() for t in specs}
    assert [str(t) for t in declared['joy_teleop']] == ['/joy:sensor_msgs/msg/Joy:10']
    assert by_topic['/boom_controller/status'].qos == 'latched' and '/obstacles' not in by_topic
    assert {'/rosout', '/parameter_events', '/robot_joint_states'} <= set(recorder_exclude())


def test_recorder_config_entries_are_checked(tmp_path):
    for bad, why in (('/joy', 'NAME:TYPE'), ('/joy:sensor_msgs/Joy', 'pkg/msg/Name'),
                     ('/joy:sensor_msgs/msg/Joy:volatile', 'latched'), ('joy:sensor_msgs/msg/Joy', 'absolute')):
        f = tmp_path / 'rec.yaml'
        f.write_text(yaml.safe_dump({'boom_recorder': {'ros__parameters': {'publishes': {'joy_teleop': [bad]}}}}))
        with pytest.raises(LaunchConfigError, match=rf'publishes\.joy_teleop: .*{why}'):
            recorder_declarations(f)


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


def _wait_until_recorded(bag, topics: set, tmp_path, timeout: float = 30.0) -> None:
    """Wait until each of ``topics`` has a message in the flushed part of the recording ``bag`` (read
    back with :func:`boom_tools.recorder.salvage`, as a crash would leave it)."""
    probe = tmp_path / 'probe.mcap'
    deadline = time.monotonic() + timeout
    seen: set = set()
    while time.monotonic() < deadline:
        if bag.exists() and salvage(bag, probe):
            with open(probe, 'rb') as f:
                seen = {channel.topic for _, channel, _ in make_reader(f).iter_messages()}
            if topics <= seen:
                return
        threading.Event().wait(0.1)
    raise AssertionError(f'{sorted(topics - seen)} not recorded within {timeout} s (recorded: {sorted(seen)})')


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
    # the test node seeing the recorder's /joy subscription does not mean the joy process has matched it
    # yet (discovery is per pair of processes): wait until /joy is in the flushed part of the file
    _wait_until_recorded(bag, {'/joy', '/obstacles'}, tmp_path)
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
def test_a_recorded_launch_holds_the_first_messages_of_the_declared_topics(ros_node, tmp_path):  # noqa: F811
    """The launcher's recorder subscribes to the ``publishes`` topics the recorder config declares for the
    launched nodes before any node starts: a publisher that appears afterwards and publishes at once, without
    waiting for a match, is
    recorded from its first message (the graph poll subscribed only after discovering a publisher, and
    lost what it sent before: the first ~0.25 s of /joy in a ``--only joy`` launch, more under load).
    Here the publisher is the test node (it must not exist before the recorder); /joy of the launched
    node is declared as in config/boom_recorder.yaml and recorded with its publisher's QoS (not the declared one)."""
    joy = select_nodes(read_launch_file(default_launch_file()).evaluate(), only=['joy'])[0]
    launch_file = tmp_path / 'first.launch.yaml'
    launch_file.write_text(yaml.safe_dump({'launch': [{'node': {
        'pkg': joy.package, 'exec': joy.executable, 'name': 'joy_teleop', 'exec_name': 'joy',
        'param': [{'from': p.path} for p in joy.params if isinstance(p, ParamFile)]}}]}))
    rec = tmp_path / 'rec.yaml'   # the recorder config: the launched node publishes /joy and /t_launch_first
    rec.write_text(yaml.safe_dump({'boom_recorder': {'ros__parameters': {'publishes': {'joy_teleop': [
        '/joy:sensor_msgs/msg/Joy', '/t_launch_first:std_msgs/msg/String']}}}}))
    bag = tmp_path / 'first.mcap'
    proc = NodeProcess(cmd=[sys.executable, '-m', 'boom_tools.cli', 'launch', '--launch-file', str(launch_file),
                            '--sigterm-timeout', '2', '--recorder-config', str(rec), '-o', str(bag)]).start()
    ros_node.wait_for_subscribers('/t_launch_first', 1)  # the recorder's; no publisher exists yet
    pub = ros_node.publisher('/t_launch_first', String, 100)  # deep enough for the burst (keep last)
    for i in range(20):
        pub.publish(String(data=f'm{i}'))
    ros_node.wait_for_publishers('/joy')
    # 6 s of /joy (50 Hz): the recorder's participant discovers the new joy process on its own schedule,
    # which was up to ~2 s after this test node did (a participant that misses a new one's initial
    # announcements learns of it from the periodic ones); the recording must hold every /joy message
    # from the first one it got on, contiguously
    ros_node.collect('/joy', Joy, 300, timeout=30.0)
    assert proc.stop() == 0, proc.tail()
    assert re.search(r'recorded (\d+)/\1 messages', proc.output), proc.tail()
    with open(bag, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        got = [(ch.topic, m.sequence, d) for _, ch, m, d in reader.iter_decoded_messages()]
        channels = {c.topic: c for c in reader.get_summary().channels.values()}
    assert [(s, d.data) for t, s, d in got if t == '/t_launch_first'] == [(i + 1, f'm{i}') for i in range(20)]
    joy_seq = [s for t, s, _ in got if t == '/joy']
    assert joy_seq == list(range(joy_seq[0], joy_seq[0] + len(joy_seq)))  # contiguous from the first recorded
    (qos,) = profiles_from_yaml(channels['/joy'].metadata['offered_qos_profiles'])
    assert (qos.reliability, qos.durability) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE)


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


@pytest.mark.graph
def test_a_killed_respawning_node_comes_back_with_the_same_command_until_its_retries_are_used(
        ros_node, tmp_path):  # noqa: F811
    """respawn: 'true' with respawn_max_retries 1: the first SIGKILL is followed by a new process with the
    same command line after respawn_delay; the second is not (the graph goes on: the node is not required);
    the launch still exits 0 for the node that stayed up and names the dead one."""
    joy = select_nodes(read_launch_file(default_launch_file()).evaluate(), only=['joy'])[0]
    launch_file = tmp_path / 'respawn.launch.yaml'
    launch_file.write_text(yaml.safe_dump({'launch': [
        {'node': {'pkg': joy.package, 'exec': joy.executable, 'name': 'joy_teleop', 'exec_name': 'joy',
                  'respawn': 'true', 'respawn_delay': 0.5, 'respawn_max_retries': 1,
                  'param': [{'from': p.path} for p in joy.params if isinstance(p, ParamFile)]}},
        {'node': {'pkg': joy.package, 'exec': joy.executable, 'name': 'joy_other', 'exec_name': 'other',
                  'param': [{'from': p.path} for p in joy.params if isinstance(p, ParamFile)]}}]}))
    proc = NodeProcess(cmd=[sys.executable, '-m', 'boom_tools.cli', 'launch', '--launch-file', str(launch_file),
                            '--no-record', '--sigterm-timeout', '2']).start()
    first = proc.wait_for_output(r'started joy \(pid (\d+)\): (.*)$')
    ros_node.wait_for_nodes(['joy_teleop', 'joy_other'])
    proc.wait_for_output(r'joy: tracking \d+ shared-memory segments')
    os.kill(int(first.group(1)), signal.SIGKILL)
    again = proc.wait_for_output(r'respawned \(start 2\) joy \(pid (\d+)\): (.*)$', timeout=15.0)
    assert again.group(2) == first.group(2) and again.group(1) != first.group(1)
    out = proc.output
    assert -1 < out.find('joy exited with code -9') < out.find('joy: respawning in 0.5 s') < out.find('respawned')
    # its shared memory stays while the graph runs (removing it cut the respawned process off its peers)
    assert re.search(r'joy: its [1-9]\d* shared-memory segments are removed when the graph stops', out), out
    ros_node.wait_for_nodes(['joy_teleop'])
    proc.wait_for_output(r'joy: tracking \d+ shared-memory segments', start=again.end())
    os.kill(int(again.group(1)), signal.SIGKILL)
    proc.wait_for_output(r'joy exited with code -9', start=again.end())
    assert proc.running and _alive(_pid_of(proc, 'other'))
    assert proc.stop() == 1, proc.tail()           # the last joy process died with -9
    assert 'respawned (start 3)' not in proc.output
    assert re.search(r'joy exit code -9', proc.output)
    assert len(re.findall(r'joy: removed [1-9]\d* stale shared-memory files', proc.output)) == 2, proc.output


def _pid_of(proc, label: str) -> int:
    return int(proc.wait_for_output(rf'started {label} \(pid (\d+)\)').group(1))
