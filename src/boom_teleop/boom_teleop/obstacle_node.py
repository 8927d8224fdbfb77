"""``obstacle_publisher``: publishes the scenario's obstacles on /obstacles and applies edits.

Reads ``obstacles`` and ``obstacle_timeline`` from ``scenario_file``; publishes
the complete set (MarkerArray, transient-local, reliable, depth 1) on every
change and at ``rate`` Hz (boom_ros.obstacle_msgs convention, DELETEALL first: each
array is the complete set); applies timeline commands at their times (clock
starts when /obstacles has ``wait_for_subscribers`` subscribers) and commands
received on ``~/command`` (std_msgs/String, JSON or YAML, see
boom_teleop.obstacle_edit). A bad command is logged and ignored.
"""
from __future__ import annotations

import sys
import time

import yaml
from boom_core.obstacle_groups import obstacles_from_config
from boom_core.obstacles import ObstacleError, ObstacleSet
from boom_ros.node_utils import ConfigError, Param, declare_parameters, run_node
from boom_ros.obstacle_msgs import obstacles_to_marker_array
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from boom_teleop.obstacle_edit import apply_command, parse_command_text, parse_timeline

OBSTACLES_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)

PARAMS = (
    Param('scenario_file', '', 'scenario YAML with obstacles and obstacle_timeline (empty: none)'),
    Param('rate', 2.0, 'periodic republish rate of /obstacles', 'Hz', lo=0.1, hi=100.0),
    Param('frame_id', 'world', 'frame of the markers'),
    Param('wait_for_subscribers', 0, 'start the timeline once /obstacles has this many subscribers',
          lo=0, hi=100),
)


def load_scenario(path: str):
    """``(ObstacleSet, ObstacleTimeline)`` of a scenario file; ConfigError naming the file."""
    if not path:
        return ObstacleSet(), parse_timeline(None)
    try:
        with open(path, encoding='utf-8') as f:
            doc = yaml.safe_load(f) or {}
        return obstacles_from_config(doc.get('obstacles') or []), parse_timeline(doc.get('obstacle_timeline'))
    except (OSError, ObstacleError, yaml.YAMLError) as exc:
        raise ConfigError(f'scenario_file {path!r}: {exc}') from exc


class ObstaclePublisher(Node):
    def __init__(self):
        super().__init__('obstacle_publisher')
        self.p = declare_parameters(self, PARAMS)
        self.obstacles, self.timeline = load_scenario(self.p['scenario_file'])
        self.pub = self.create_publisher(MarkerArray, '/obstacles', OBSTACLES_QOS)
        self.create_subscription(String, '~/command', self._on_command, 10)
        self.t0: float | None = None
        self.t_prev = -1.0
        self.create_timer(1.0 / self.p['rate'], self.publish)
        self.create_timer(0.01, self._run_timeline)
        self.publish()
        self.get_logger().info(f'{len(self.obstacles)} obstacles, {len(self.timeline.times)} timeline events')

    def publish(self) -> None:
        self.pub.publish(obstacles_to_marker_array(self.obstacles, self.get_clock().now().to_msg(), self.p['frame_id']))

    def _apply(self, commands, origin: str) -> None:
        changed = False
        for cmd in commands:
            try:
                self.obstacles = apply_command(self.obstacles, cmd)
                changed = True
                self.get_logger().info(f'{origin}: {cmd["op"]} {cmd.get("id", "")} '
                                       f'wall_ns={time.time_ns()}')
            except (ObstacleError, KeyError, TypeError, ValueError) as exc:
                self.get_logger().error(f'{origin}: {cmd!r} refused: {exc}')
        if changed:
            self.publish()

    def _run_timeline(self) -> None:
        if not self.timeline.times or self.t_prev >= self.timeline.times[-1]:
            return
        if self.t0 is None:
            if self.pub.get_subscription_count() < self.p['wait_for_subscribers']:
                return
            self.t0 = time.monotonic()
            self.get_logger().info(f'timeline started t0_wall_ns={time.time_ns()}')
        t = time.monotonic() - self.t0
        self._apply(self.timeline.due(self.t_prev, t), f'timeline t={t:.3f}')
        self.t_prev = t

    def _on_command(self, msg: String) -> None:
        try:
            commands = parse_command_text(msg.data)
        except ObstacleError as exc:
            self.get_logger().error(f'~/command refused: {exc}')
            return
        self._apply(commands, '~/command')


def main(args=None) -> int:
    return run_node(ObstaclePublisher, args)


if __name__ == '__main__':
    sys.exit(main())
