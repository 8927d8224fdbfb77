"""``obstacle_publisher``: publishes the scenario's obstacles on /obstacles and applies edits.

Reads ``obstacles`` and ``obstacle_timeline`` from ``scenario_file``; publishes
the complete set (MarkerArray, transient-local, reliable, depth 1) on every
change and at ``rate`` Hz (boom_ros.obstacle_msgs convention, DELETEALL first: each
array is the complete set). The timeline is played with
:func:`boom_core.world.scenario.world_at` - exactly what the lockstep simulation
uses, moves with a duration glide at constant speed and carry their velocity -
sampled at ``timeline_rate`` (clock starts when /obstacles has
``wait_for_subscribers`` subscribers). Commands received on ``~/command``
(std_msgs/String, JSON or YAML, see boom_teleop.obstacle_edit) edit the base
set under the timeline at once. A bad command is logged and ignored.
"""
from __future__ import annotations

import sys
import time

from boom_core.world.obstacles import ObstacleError, ObstacleSet
from boom_core.world.scenario import ScenarioError, load_obstacle_file, world_at
from boom_ros.node_utils import LATCHED_QOS, ConfigError, declare_parameters, run_node
from boom_ros.obstacle_msgs import obstacles_to_marker_array
from rclpy.node import Node
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from boom_teleop.obstacle_edit import apply_command, parse_command_text


NODE_NAME = 'obstacle_publisher'


def load_scenario(path: str):
    """``(ObstacleSet, timeline events)`` of a scenario file; ConfigError naming the file."""
    if not path:
        return ObstacleSet(), ()
    try:
        return load_obstacle_file(path)
    except ScenarioError as exc:
        raise ConfigError(f'scenario_file {path!r}: {exc}') from exc


class ObstaclePublisher(Node):
    def __init__(self):
        super().__init__(NODE_NAME)
        self.p = declare_parameters(self, NODE_NAME)
        self.base, self.timeline = load_scenario(self.p['scenario_file'])
        self.obstacles = self.base
        self.pub = self.create_publisher(MarkerArray, '/obstacles', LATCHED_QOS)
        self.create_subscription(String, '~/command', self._on_command, 10)
        self.t0: float | None = None
        self.create_timer(1.0 / self.p['rate'], self.publish)
        self.create_timer(1.0 / self.p['timeline_rate'], self._run_timeline)
        self.publish()
        self.get_logger().info(f'{len(self.base)} obstacles, {len(self.timeline)} timeline events')

    def publish(self) -> None:
        self.pub.publish(obstacles_to_marker_array(self.obstacles, self.get_clock().now().to_msg(), self.p['frame_id']))

    def _refresh(self, origin: str) -> None:
        """Recompute the current set (base + timeline at t); publish when it changed."""
        t = 0.0 if self.t0 is None else time.monotonic() - self.t0
        world = world_at(self.base, self.timeline, t) if self.t0 is not None else self.base
        if world.pose_signature() != self.obstacles.pose_signature():
            self.obstacles = world
            self.publish()
            self.get_logger().info(f'{origin}: {len(world)} obstacles wall_ns={time.time_ns()}',
                                   throttle_duration_sec=1.0)

    def _run_timeline(self) -> None:
        if not self.timeline:
            return
        if self.t0 is None:
            if self.pub.get_subscription_count() < self.p['wait_for_subscribers']:
                return
            self.t0 = time.monotonic()
            self.get_logger().info(f'timeline started t0_wall_ns={time.time_ns()}')
        self._refresh(f'timeline t={time.monotonic() - self.t0:.3f}')

    def _on_command(self, msg: String) -> None:
        try:
            for event in parse_command_text(msg.data):
                self.base = apply_command(self.base, event)
                self.get_logger().info(f'~/command: {event.action} {event.obstacle_id} wall_ns={time.time_ns()}')
        except ObstacleError as exc:
            self.get_logger().error(f'~/command refused: {exc}')
            return
        self._refresh('~/command')


def main(args=None) -> int:
    return run_node(ObstaclePublisher, args)


if __name__ == '__main__':
    sys.exit(main())
