"""MCAP recorder: subscribes to declared topics at once and to others as they appear; rosbag2-compatible MCAP.

File layout (what rosbag2's MCAP storage plugin writes, readable by ``mcap``,
``mcap_ros2`` and ``rosbags``): profile ``ros2``; one schema per type,
encoding ``ros2msg``, text from :func:`boom_tools.msgdefs.message_definition`;
one channel per topic, message encoding ``cdr``, channel metadata
``offered_qos_profiles`` (YAML list, rosbag2 layout); messages with
``log_time`` = receive time and ``publish_time`` = the publisher's source
timestamp, both ns since the Unix epoch; zstd-compressed chunks with message
indexes and a summary section.

Crash bound: a chunk is closed when it exceeds ``chunk_size`` bytes
(uncompressed) or when ``flush_period`` s have passed since the last flush,
and the stream is flushed to the OS then. After a SIGKILL (or power loss of
the process, not of the OS) :func:`salvage` recovers every message except
those of the open chunk: at most the last ``flush_period`` s (default 0.5 s)
and at most ``chunk_size`` bytes (default 256 KiB) of data.
"""
from __future__ import annotations

import dataclasses
import os
import sys
import threading
import time
from collections import Counter
from collections.abc import Iterable, Sequence

from mcap.writer import CompressionType, Writer

from boom_tools.msgdefs import MessageDefinitionError, message_class, message_definition
from boom_tools.qos import adapted_subscription_qos, profiles_to_yaml
from boom_tools.topics import TopicSpec

DEFAULT_EXCLUDED = ('/rosout', '/parameter_events')
DEFAULT_CHUNK_SIZE = 256 * 1024  # bytes, uncompressed
DEFAULT_FLUSH_PERIOD = 0.5  # s
DEFAULT_TAKE_PERIOD = 0.01  # s between two batches of taken messages
#: keep-last depth of every recorder subscription: 10 s of the fastest topic (500 Hz), so a recorder
#: thread starved by a busy machine for seconds loses nothing (depth 100 had left gaps of 2.5 s in
#: /joint_states and /drive/command recordings of a graph whose loops kept running)
DEFAULT_HISTORY_DEPTH = 5000


@dataclasses.dataclass(frozen=True)
class RecordStats:
    """Per-topic counts at the end of a recording; ``lost`` = received - written."""

    path: str
    received: dict
    written: dict
    errors: tuple = ()

    @property
    def lost(self) -> dict:
        return {t: n - self.written.get(t, 0) for t, n in self.received.items()
                if n != self.written.get(t, 0)}

    def summary(self) -> str:
        total_r, total_w = sum(self.received.values()), sum(self.written.values())
        text = f'recorded {total_w}/{total_r} messages on {len(self.written)} topics to {self.path}'
        if self.lost:
            text += f'; LOST {self.lost}'
        for e in self.errors:
            text += f'\n  {e}'
        return text


class McapSink:
    """Thread-safe rosbag2-style MCAP writer with size- and time-bounded chunks."""

    def __init__(self, path: str | os.PathLike, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 flush_period: float = DEFAULT_FLUSH_PERIOD):
        self.path = str(path)
        os.makedirs(os.path.dirname(os.path.abspath(self.path)), exist_ok=True)
        self._stream = open(self.path, 'wb')  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile='ros2', library='boom_tools')
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._lock = threading.Lock()
        self.flush_period = flush_period
        self._last_flush = time.monotonic()
        self._pending = 0
        self.closed = False
        self.error = ''     # why the file stopped being written (a full disk), '' while it is

    def _failed(self, exc: OSError) -> None:
        """The OS refused a write (ENOSPC: disk full, EIO ...): stop writing this file, say so once.
        The messages written until the last flush stay readable with :func:`salvage`."""
        self.closed = True
        self.error = f'recording stopped: writing {self.path} failed: {exc}'
        print(f'[recorder] {self.error}; the graph keeps running', file=sys.stderr, flush=True)
        try:
            self._stream.close()
        except OSError:
            pass

    def add_channel(self, topic: str, type_name: str, qos_yaml: str = '') -> int:
        """Register ``topic`` of ``type_name`` (``pkg/msg/Name``); its channel id."""
        with self._lock:
            if topic in self._channels:
                return self._channels[topic]
            if self.closed:
                return -1       # nothing is written any more (write raises ValueError)
            if type_name not in self._schemas:
                self._schemas[type_name] = self._writer.register_schema(
                    name=type_name, encoding='ros2msg',
                    data=message_definition(type_name).encode('utf-8'))
            metadata = {'offered_qos_profiles': qos_yaml} if qos_yaml else {}
            cid = self._writer.register_channel(topic=topic, message_encoding='cdr',
                                                schema_id=self._schemas[type_name], metadata=metadata)
            self._channels[topic] = cid
            return cid

    def write(self, channel_id: int, data: bytes, log_time: int, publish_time: int,
              sequence: int = 0) -> None:
        with self._lock:
            if self.closed:
                raise ValueError('write after close')
            try:
                self._writer.add_message(channel_id=channel_id, log_time=log_time, data=data,
                                         publish_time=publish_time, sequence=sequence)
                self._pending += 1
                self._maybe_flush_locked()
            except OSError as exc:
                self._failed(exc)
                raise ValueError(self.error) from exc

    def maybe_flush(self) -> None:
        """Close the open chunk if it is older than ``flush_period`` (call periodically)."""
        with self._lock:
            if not self.closed:
                try:
                    self._maybe_flush_locked()
                except OSError as exc:
                    self._failed(exc)

    def _maybe_flush_locked(self) -> None:
        now = time.monotonic()
        if self._pending and now - self._last_flush >= self.flush_period:
            self._writer.flush()
            self._pending = 0
            self._last_flush = now

    def close(self) -> None:
        """Write the summary (indexes, statistics) and close the file."""
        with self._lock:
            if self.closed:
                return
            self.closed = True
            try:
                self._writer.finish()
                self._stream.close()
            except OSError as exc:
                self._failed(exc)


def _never_called(_msg) -> None:  # pragma: no cover - the recorder takes its messages itself
    raise AssertionError('the recorder node is never spun')


def _topic_selected(topic: str, topics: Sequence[str] | None, exclude: Iterable[str]) -> bool:
    if topics:
        return topic in topics
    return topic not in exclude and not topic.startswith('/_')


class Recorder:
    """Record topics to MCAP from a private rclpy context (usable inside another program).

    ``topics=None`` records every topic that appears (except ``exclude``,
    default /rosout and /parameter_events); the graph is polled every
    ``poll_period`` s and a raw (serialized) subscription is created for each
    new topic with a publisher, with a QoS compatible with its publishers.

    ``expected`` declares publishers before they exist (:class:`TopicSpec`,
    one per publisher: topic, type, QoS; e.g. the ``publishes`` lists of
    config/boom_recorder.yaml): :meth:`start` subscribes to their (selected) topics at
    once, with a QoS compatible with the declared profiles, so a recorder
    started before the nodes records their first messages. A topic's channel
    is registered when the poll first sees its publishers or its first message
    arrives, whichever comes first, with the publishers' profiles the graph
    reports then (the declared ones if the graph does not know them yet).
    """

    def __init__(self, path: str | os.PathLike, topics: Sequence[str] | None = None,
                 exclude: Iterable[str] = DEFAULT_EXCLUDED, poll_period: float = 0.5,
                 chunk_size: int = DEFAULT_CHUNK_SIZE, flush_period: float = DEFAULT_FLUSH_PERIOD,
                 node_name: str = 'boom_recorder', expected: Iterable[TopicSpec] = (),
                 take_period: float = DEFAULT_TAKE_PERIOD):
        self.sink = McapSink(path, chunk_size, flush_period)
        self.topics = list(topics) if topics else None
        self.exclude = tuple(exclude)
        self.poll_period = poll_period
        self.take_period = take_period
        self.node_name = node_name
        self.expected = tuple(expected)
        self.received: Counter = Counter()
        self.written: Counter = Counter()
        self.errors: list[str] = []
        self._subs: dict = {}
        self._types: dict[str, str] = {}  # topic -> type subscribed
        self._declared: dict[str, list] = {}  # topic -> declared publisher QoS profiles
        self._channels: dict[str, int] = {}  # topic -> MCAP channel id
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._stats: RecordStats | None = None

    @property
    def path(self) -> str:
        return self.sink.path

    @property
    def subscribed_topics(self) -> list[str]:
        return sorted(self._subs)

    def start(self) -> Recorder:
        """Create the node, subscribe to the ``expected`` topics, start the recording thread; returns self."""
        import rclpy
        from rclpy.context import Context
        self._context = Context()
        rclpy.init(context=self._context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self._node = rclpy.create_node(self.node_name, context=self._context, enable_rosout=False,
                                       start_parameter_services=False)
        self._subscribe_expected()
        self._poll_graph()
        self._thread = threading.Thread(target=self._spin, name='recorder-spin', daemon=True)
        self._thread.start()
        return self

    def _spin(self) -> None:
        """The recording loop: every ``take_period`` s take every queued message of every subscription
        (raw bytes and their message info, as rclpy's executors take them), flush the file when due,
        poll the graph every ``poll_period`` s.

        No executor: the node is never spun. Waking once per period for a batch instead of once per
        message (an executor's wait set) costs ~10x less CPU at the graph's ~1000 messages/s; the
        subscriptions' keep-last depth (:data:`DEFAULT_HISTORY_DEPTH`) holds 10 s of the fastest topic
        (500 Hz), far more than a period, also when a busy machine starves this thread.
        """
        next_poll = time.monotonic() + self.poll_period
        while not self._stop.wait(self.take_period) and self._context.ok():
            for topic, sub in list(self._subs.items()):
                if sub is not None:
                    self._take_all(topic, sub)
            self.sink.maybe_flush()
            if time.monotonic() >= next_poll:
                next_poll = time.monotonic() + self.poll_period
                self._poll_graph()

    def _take_all(self, topic: str, sub) -> None:
        from rclpy.exceptions import InvalidHandle
        try:
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
                    self._on_message(topic, *taken)
        except InvalidHandle:   # destroyed (re-subscribed) meanwhile
            pass

    def _subscribe_expected(self) -> None:
        specs: dict[str, list[TopicSpec]] = {}
        for spec in self.expected:
            if _topic_selected(spec.name, self.topics, self.exclude):
                specs.setdefault(spec.name, []).append(spec)
        for topic, same in specs.items():
            types = sorted({s.type_name for s in same})
            if len(types) > 1:
                self._subs[topic] = None
                self.errors.append(f'{topic} not recorded: declared with several types {types}')
                continue
            self._declared[topic] = [s.profile() for s in same]
            self._subscribe(topic, types[0], self._declared[topic])

    def _poll_graph(self) -> None:
        for topic, _types in self._node.get_topic_names_and_types():
            if not _topic_selected(topic, self.topics, self.exclude) or (
                    topic in self._subs and (topic in self._channels or self._subs[topic] is None)):
                continue
            infos = self._node.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            offered = [i.qos_profile for i in infos]
            published = infos[0].topic_type
            if topic in self._subs and self._types[topic] != published:  # declared wrongly: never matches
                self.errors.append(f'{topic}: declared {self._types[topic]}, published as {published}; '
                                   'subscribed when discovered')
                self._node.destroy_subscription(self._subs.pop(topic))
            if topic not in self._subs:
                self._subscribe(topic, published, offered)
            if self._subs[topic] is not None:
                self._channel(topic, offered)

    def _subscribe(self, topic: str, type_name: str, offered: list) -> None:
        """A raw subscription compatible with ``offered`` (None in ``_subs`` if the type is unusable)."""
        try:
            msg_type = message_class(type_name)
            message_definition(type_name)  # the schema its channel will need
        except (MessageDefinitionError, ValueError) as exc:
            self._subs[topic] = None
            self.errors.append(f'{topic} [{type_name}] not recorded: {exc}')
            return
        self._types[topic] = type_name
        self._subs[topic] = self._node.create_subscription(
            msg_type, topic, _never_called, adapted_subscription_qos(offered, DEFAULT_HISTORY_DEPTH), raw=True)

    def _channel(self, topic: str, offered: list | None = None) -> int:
        """The topic's channel id, registered now with ``offered`` (else the graph's, else the declared profiles)."""
        cid = self._channels.get(topic)
        if cid is None:
            if not offered:
                offered = ([i.qos_profile for i in self._node.get_publishers_info_by_topic(topic)]
                           or self._declared.get(topic, []))
            cid = self._channels[topic] = self.sink.add_channel(
                topic, self._types[topic], profiles_to_yaml(offered))
        return cid

    def _on_message(self, topic: str, data: bytes, info: dict) -> None:
        self.received[topic] += 1
        log_time = info.get('received_timestamp') or time.time_ns()
        publish_time = info.get('source_timestamp') or log_time
        try:
            self.sink.write(self._channel(topic), data, log_time, publish_time,
                            int(info.get('publication_sequence_number', 0)) & 0xFFFFFFFF)
            self.written[topic] += 1
        except ValueError:  # closed while stopping
            pass

    def wait_for_topics(self, topics: Iterable[str], timeout: float = 10.0) -> bool:
        """Wait until every topic has a subscription (polling); True if they all do."""
        want = set(topics)
        deadline = time.monotonic() + timeout
        while not want <= set(self._subs):
            if time.monotonic() > deadline:
                return False
            self._stop.wait(0.02)
        return True

    def stop(self) -> RecordStats:
        """Stop the spin thread, finish the file (summary, indexes); the counts."""
        if self._stats is not None:
            return self._stats
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            for topic, sub in list(self._subs.items()):   # what arrived since the last period
                if sub is not None:
                    self._take_all(topic, sub)
            self._node.destroy_node()
            self._context.try_shutdown()
        self.sink.close()
        if self.sink.error:
            self.errors.append(self.sink.error)
        self._stats = RecordStats(self.path, dict(self.received), dict(self.written),
                                  tuple(self.errors))
        return self._stats


def salvage(src: str | os.PathLike, dst: str | os.PathLike) -> int:
    """Rewrite a truncated MCAP (writer SIGKILLed) into a complete indexed file; messages recovered.

    Reads ``src`` with mcap's streaming reader until the first damaged or
    missing record (the open chunk of the killed writer) and writes every
    schema, channel and message read before it to ``dst``. The reason the
    reading stopped is left in ``salvage.last_damage`` ('' if the file was whole).
    """
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    schemas, channels, messages = {}, {}, []
    salvage.last_damage = ''
    with open(src, 'rb') as f:
        try:
            for rec in StreamReader(f, skip_magic=False).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    messages.append(rec)
        except Exception as exc:  # noqa: BLE001 - any damage ends the readable prefix
            salvage.last_damage = f'{type(exc).__name__}: {exc}'
    with open(dst, 'wb') as out:
        w = Writer(out, compression=CompressionType.ZSTD)
        w.start(profile='ros2', library='boom_tools salvage')
        sid = {k: w.register_schema(s.name, s.encoding, s.data) for k, s in schemas.items()}
        cid = {k: w.register_channel(c.topic, c.message_encoding, sid.get(c.schema_id, 0), c.metadata)
               for k, c in channels.items()}
        n = 0
        for m in messages:
            if m.channel_id in cid:
                w.add_message(cid[m.channel_id], m.log_time, m.data, m.publish_time, m.sequence)
                n += 1
        w.finish()
    return n
