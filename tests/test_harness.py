"""The process harness itself, on the real joy_teleop node and tiny scripted processes."""
import itertools
import sys
import textwrap

import pytest
import yaml
from boom_tools.process import mapped_shm_segments
from harness import NodeProcess, TestNode, launch_nodes, ros_node  # noqa: F401
from sensor_msgs.msg import Joy
from std_msgs.msg import String

pytestmark = pytest.mark.graph


@pytest.fixture
def joy_timeline(tmp_path):
    path = tmp_path / 'joy.yaml'
    path.write_text(yaml.safe_dump({'joy_timeline': [
        {'t': 0.0, 'axes': [0.5], 'buttons': [0, 0, 0, 0, 1]}]}))
    return path


def test_node_process_is_discovered_streams_messages_and_exits_0_on_sigint(
        launch_nodes, ros_node, joy_timeline):  # noqa: F811
    proc = launch_nodes('boom_teleop.joy_node', name='joy_h',
                        params={'source': 'timeline', 'timeline_file': str(joy_timeline),
                                'rate': 20.0})
    proc.wait_for_output(r'joy source: timeline')
    assert ros_node.wait_for_publishers('/joy') >= 1
    got = ros_node.collect('/joy', Joy, 3)
    assert [r.msg.axes[0] for r in got[:3]] == [0.5] * 3
    assert all(b.t >= a.t for a, b in itertools.pairwise(got))
    assert proc.stop() == 0
    assert proc.stop_result.escalation == 'SIGINT'


def test_wait_for_output_fails_with_the_output_tail_when_the_pattern_never_appears():
    proc = NodeProcess(cmd=[sys.executable, '-c', 'print("hello"); import time; time.sleep(30)']).start()
    try:
        proc.wait_for_output('hello', timeout=5.0)
        with pytest.raises(AssertionError, match='hello'):
            proc.wait_for_output('never printed', timeout=0.3)
    finally:
        # an unhandled KeyboardInterrupt re-raises SIGINT; the long SIGTERM grace keeps a starved
        # child on a loaded machine from being escalated before it could exit
        assert proc.stop(sigterm_timeout=30.0) == -2
    assert proc.stop_result.escalation == 'SIGINT'


def test_a_config_error_exit_code_is_reported_and_can_be_expected(launch_nodes):  # noqa: F811
    proc = launch_nodes('boom_teleop.joy_node', name='joy_bad', params={'source': 'timeline'},
                        expected_returncodes=(1,))
    assert proc.wait_for_exit() == 1
    assert 'timeline_file' in proc.stream('stderr')


def test_a_process_ignoring_sigint_and_sigterm_is_killed_and_its_shared_memory_removed():
    code = textwrap.dedent('''
        import signal, rclpy
        rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        n = rclpy.create_node('stubborn')
        from std_msgs.msg import String
        p = n.create_publisher(String, '/stubborn', 10)
        print('ready', flush=True)
        import time
        while True:
            time.sleep(0.5)
    ''')
    proc = NodeProcess(cmd=[sys.executable, '-c', code]).start()
    proc.wait_for_output('ready')
    segments = mapped_shm_segments(proc.pid)
    private = {s for s in segments if 'port' not in s}
    assert private, f'expected a Fast DDS segment mapped by the node, got {segments}'
    assert proc.stop(sigterm_timeout=0.3, sigkill_timeout=0.3) == -9
    assert proc.stop_result.escalation == 'SIGKILL'
    assert private <= set(proc.stop_result.removed_shm)
    assert not any(__import__('os').path.exists(s) for s in private)


def test_test_node_publish_waits_for_a_matched_subscription_and_collect_receives_it(ros_node):  # noqa: F811
    with TestNode() as other:
        col = other.subscribe('/harness_chatter', String, qos=10)
        ros_node.publish('/harness_chatter', String(data='hi'), wait_for_subscribers=1)
        got = col.wait(lambda items: any(r.msg.data == 'hi' for r in items), timeout=5.0)
    assert got[0].msg.data == 'hi'


def test_stop_leftovers_ends_a_process_a_test_did_not_stop():
    from harness import stop_leftovers
    proc = NodeProcess(cmd=[sys.executable, '-c', 'import time; time.sleep(60)'], name='leftover').start()
    assert proc.running
    assert 'leftover' in stop_leftovers()
    assert not proc.running


def test_remove_stale_shm_removes_unmapped_segments_and_keeps_mapped_ones():
    import mmap
    import os
    import pathlib

    from boom_tools.process import remove_stale_shm
    stale = pathlib.Path(f'/dev/shm/fastrtps_test_stale_{os.getpid()}')
    used = pathlib.Path(f'/dev/shm/fastrtps_test_used_{os.getpid()}')
    for p in (stale, used):
        p.write_bytes(b'\0' * 4096)
    with open(used, 'r+b') as fh, mmap.mmap(fh.fileno(), 4096):   # this process maps it
        removed = remove_stale_shm()
        assert str(stale) in removed and not stale.exists()
        assert used.exists()
    used.unlink()
