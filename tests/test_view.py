"""``boom view`` (boom_tools.view) seen by a Foxglove WebSocket client written with ``websockets``.

The launch starts the robot description node and the relay (``--view``, a free port); the test
node publishes /joint_states at random configurations. The client (the foxglove WebSocket
protocol: JSON text frames ``serverInfo`` / ``advertise`` / ``subscribe``, binary ``messageData``
frames = opcode 1, uint32 subscription id, uint64 log time, payload) must receive an
advertisement for every topic of the graph with its ros2msg schema, decode 12 positions from the
relayed /joint_states CDR, get the URDF on /robot_description, and receive link frames
(``foxglove.FrameTransforms``, decoded with protobuf from the schema the relay advertises) that
compose to boom_core's forward kinematics of the configuration with the same stamp.
"""
import asyncio
import base64
import json
import struct
import sys
import time

import numpy as np
import pytest
from boom_core.robot.kinematics import Kinematics
from boom_core.robot.model import JOINT_NAMES
from boom_core.robot.urdf import ROOT_LINK, TCP_LINK, urdf_from_model
from boom_ros.joint_msgs import joint_state_to_msg
from harness import NodeProcess, ros_node  # noqa: F401
from rclpy.serialization import deserialize_message
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import JointState
from std_msgs.msg import String

websockets = pytest.importorskip('websockets')
pytestmark = pytest.mark.graph
SUBPROTOCOL = 'foxglove.sdk.v1'


def _protobuf_class(schema_b64: str, name: str):
    """The message class of ``name`` from the FileDescriptorSet the relay advertises (independent decoder)."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(schema_b64))
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


class Client:
    """A minimal Foxglove WebSocket client: advertisements, subscriptions, message frames."""

    def __init__(self, ws):
        self.ws, self.channels, self.info, self.messages = ws, {}, None, {}
        self._sub_topic = {}

    async def pump(self, seconds: float, until=None) -> None:
        loop = asyncio.get_running_loop()
        end = loop.time() + seconds
        while loop.time() < end and not (until and until()):
            try:
                frame = await asyncio.wait_for(self.ws.recv(), 0.2)
            except TimeoutError:
                continue
            if isinstance(frame, str):
                op = json.loads(frame)
                if op['op'] == 'serverInfo':
                    self.info = op
                elif op['op'] == 'advertise':
                    self.channels.update({c['topic']: c for c in op['channels']})
                elif op['op'] == 'unadvertise':
                    for cid in op['channelIds']:
                        self.channels = {t: c for t, c in self.channels.items() if c['id'] != cid}
            elif frame[0] == 1:
                sub, log_time = struct.unpack_from('<IQ', frame, 1)
                self.messages.setdefault(self._sub_topic[sub], []).append((log_time, frame[13:]))

    async def subscribe(self, topics) -> None:
        subs = []
        for topic in topics:
            sid = len(self._sub_topic) + 1
            self._sub_topic[sid] = topic
            subs.append({'id': sid, 'channelId': self.channels[topic]['id']})
        await self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))


def _relay_port(proc) -> int:
    return int(proc.wait_for_output(r'Foxglove WebSocket on ws://127\.0\.0\.1:(\d+)', timeout=30).group(1))


def test_a_websocket_client_sees_every_topic_decodes_joint_states_and_gets_frames_matching_fk(
        ros_node, model):  # noqa: F811
    proc = NodeProcess(cmd=[sys.executable, '-m', 'boom_tools.cli', 'launch', '--only', 'description', '--view',
                            'view_port:=0', '--no-record', '--sigterm-timeout', '3']).start()
    port = _relay_port(proc)
    pub = ros_node.publisher('/joint_states', JointState, 10)
    rng = np.random.default_rng(11)
    configurations = {}

    def publish_some(n: int) -> None:
        for _ in range(n):
            q = rng.uniform(model.q_min, model.q_max)
            stamp = time.time()
            msg = joint_state_to_msg(stamp, q, np.zeros(12))
            configurations[(msg.header.stamp.sec, msg.header.stamp.nanosec)] = q
            pub.publish(msg)
            time.sleep(0.05)

    async def session():
        async with websockets.connect(f'ws://127.0.0.1:{port}', subprotocols=[SUBPROTOCOL],
                                      max_size=None) as ws:
            client = Client(ws)
            ros_node.wait_for_subscribers('/robot_description', 0)
            publish_some(3)                                       # /joint_states exists in the graph
            graph = set()

            def all_advertised():
                nonlocal graph
                graph = {name for name, _ in ros_node.node.get_topic_names_and_types()
                         if ros_node.node.get_publishers_info_by_topic(name)}
                return graph and graph | {'/boom_view/tf', '/boom_view/scene', '/boom_view/metrics'} <= set(client.channels)
            await client.pump(20.0, all_advertised)
            assert all_advertised(), (sorted(graph), sorted(client.channels))
            assert client.info is not None
            js = client.channels['/joint_states']
            assert (js['encoding'], js['schemaName'], js['schemaEncoding']) == ('cdr', 'sensor_msgs/msg/JointState', 'ros2msg')
            assert js['schema'].startswith('# This is a message that holds data to describe the state of a set')
            assert 'MSG: std_msgs/Header' in js['schema']
            tf = client.channels['/boom_view/tf']
            assert (tf['encoding'], tf['schemaName'], tf['schemaEncoding']) == (
                'protobuf', 'foxglove.FrameTransforms', 'protobuf')
            await client.subscribe(['/joint_states', '/boom_view/tf', '/robot_description', '/boom_view/scene'])
            loop = asyncio.get_running_loop()                     # the relay subscribes (lazily)
            await loop.run_in_executor(None, ros_node.wait_for_subscribers, '/joint_states', 1)
            await loop.run_in_executor(None, publish_some, 40)
            await client.pump(10.0, lambda: len(client.messages.get('/joint_states', ())) >= 40
                              and len(client.messages.get('/boom_view/tf', ())) >= 20
                              and client.messages.get('/robot_description'))
            return client, tf['schema'], client.channels['/boom_view/scene']['schema']

    try:
        client, tf_schema, scene_schema = asyncio.run(session())
    finally:
        assert proc.stop() == 0, proc.tail()
    # /joint_states relayed byte for byte: 12 positions, the published ones
    states = [deserialize_message(data, JointState) for _, data in client.messages['/joint_states']]
    assert len(states) >= 40
    for s in states:
        assert list(s.name) == list(JOINT_NAMES) and len(s.position) == 12
        np.testing.assert_array_equal(s.position, configurations[(s.header.stamp.sec, s.header.stamp.nanosec)])
    (_, urdf), *_ = client.messages['/robot_description']
    assert deserialize_message(urdf, String).data == urdf_from_model(model)
    # frames: compose world -> link along the parents; equal to boom_core's FK of the same stamp's q
    frame_cls = _protobuf_class(tf_schema, 'foxglove.FrameTransforms')
    kin = Kinematics(model)
    checked = 0
    for _, data in client.messages['/boom_view/tf']:
        msg = frame_cls.FromString(data)
        stamp = (msg.transforms[0].timestamp.seconds, msg.transforms[0].timestamp.nanos)
        q = configurations.get(stamp)
        assert q is not None, f'frames stamped {stamp} of no published configuration'
        world = {ROOT_LINK: np.eye(4)}
        for t in msg.transforms:
            local = np.eye(4)
            local[:3, :3] = Rotation.from_quat([t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w]).as_matrix()
            local[:3, 3] = [t.translation.x, t.translation.y, t.translation.z]
            world[t.child_frame_id] = world[t.parent_frame_id] @ local
        kin.update(q)
        for k, link in enumerate(model.link_names):
            np.testing.assert_allclose(world[link], kin.data.oMi[k + 1].homogeneous, atol=1e-9)
        np.testing.assert_allclose(world[TCP_LINK][:3, 3], kin.tcp_position(), atol=1e-9)
        checked += 1
    assert checked >= 20
    scene_cls = _protobuf_class(scene_schema, 'foxglove.SceneUpdate')
    ids = {e.id for _, data in client.messages['/boom_view/scene'] for e in scene_cls.FromString(data).entities}
    assert {f'boom/{link}' for link in model.link_names} | {'tcp_path/0', 'cylinders'} <= ids
