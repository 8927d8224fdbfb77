"""``boom view``: a live 3-D view of the graph in Foxglove (a Foxglove WebSocket server relaying the graph).

A foxglove-sdk WebSocket server (``ws://HOST:PORT``, default 127.0.0.1:8765; in Foxglove
"Open connection" -> "Foxglove WebSocket") on which

* every topic of the ROS graph is advertised with its ``ros2msg`` schema (the installed
  ``.msg`` text with its dependencies, :func:`boom_tools.msgdefs.message_definition`) and
  ``cdr`` encoding, and relayed byte for byte (the serialized message as DDS delivered it);
* ``/boom_view/tf`` (``foxglove.FrameTransforms``): every URDF link in its parent from the
  forward kinematics of the latest /joint_states, at ``--rate`` Hz;
* ``/boom_view/scene`` (``foxglove.SceneUpdate``, 5 Hz): link capsules, hydraulic cylinders,
  obstacles (/obstacles), the elastic band (/planner/band), the sensor distance vectors
  (/proximity) and the executed TCP path (:class:`boom_tools.scene.SceneBuilder`);
* ``/boom_view/metrics`` (JSON, 10 Hz): TCP tracking error against /boom_controller/setpoint and
  the whole-boom clearance, for plots.

Lazy, as foxglove_bridge: a ROS topic is subscribed only while a Foxglove client subscribes to
its channel (or to a derived channel that needs it), so with no client the relay only watches
the graph. The inputs of the derived channels are not delivered message by message: their
subscriptions (keep last 1) belong to a node that no executor spins, and the ``--rate`` timer
takes the latest message of each, so a 250 Hz /joint_states costs Python work at 30 Hz only.
The last message of a transient-local (latched) topic is sent again to every client
that subscribes later. The relay's /obstacles subscription waits until /obstacles has as many
other subscribers as obstacle_publisher's ``wait_for_subscribers`` (boom_teleop.yaml), so the
relay never starts the scenario's obstacle timeline early.
"""
from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from dataclasses import dataclass, field

import foxglove
import yaml
from boom_core.config.schema import load_schema, node_values
from boom_core.robot.model import load_model
from foxglove.messages import FrameTransforms, SceneUpdate

from boom_tools.msgdefs import MessageDefinitionError, message_class, message_definition
from boom_tools.qos import adapted_subscription_qos
from boom_tools.scene import INPUTS, SceneBuilder, frame_transforms

TF_TOPIC = '/boom_view/tf'
SCENE_TOPIC = '/boom_view/scene'
METRICS_TOPIC = '/boom_view/metrics'
DERIVED_TOPICS = (TF_TOPIC, SCENE_TOPIC, METRICS_TOPIC)
SCENE_PERIOD = 0.2   # s
METRICS_PERIOD = 0.1  # s, tracking error
CLEARANCE_PERIOD = 0.5  # s, whole-boom clearance (FCL-free golden-section search over every capsule pair)
BOOM_PERIOD = 1.0    # s, the link capsules are sent again (late clients)
RECONCILE_PERIOD = 0.2  # s, subscriptions follow the clients' subscriptions
GRAPH_PERIOD = 0.5   # s, new topics are advertised
#: inputs needed only by the scene (taken at its period, not at the frame rate)
SCENE_INPUTS = ('/obstacles', '/planner/band', '/proximity')


def foxglove_channel(topic: str, schema_name: str, encoding: str, schema_encoding: str, schema_data: bytes,
                     context: foxglove.Context) -> foxglove.Channel:
    """A foxglove channel of ``topic`` in ``context``."""
    schema = foxglove.Schema(name=schema_name, encoding=schema_encoding, data=schema_data)
    return foxglove.Channel(topic, schema=schema, message_encoding=encoding, context=context)


def obstacle_wait_for_subscribers() -> int:
    """obstacle_publisher's ``wait_for_subscribers`` as it runs with config/boom_teleop.yaml (its schema's
    default when the file does not set it)."""
    try:
        return int(node_values('obstacle_publisher', 'boom_teleop.yaml')['wait_for_subscribers'])
    except (OSError, ValueError, yaml.YAMLError):
        return int(load_schema('obstacle_publisher').default('wait_for_subscribers'))


@dataclass
class _Topic:
    """A relayed graph topic: its channel, subscription, latest and latched messages."""

    name: str
    type_name: str
    channel: foxglove.Channel
    latched: bool = False
    sub: object = None
    last: bytes | None = None        # last message (latched topics: sent again to new clients)
    resend: bool = False
    input_sub: object = None         # keep-last-1 subscription of the derived channels (polled)
    deferred_until: int = 0          # subscribe only when the topic has this many other subscribers
    errors: list = field(default_factory=list)


class Relay:
    """The relay: an rclpy node in a private context and a foxglove WebSocket server."""

    def __init__(self, host: str = '127.0.0.1', port: int = 8765, rate: float = 30.0, name: str = 'boom_view'):
        import rclpy
        from rclpy.context import Context
        from rclpy.experimental import EventsExecutor
        self.model = load_model()
        self.builder = SceneBuilder(self.model)
        self.rate = rate
        self.fctx = foxglove.Context()
        self.server = foxglove.start_server(name=name, host=host, port=port, server_listener=self,
                                            context=self.fctx)
        self.port = self.server.port
        self.topics: dict[str, _Topic] = {}
        self.lock = threading.Lock()
        tf_schema, scene_schema = FrameTransforms.get_schema(), SceneUpdate.get_schema()
        self.tf = foxglove_channel(TF_TOPIC, tf_schema.name, 'protobuf', tf_schema.encoding, tf_schema.data, self.fctx)
        self.scene = foxglove_channel(SCENE_TOPIC, scene_schema.name, 'protobuf', scene_schema.encoding,
                                      scene_schema.data, self.fctx)
        self.metrics = foxglove.Channel(METRICS_TOPIC, schema={
            'type': 'object', 'title': 'boom_view.Metrics', 'properties': {
                'tracking_error_m': {'type': ['number', 'null']}, 'min_clearance_m': {'type': ['number', 'null']},
                'tcp': {'type': 'array', 'items': {'type': 'number'}}}}, context=self.fctx)
        self._boom_due = True
        self._next = {'scene': 0.0, 'metrics': 0.0, 'clearance': 0.0, 'boom': 0.0}
        self._obstacle_wait = obstacle_wait_for_subscribers()
        self.ros_context = Context()
        rclpy.init(context=self.ros_context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.ros_context, enable_rosout=False,
                                      start_parameter_services=False)
        #: owns the derived channels' input subscriptions; never spun (the timer takes their messages)
        self.input_node = rclpy.create_node(f'{name}_inputs', context=self.ros_context, enable_rosout=False,
                                            start_parameter_services=False)
        self.executor = EventsExecutor(context=self.ros_context)   # spun with a finite timeout (see _spin)
        self.executor.add_node(self.node)
        self.node.create_timer(GRAPH_PERIOD, self._poll_graph)
        self.node.create_timer(RECONCILE_PERIOD, self._reconcile)
        self.node.create_timer(1.0 / rate, self._derive)
        self.stop_event = threading.Event()
        self._poll_graph()
        self.thread = threading.Thread(target=self._spin, name='boom-view-spin', daemon=True)
        self.thread.start()

    # -------------------------------------------------------------- foxglove ServerListener
    def on_subscribe(self, client, channel) -> None:
        """A client subscribed: latched topics and the boom capsules are sent again."""
        with self.lock:
            t = self.topics.get(channel.topic)
            if t is not None:
                t.resend = True
            if channel.topic == SCENE_TOPIC:
                self._boom_due = True

    def on_unsubscribe(self, client, channel) -> None:  # noqa: D401 - protocol method
        """Nothing to do: the next reconcile drops unneeded subscriptions."""

    # -------------------------------------------------------------- graph
    def _spin(self) -> None:
        while not self.stop_event.is_set() and self.ros_context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def _poll_graph(self) -> None:
        from rclpy.qos import DurabilityPolicy
        for name, types in self.node.get_topic_names_and_types():
            if name in self.topics or not types:
                continue
            infos = self.node.get_publishers_info_by_topic(name)
            if not infos:
                continue
            type_name = types[0]
            try:
                definition = message_definition(type_name)
                message_class(type_name)
            except MessageDefinitionError as exc:
                self.node.get_logger().warning(f'{name} [{type_name}] not relayed: {exc}')
                self.topics[name] = None  # never retried
                continue
            channel = foxglove_channel(name, type_name, 'cdr', 'ros2msg', definition.encode('utf-8'), self.fctx)
            latched = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
            self.topics[name] = _Topic(name, type_name, channel, latched,
                                       deferred_until=self._obstacle_wait if name == '/obstacles' else 0)

    def _deferred(self, t: _Topic) -> bool:
        """/obstacles waits for the subscribers obstacle_publisher waits for (its timeline start)."""
        if not t.deferred_until or t.sub is not None or t.input_sub is not None:
            return False
        return len(self.node.get_subscriptions_info_by_topic(t.name)) < t.deferred_until

    def _reconcile(self) -> None:
        """Subscribe to what clients want, unsubscribe from the rest, send latched messages again."""
        from rclpy.qos import HistoryPolicy
        derived = any(c.has_sinks() for c in (self.tf, self.scene, self.metrics))
        for t in [t for t in self.topics.values() if t is not None]:
            relay, inputs = t.channel.has_sinks(), derived and t.name in INPUTS
            if (relay and t.sub is None or inputs and t.input_sub is None) and self._deferred(t):
                relay = inputs = False
            qos = None
            if (relay and t.sub is None) or (inputs and t.input_sub is None):
                qos = adapted_subscription_qos([i.qos_profile for i in self.node.get_publishers_info_by_topic(t.name)])
            if relay and t.sub is None:
                t.sub = self.node.create_subscription(message_class(t.type_name), t.name, self._callback(t), qos,
                                                      raw=True)
            elif not relay and t.sub is not None:
                self.node.destroy_subscription(t.sub)
                t.sub, t.last = None, None
            if inputs and t.input_sub is None:
                qos.history, qos.depth = HistoryPolicy.KEEP_LAST, 1
                t.input_sub = self.input_node.create_subscription(message_class(t.type_name), t.name,
                                                                  lambda _m: None, qos)
            elif not inputs and t.input_sub is not None:
                self.input_node.destroy_subscription(t.input_sub)
                t.input_sub = None
            with self.lock:
                resend, t.resend = t.resend, False
            if resend and t.latched and t.last is not None:
                t.channel.log(t.last, log_time=time.time_ns())

    def _callback(self, t: _Topic):
        channel = t.channel

        def on_message(data: bytes) -> None:     # EventsExecutor: no MessageInfo argument
            channel.log(data, log_time=time.time_ns())
            if t.latched:
                t.last = data
        return on_message

    # -------------------------------------------------------------- derived channels
    def _take_latest(self, name: str):
        """The newest message waiting on the input subscription of ``name`` (deserialized), or None."""
        t = self.topics.get(name)
        if t is None or t.input_sub is None:
            return None
        latest = None
        with t.input_sub.handle:
            while (taken := t.input_sub.handle.take_message(t.input_sub.msg_type, False)) is not None:
                latest = taken[0]
        return latest

    def _derive(self) -> None:
        """FK frames of the latest /joint_states; at their periods the scene and the metrics."""
        if not any(c.has_sinks() for c in (self.tf, self.scene, self.metrics)):
            return
        now, mono = time.time_ns(), time.monotonic()
        scene_due = mono >= self._next['scene'] and self.scene.has_sinks()
        clearance_due = mono >= self._next['clearance'] and self.metrics.has_sinks()
        for name in INPUTS:          # the scene's inputs only when the scene (or the clearance) is due
            if name in SCENE_INPUTS and not (scene_due or (clearance_due and name == '/obstacles')):
                continue
            msg = self._take_latest(name)
            if msg is None:
                continue
            frames = self.builder.take(name, msg)
            if frames is not None:
                self.tf.log(frame_transforms(frames, self.builder.stamp_ns).encode(), log_time=now)
        if self.builder.q is not None and mono >= self._next['metrics'] and self.metrics.has_sinks():
            self._next['metrics'] = mono + METRICS_PERIOD
            clearance = mono >= self._next['clearance']
            if clearance:
                self._next['clearance'] = mono + CLEARANCE_PERIOD
            self.metrics.log(self.builder.metrics(clearance), log_time=now)
        if mono >= self._next['scene'] and self.scene.has_sinks():
            self._next['scene'] = mono + SCENE_PERIOD
            full, self._boom_due = self._boom_due, False          # a client subscribed: everything again
            with_boom = full or mono >= self._next['boom']
            if with_boom:
                self._next['boom'] = mono + BOOM_PERIOD
            if self.builder.q is not None:
                self.builder.set_configuration(self.builder.q)      # the kinematics of the latest q
            self.scene.log(self.builder.update(now, with_boom=with_boom, full_path=full).encode(), log_time=now)

    def close(self) -> None:
        """Stop the spin thread, the node and the server."""
        import rclpy
        self.stop_event.set()
        self.thread.join(timeout=5.0)
        self.executor.shutdown(timeout_sec=1.0)
        self.input_node.destroy_node()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ros_context)
        self.server.stop()


def main(argv: list[str] | None = None) -> int:
    """``boom view`` / ``ros2 run boom_tools boom_view``: run the relay until SIGINT / SIGTERM."""
    from rclpy.utilities import remove_ros_args
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(prog='boom view', description=__doc__.splitlines()[0])
    parser.add_argument('--host', default='127.0.0.1', help='address to listen on [127.0.0.1]; 0.0.0.0 for all')
    parser.add_argument('--port', type=int, default=8765, help='WebSocket port [8765]; 0 picks a free one')
    parser.add_argument('--rate', type=float, default=30.0, help='rate of the link frames [Hz]')
    parser.add_argument('--duration', type=float, default=None, help='stop after S seconds')
    args = parser.parse_args(remove_ros_args(['boom_view', *argv])[1:])
    if not 0.1 <= args.rate <= 1000.0:
        parser.error(f'--rate {args.rate}: expected 0.1..1000 Hz')
    from boom_ros.node_utils import security_refusal
    refusal = security_refusal()
    if refusal:
        print(f'boom view: {refusal}', file=sys.stderr)
        return 1
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    try:
        relay = Relay(args.host, args.port, args.rate)
    except RuntimeError as exc:     # foxglove: address in use
        print(f'boom view: cannot listen on {args.host}:{args.port}: {exc}', file=sys.stderr)
        return 1
    print(f'boom view: Foxglove WebSocket on ws://{args.host}:{relay.port} (Foxglove: Open connection -> '
          f'Foxglove WebSocket); layout: foxglove/boom_layout.json', flush=True)
    try:
        done.wait(args.duration)
    finally:
        relay.close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
