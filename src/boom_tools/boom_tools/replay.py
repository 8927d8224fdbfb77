"""MCAP replay: republish the recorded serialized messages with their recorded timing.

Message k is published at wall time ``T0 + (log_time_k - log_time_first - start_offset) / rate``;
the schedule is absolute (no drift accumulates), waits use ``Event.wait``.
Publishers use the first profile of the channel's ``offered_qos_profiles``
metadata (rosbag2 layout) when present, else reliable/volatile depth 100.
With ``clock``, rosgraph_msgs/Clock is published on /clock with the recorded
time before every message and at ``clock_rate`` Hz in between.
"""
from __future__ import annotations

import sys
import threading
import time
from dataclasses import dataclass

from rclpy.qos import QoSProfile

from boom_tools.msgdefs import message_class
from boom_tools.qos import profiles_from_yaml

#: s the replay waits at its end for the subscribers to acknowledge what it published (a process
#: that exits right after its last write loses that write: the replay test missed exactly one)
ACK_TIMEOUT = 2.0


@dataclass(frozen=True)
class ReplayOptions:
    """Replay settings; ``rate`` > 0 is the time scale (2 = twice as fast)."""

    rate: float = 1.0
    loop: bool = False
    topics: tuple[str, ...] = ()
    exclude: tuple[str, ...] = ()
    start_offset: float = 0.0  # s into the recording
    clock: bool = False
    clock_rate: float = 40.0  # Hz
    wait_for_subscribers: int = 0  # per topic, before starting (timeout 10 s)

    def __post_init__(self):
        if not self.rate > 0:
            raise ValueError(f'rate: must be > 0, got {self.rate!r}')
        if self.start_offset < 0:
            raise ValueError(f'start_offset: must be >= 0 s, got {self.start_offset!r}')
        if not self.clock_rate > 0:
            raise ValueError(f'clock_rate: must be > 0 Hz, got {self.clock_rate!r}')


def _selected(topic: str, opts: ReplayOptions) -> bool:
    return (not opts.topics or topic in opts.topics) and topic not in opts.exclude


def plausible_joint_states(msgs, joint_channels, model=None) -> tuple[list, int]:
    """``msgs`` without the /joint_states messages (channels ``joint_channels``) that are malformed or
    physically impossible (:mod:`boom_ros.plausibility`, judged on the log times against the last
    accepted one); (kept messages, number skipped). Replaying them would feed every consumer values
    no boom can have."""
    from boom_core.robot.model import load_model
    from boom_ros.joint_msgs import JointMsgError, joint_state_from_bytes
    from boom_ros.plausibility import JointPlausibility
    gate = JointPlausibility.of(model or load_model())
    kept, skipped = [], 0
    for m in msgs:
        if m[0] in joint_channels:
            try:
                s = joint_state_from_bytes(m[2])
                bad = gate.check(m[1] * 1e-9, s.q, s.qd) is not None
            except (JointMsgError, ValueError, TypeError):
                bad = True
            if bad:
                skipped += 1
                continue
        kept.append(m)
    return kept, skipped


def read_recording(path: str, opts: ReplayOptions):
    """``(channels {id: (topic, type, qos)}, messages [(channel_id, log_time, data)])`` in log-time order;
    malformed or physically impossible /joint_states are left out (:func:`plausible_joint_states`,
    the number is printed)."""
    from mcap.reader import make_reader
    with open(path, 'rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = summary.schemas if summary else {}
        chans = {}
        for cid, ch in (summary.channels if summary else {}).items():
            if not _selected(ch.topic, opts):
                continue
            profiles = profiles_from_yaml(ch.metadata.get('offered_qos_profiles'))
            qos = profiles[0] if profiles else QoSProfile(depth=100)
            chans[cid] = (ch.topic, schemas[ch.schema_id].name, qos)
        msgs = [(m.channel_id, m.log_time, m.data)
                for _, ch, m in reader.iter_messages(topics=[c[0] for c in chans.values()],
                                                     log_time_order=True)
                if m.channel_id in chans]
    joint = {cid for cid, (topic, t, _) in chans.items() if topic == '/joint_states' and t == 'sensor_msgs/msg/JointState'}
    if joint:
        msgs, skipped = plausible_joint_states(msgs, joint)
        if skipped:
            print(f'[replay] skipped {skipped} /joint_states message(s): malformed or physically impossible',
                  file=sys.stderr)
    return chans, msgs


class Replayer:
    """Publish a recording from a private rclpy context; :meth:`run` blocks until done or stopped."""

    def __init__(self, path: str, opts: ReplayOptions = ReplayOptions(), node_name: str = 'boom_replay'):
        self.path = path
        self.opts = opts
        self.node_name = node_name
        self.stop_event = threading.Event()
        self.published = 0

    def run(self) -> int:
        """Replay (repeatedly with ``loop``); number of messages published."""
        import rclpy
        from rclpy.context import Context
        from rclpy.duration import Duration
        from rosgraph_msgs.msg import Clock
        chans, msgs = read_recording(self.path, self.opts)
        ctx = Context()
        rclpy.init(context=ctx, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        node = rclpy.create_node(self.node_name, context=ctx, enable_rosout=False,
                                 start_parameter_services=False)
        try:
            pubs = {cid: node.create_publisher(message_class(t), topic, qos)
                    for cid, (topic, t, qos) in chans.items()}
            clock_pub = node.create_publisher(Clock, '/clock', 10) if self.opts.clock else None
            self._wait_for_subscribers(pubs)
            first = msgs[0][1] if msgs else 0
            offset_ns = int(self.opts.start_offset * 1e9)
            todo = [m for m in msgs if m[1] - first >= offset_ns]
            while not self.stop_event.is_set():
                self._play_once(todo, first + offset_ns, pubs, clock_pub)
                if not self.opts.loop or not todo:
                    break
            for pub in pubs.values():        # the reliable ones: delivered before the node goes
                pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT))
        finally:
            node.destroy_node()
            ctx.try_shutdown()
        return self.published

    def _wait_for_subscribers(self, pubs) -> None:
        n = self.opts.wait_for_subscribers
        deadline = time.monotonic() + 10.0
        while n and time.monotonic() < deadline and not self.stop_event.is_set():
            if all(p.get_subscription_count() >= n for p in pubs.values()):
                return
            self.stop_event.wait(0.02)

    def _play_once(self, msgs, t_first: int, pubs, clock_pub) -> None:
        from builtin_interfaces.msg import Time
        from rosgraph_msgs.msg import Clock
        start = time.monotonic()
        clock_period = 1.0 / self.opts.clock_rate

        def publish_clock(ns: int) -> None:
            clock_pub.publish(Clock(clock=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)))

        for cid, log_time, data in msgs:
            due = start + (log_time - t_first) / 1e9 / self.opts.rate
            while True:
                left = due - time.monotonic()
                if left <= 0 or self.stop_event.is_set():
                    break
                if clock_pub is not None:
                    elapsed = (time.monotonic() - start) * self.opts.rate
                    publish_clock(t_first + int(elapsed * 1e9))
                    self.stop_event.wait(min(left, clock_period))
                else:
                    self.stop_event.wait(left)
            if self.stop_event.is_set():
                return
            if clock_pub is not None:
                publish_clock(log_time)
            pubs[cid].publish(data)
            self.published += 1


def replay(path: str, opts: ReplayOptions = ReplayOptions(),
           stop_event: threading.Event | None = None) -> int:
    """Convenience wrapper of :class:`Replayer`; messages published."""
    r = Replayer(path, opts)
    if stop_event is not None:
        r.stop_event = stop_event
    return r.run()
