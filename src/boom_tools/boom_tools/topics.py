"""Topics declared ahead of discovery, so the recorder can subscribe before their publishers exist.

One text form, used by ``boom record`` arguments and by the ``publishes``
lists of config/boom_recorder.yaml: ``NAME:TYPE[:QOS]``, e.g.
``/joint_states:sensor_msgs/msg/JointState`` or
``/planner/status:std_msgs/msg/String:latched``. ``QOS`` uses the words of
docs/interfaces.md: a history depth (``10``, the default: reliable, volatile,
keep last) or ``latched`` (reliable, transient local, depth 1). No rclpy here
(the launcher validates its file without it); :meth:`TopicSpec.profile` builds
the ``QoSProfile``.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

_TYPE = re.compile(r'^[A-Za-z][\w]*/msg/[A-Za-z]\w*$')
_QOS = re.compile(r'^(latched|[1-9]\d*)$')


@dataclass(frozen=True)
class TopicSpec:
    """One publisher expected on ``name``: its type (``pkg/msg/Name``) and QoS (``'10'`` | ``'latched'``)."""

    name: str
    type_name: str
    qos: str = '10'

    def __post_init__(self):
        if not self.name.startswith('/') or ':' in self.name:
            raise ValueError(f'topic {self.name!r}: expected an absolute name (/a/b)')
        if not _TYPE.match(self.type_name):
            raise ValueError(f'topic {self.name}: type {self.type_name!r}: expected pkg/msg/Name')
        if not _QOS.match(self.qos):
            raise ValueError(f'topic {self.name}: QoS {self.qos!r}: expected a depth (10) or latched')

    def profile(self):
        """The publisher's ``rclpy.qos.QoSProfile`` this declaration stands for."""
        from boom_ros.node_utils import LATCHED_QOS
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        if self.qos == 'latched':
            return LATCHED_QOS
        return QoSProfile(depth=int(self.qos), reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)

    def __str__(self) -> str:
        return f'{self.name}:{self.type_name}:{self.qos}'


def parse_topic(text: str) -> tuple[str, TopicSpec | None]:
    """``'NAME'`` -> ``(NAME, None)``; ``'NAME:TYPE[:QOS]'`` -> ``(NAME, TopicSpec)``; ValueError if malformed."""
    parts = str(text).strip().split(':')
    if len(parts) == 1:
        return parts[0], None
    if len(parts) > 3:
        raise ValueError(f'{text!r}: expected NAME[:TYPE[:QOS]]')
    return parts[0], TopicSpec(*parts)
