"""``boom report FILE.mcap --foxglove OUT.mcap``: a Foxglove-ready copy of a ROS 2 recording.

The recording itself stays pure ROS 2 MCAP (profile ``ros2``, cdr + ros2msg only, what
``ros2 bag`` and rosbags read). The copy holds every schema, channel and message of it,
unchanged and in log-time order, plus what Foxglove's 3D panel needs to show the moving boom,
computed by the same code as the live relay (:mod:`boom_tools.scene`, :mod:`boom_tools.view`):

* ``/boom_view/tf`` (``foxglove.FrameTransforms``, protobuf): the URDF link frames from the FK of
  /joint_states, at most ``rate`` Hz of joint-state stamps (default 30), logged at the joint
  state's log time;
* ``/boom_view/scene`` (``foxglove.SceneUpdate``, 5 Hz): capsules, cylinders, obstacles, band,
  distance vectors, TCP path (link capsules every 1 s);
* ``/boom_view/metrics`` (JSON, 10 Hz): tracking error and whole-boom clearance;
* ``/robot_description`` (std_msgs/String) with the URDF of config/boom.yaml when the recording
  has none, logged at its first message.

Open the copy in Foxglove (Open local file) with the layout foxglove/boom_layout.json.
"""
from __future__ import annotations

import json
import os
import pathlib

from foxglove.messages import FrameTransforms, SceneUpdate
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from boom_tools.scene import INPUTS, SceneBuilder, frame_transforms
from boom_tools.view import METRICS_TOPIC, SCENE_TOPIC, TF_TOPIC, BOOM_PERIOD, METRICS_PERIOD, SCENE_PERIOD

METRICS_SCHEMA = {'type': 'object', 'title': 'boom_view.Metrics', 'properties': {
    'tracking_error_m': {'type': ['number', 'null']}, 'min_clearance_m': {'type': ['number', 'null']},
    'tcp': {'type': 'array', 'items': {'type': 'number'}}}}


def export(src: str | os.PathLike, dst: str | os.PathLike, model=None, rate: float = 30.0) -> dict[str, int]:
    """Write the Foxglove-ready copy of ``src`` to ``dst``; messages written per added topic."""
    from boom_core.robot.model import load_model
    from boom_core.robot.urdf import urdf_from_model
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import String

    from boom_tools.msgdefs import message_class, message_definition
    model = model or load_model()
    builder = SceneBuilder(model)
    added = {TF_TOPIC: 0, SCENE_TOPIC: 0, METRICS_TOPIC: 0, '/robot_description': 0}
    tf_period_ns, next_tf = int(1e9 / rate), 0
    next_scene = next_metrics = next_boom = 0
    pathlib.Path(dst).parent.mkdir(parents=True, exist_ok=True)
    with open(src, 'rb') as fin, open(dst, 'wb') as fout:
        reader = make_reader(fin)
        summary = reader.get_summary()
        writer = Writer(fout, compression=CompressionType.ZSTD)
        writer.start(profile='', library='boom_tools foxglove_export')
        schema_ids = {sid: writer.register_schema(s.name, s.encoding, s.data) for sid, s in summary.schemas.items()}
        channel_ids = {cid: writer.register_channel(c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0),
                                                     dict(c.metadata))
                       for cid, c in summary.channels.items()}
        topics = {c.topic: c for c in summary.channels.values()}

        def channel(topic, schema, encoding):
            sid = writer.register_schema(schema.name, schema.encoding, schema.data)
            return writer.register_channel(topic, encoding, sid)
        tf_ch = channel(TF_TOPIC, FrameTransforms.get_schema(), 'protobuf')
        scene_ch = channel(SCENE_TOPIC, SceneUpdate.get_schema(), 'protobuf')
        metrics_ch = writer.register_channel(METRICS_TOPIC, 'json', writer.register_schema(
            'boom_view.Metrics', 'jsonschema', json.dumps(METRICS_SCHEMA).encode()))
        description_ch = None
        if '/robot_description' not in topics:
            description_ch = writer.register_channel('/robot_description', 'cdr', writer.register_schema(
                'std_msgs/msg/String', 'ros2msg', message_definition('std_msgs/msg/String').encode()))
        classes = {}
        for schema, chan, message in reader.iter_messages(log_time_order=True):
            t = message.log_time
            if description_ch is not None:
                writer.add_message(description_ch, t, serialize_message(String(data=urdf_from_model(model))), t)
                added['/robot_description'] += 1
                description_ch = None
            writer.add_message(channel_ids[message.channel_id], t, message.data, message.publish_time,
                               message.sequence)
            if chan.topic not in INPUTS:
                continue
            cls = classes.get(schema.name) or classes.setdefault(schema.name, message_class(schema.name))
            frames = builder.take(chan.topic, deserialize_message(message.data, cls))
            if frames is not None and builder.stamp_ns >= next_tf:
                next_tf = builder.stamp_ns + tf_period_ns
                writer.add_message(tf_ch, t, frame_transforms(frames, builder.stamp_ns).encode(), t)
                added[TF_TOPIC] += 1
            if builder.q is not None and t >= next_metrics:
                next_metrics = t + int(METRICS_PERIOD * 1e9)
                writer.add_message(metrics_ch, t, json.dumps(builder.metrics()).encode(), t)
                added[METRICS_TOPIC] += 1
            if builder.q is not None and t >= next_scene:
                next_scene = t + int(SCENE_PERIOD * 1e9)
                with_boom = t >= next_boom
                if with_boom:
                    next_boom = t + int(BOOM_PERIOD * 1e9)
                builder.set_configuration(builder.q)
                writer.add_message(scene_ch, t, builder.update(t, with_boom=with_boom, full_path=with_boom).encode(), t)
                added[SCENE_TOPIC] += 1
        writer.finish()
    return added
