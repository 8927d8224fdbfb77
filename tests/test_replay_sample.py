"""Replaying the shipped demo recording into a viewer reproduces its message sequence.

bags/sample_paper_12s.mcap is the first 12 s of `boom launch --scenario paper` (written by the
launcher's recorder). `boom replay` republishes /joint_states from 3 s in at the recorded
pace; a test-side viewer (no controller running, a deep reliable queue) must receive exactly the
recorded messages, in order.
"""
import pathlib
import sys

import numpy as np
import pytest
from harness import NodeProcess, ros_node  # noqa: F401
from mcap.reader import make_reader
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

pytestmark = pytest.mark.graph
SAMPLE = pathlib.Path(__file__).resolve().parents[1] / 'bags' / 'sample_paper_12s.mcap'


def _recorded_joint_states():
    with open(SAMPLE, 'rb') as fh:
        return [(m.log_time * 1e-9, deserialize_message(m.data, JointState))
                for _, _, m in make_reader(fh).iter_messages(topics=['/joint_states'], log_time_order=True)]


def test_replay_of_the_demo_recording_reproduces_the_joint_state_sequence(ros_node):  # noqa: F811
    offset = 3.0
    recorded = _recorded_joint_states()
    t_first = recorded[0][0]
    recorded = [msg for t, msg in recorded if t - t_first >= offset]
    assert len(recorded) > 500
    viewer = ros_node.subscribe('/joint_states', JointState, qos=QoSProfile(depth=5000))
    play = NodeProcess(cmd=[sys.executable, '-m', 'boom_tools.cli', 'replay', str(SAMPLE), '--start-offset',
                            str(offset), '--topics', '/joint_states', '--wait-for-subscribers', '1']).start()
    try:
        assert play.wait_for_exit(60.0) == 0, play.tail()
        viewer.wait(len(recorded), timeout=10.0)
    finally:
        if play.running:
            play.stop()
    got = [r.msg for r in viewer.items]
    assert len(got) == len(recorded)
    for a, b in zip(got, recorded):
        assert (a.header.stamp.sec, a.header.stamp.nanosec) == (b.header.stamp.sec, b.header.stamp.nanosec)
        np.testing.assert_array_equal(a.position, b.position)
