"""QoS helpers shared by the recorder, the replayer and the test harness.

rosbag2 stores, per topic, the QoS profiles its publishers offered as a YAML
list in the MCAP channel metadata key ``offered_qos_profiles``; the recorder
subscribes with a profile compatible with all of them (reliable only if every
publisher is reliable, transient-local only if every one is), and the
replayer publishes with the first recorded profile.
"""
from __future__ import annotations

from collections.abc import Iterable

import yaml
from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

# rmw's "unspecified / infinite" duration as rosbag2 writes it: 2^63-1 ns.
_INFINITE_NS = 9223372036854775807


def _duration_dict(d: Duration) -> dict:
    ns = int(d.nanoseconds)
    if ns <= 0 or ns >= _INFINITE_NS:
        ns = _INFINITE_NS
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def _duration_from(d: dict | None) -> Duration:
    if not d:
        return Duration()
    ns = int(d.get('sec', 0)) * 1_000_000_000 + int(d.get('nsec', 0))
    return Duration() if ns >= _INFINITE_NS else Duration(nanoseconds=ns)


def profile_to_dict(qos: QoSProfile) -> dict:
    """One QoS profile in rosbag2's YAML layout (policy enums as integers)."""
    return {
        'history': int(qos.history), 'depth': int(qos.depth),
        'reliability': int(qos.reliability), 'durability': int(qos.durability),
        'deadline': _duration_dict(qos.deadline), 'lifespan': _duration_dict(qos.lifespan),
        'liveliness': int(qos.liveliness),
        'liveliness_lease_duration': _duration_dict(qos.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(qos.avoid_ros_namespace_conventions),
    }


def profile_from_dict(d: dict) -> QoSProfile:
    """Inverse of :func:`profile_to_dict`; history depth 0 with KEEP_LAST becomes 10."""
    history = HistoryPolicy(int(d.get('history', HistoryPolicy.KEEP_LAST)))
    if history not in (HistoryPolicy.KEEP_LAST, HistoryPolicy.KEEP_ALL):
        history = HistoryPolicy.KEEP_LAST
    depth = int(d.get('depth', 10)) or 10
    reliability = ReliabilityPolicy(int(d.get('reliability', ReliabilityPolicy.RELIABLE)))
    if reliability not in (ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT):
        reliability = ReliabilityPolicy.RELIABLE
    durability = DurabilityPolicy(int(d.get('durability', DurabilityPolicy.VOLATILE)))
    if durability not in (DurabilityPolicy.VOLATILE, DurabilityPolicy.TRANSIENT_LOCAL):
        durability = DurabilityPolicy.VOLATILE
    liveliness = LivelinessPolicy(int(d.get('liveliness', LivelinessPolicy.AUTOMATIC)))
    if liveliness not in (LivelinessPolicy.AUTOMATIC, LivelinessPolicy.MANUAL_BY_TOPIC):
        liveliness = LivelinessPolicy.AUTOMATIC
    return QoSProfile(history=history, depth=depth, reliability=reliability,
                      durability=durability, liveliness=liveliness,
                      deadline=_duration_from(d.get('deadline')),
                      lifespan=_duration_from(d.get('lifespan')),
                      liveliness_lease_duration=_duration_from(d.get('liveliness_lease_duration')))


def profiles_to_yaml(profiles: Iterable[QoSProfile]) -> str:
    """The ``offered_qos_profiles`` metadata value: a YAML list of profile dicts."""
    return yaml.safe_dump([profile_to_dict(p) for p in profiles], sort_keys=False)


def profiles_from_yaml(text: str | None) -> list[QoSProfile]:
    """Parse ``offered_qos_profiles``; an empty or missing value gives an empty list."""
    if not text:
        return []
    data = yaml.safe_load(text) or []
    return [profile_from_dict(d) for d in data if isinstance(d, dict)]


def adapted_subscription_qos(offered: list[QoSProfile], depth: int = 100) -> QoSProfile:
    """A subscription profile compatible with every offered publisher profile.

    Reliable iff all publishers are reliable; transient-local iff all are
    (so late-joining subscribers still get latched messages); keep-last
    ``depth``. With no publisher known: reliable, volatile.
    """
    reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
    latched = bool(offered) and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                    for p in offered)
    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
