"""The shipped sample recording, its Foxglove-ready copy (boom report --foxglove) and the Foxglove layout.

The sample must hold what its name says (12 s of /joint_states of the paper scenario, the band,
the robot description) and stay pure ROS 2 MCAP; the copy must hold every message of it unchanged
plus link frames that compose to boom_core's FK of the joint state with the same stamp (decoded
with protobuf from the schema in the file), scene updates and metrics; every topic the layout names
must be in the copy.
"""
import json
import pathlib

import numpy as np
import pytest
from boom_core.robot.kinematics import Kinematics
from boom_core.robot.urdf import ROOT_LINK, TCP_LINK
from boom_tools.layout import LAYOUT_TOPICS, layout_text
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import JointState

ROOT = pathlib.Path(__file__).resolve().parents[1]
SAMPLE = ROOT / 'bags' / 'sample_paper_12s.mcap'
LAYOUT = ROOT / 'foxglove' / 'boom_layout.json'


def _messages(path, topics=None):
    with open(path, 'rb') as fh:
        reader = make_reader(fh)
        return reader.get_header(), reader.get_summary(), [
            (s, c, m) for s, c, m in reader.iter_messages(topics=topics, log_time_order=True)]


def _protobuf_class(schema, name):
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    pool = descriptor_pool.DescriptorPool()
    for f in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def test_the_sample_holds_12_s_of_the_paper_run_with_band_and_description_in_pure_ros2_mcap():
    header, summary, msgs = _messages(SAMPLE)
    assert header.profile == 'ros2'
    assert all(c.message_encoding == 'cdr' and summary.schemas[c.schema_id].encoding == 'ros2msg'
               for c in summary.channels.values())
    topics = {c.topic for _, c, _ in msgs}
    assert {'/planner/band', '/robot_description', '/obstacles', '/tcp/trajectory', '/drive/command'} <= topics
    stamps = [deserialize_message(m.data, JointState).header.stamp for _, c, m in msgs if c.topic == '/joint_states']
    t = np.array([s.sec + 1e-9 * s.nanosec for s in stamps])
    assert t[-1] - t[0] >= 12.0
    assert np.max(np.diff(t)) < 0.5      # no gap: the drive published throughout


@pytest.fixture(scope='module')
def copy(tmp_path_factory):
    from boom_tools import report
    out = tmp_path_factory.mktemp('fx') / 'sample_foxglove.mcap'
    assert report.main([str(SAMPLE), '--foxglove', str(out)]) == 0
    return out


def test_the_copy_holds_every_recorded_message_unchanged(copy):
    _, _, original = _messages(SAMPLE)
    _, _, exported = _messages(copy, topics=sorted({c.topic for _, c, _ in original}))
    assert [(c.topic, m.log_time, m.data) for _, c, m in exported] == \
        [(c.topic, m.log_time, m.data) for _, c, m in original]


def test_frames_of_the_copy_equal_fk_of_the_joint_states(copy, model):
    _, _, msgs = _messages(copy, topics=['/joint_states', '/boom_view/tf'])
    q_of = {}
    kin = Kinematics(model)
    frames = 0
    for schema, chan, m in msgs:
        if chan.topic == '/joint_states':
            js = deserialize_message(m.data, JointState)
            q_of[(js.header.stamp.sec, js.header.stamp.nanosec)] = np.array(js.position)
            continue
        assert (schema.name, schema.encoding, chan.message_encoding) == ('foxglove.FrameTransforms', 'protobuf', 'protobuf')
        tf = _protobuf_class(schema, 'foxglove.FrameTransforms').FromString(m.data)
        ts = tf.transforms[0].timestamp
        q = q_of[(ts.seconds, ts.nanos)]         # its joint state was logged before it
        world = {ROOT_LINK: np.eye(4)}
        for t in tf.transforms:
            local = np.eye(4)
            local[:3, :3] = Rotation.from_quat([t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w]).as_matrix()
            local[:3, 3] = [t.translation.x, t.translation.y, t.translation.z]
            world[t.child_frame_id] = world[t.parent_frame_id] @ local
        kin.update(q)
        for k, link in enumerate(model.link_names):
            np.testing.assert_allclose(world[link], kin.data.oMi[k + 1].homogeneous, atol=1e-9)
        np.testing.assert_allclose(world[TCP_LINK][:3, 3], kin.tcp_position(), atol=1e-9)
        frames += 1
    assert frames >= 12 * 25          # ~30 Hz of 12 s (joint-state stamps)


def test_the_copy_has_scene_metrics_and_every_topic_of_the_layout(copy):
    header, summary, msgs = _messages(copy, topics=['/boom_view/scene', '/boom_view/metrics'])
    topics = {c.topic for c in summary.channels.values()}
    assert set(LAYOUT_TOPICS) <= topics, set(LAYOUT_TOPICS) - topics
    scene = [(s, m) for s, c, m in msgs if c.topic == '/boom_view/scene']
    cls = _protobuf_class(scene[0][0], 'foxglove.SceneUpdate')
    ids = set()
    for _, m in scene:
        ids |= {e.id for e in cls.FromString(m.data).entities}
    assert {'obstacles', 'band', 'tcp_path/0', 'distances', 'cylinders', 'boom/arm1'} <= ids
    metrics = [json.loads(m.data) for _, c, m in msgs if c.topic == '/boom_view/metrics']
    clearance = [x['min_clearance_m'] for x in metrics if x['min_clearance_m'] is not None]
    assert clearance and min(clearance) > 0.0
    assert any(x['tracking_error_m'] is not None for x in metrics)


def test_the_layout_file_is_the_generated_one_and_names_only_known_topics():
    text = LAYOUT.read_text(encoding='utf-8')
    assert text == layout_text(), 'foxglove/boom_layout.json is stale: run python -m boom_tools.layout'
    named = set()

    def walk(node):
        if isinstance(node, dict):
            for k, v in node.items():
                if k in ('topics',) and isinstance(v, dict):
                    named.update(v)
                if k in ('value', 'topicPath', 'path') and isinstance(v, str) and v.startswith('/'):
                    named.add(v.split('.')[0])
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)
    walk(json.loads(text))
    assert named == set(LAYOUT_TOPICS), named ^ set(LAYOUT_TOPICS)
