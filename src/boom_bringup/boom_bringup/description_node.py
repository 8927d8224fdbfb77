"""``robot_description``: publishes the boom's URDF latched on /robot_description and the viewer-side
joint state of its URDF joints on /robot_joint_states.

* ``/robot_description`` (std_msgs/String, reliable, transient local, depth 1): the URDF that
  :func:`boom_core.robot.urdf.urdf_from_model` generates from ``robot_file``, published once;
* ``/robot_joint_states`` (sensor_msgs/JointState, QoS 10): the URDF joints (``theta1..theta5``
  for the linkage strokes, ``s6``, ``beta1..beta6``; chain order) of the latest /joint_states,
  :func:`boom_core.robot.urdf.urdf_joint_state`, at ``rate`` Hz with the source stamp, so that
  robot_state_publisher (``-r joint_states:=/robot_joint_states``) can draw the boom on a full
  ROS 2 install. /joint_states is subscribed only while /robot_joint_states has a subscriber
  (checked every ``idle_check_period`` s; the publish timer exists only then), so the node costs
  next to nothing while nobody watches.
"""
from __future__ import annotations

import sys

from boom_core.robot.model import ModelError, load_model
from boom_core.robot.urdf import urdf_from_model, urdf_joint_names, urdf_joint_state
from boom_ros.joint_msgs import JointMsgError, joint_state_from_msg, joint_state_to_msg
from boom_ros.node_utils import LATCHED_QOS, ConfigError, declare_parameters, run_node
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

NODE_NAME = 'robot_description'


class RobotDescription(Node):
    def __init__(self):
        super().__init__(NODE_NAME)
        self.p = declare_parameters(self, NODE_NAME)
        try:
            self.model = load_model(self.p['robot_file'] or None)
        except ModelError as exc:
            raise ConfigError(f'robot_file: {exc}') from exc
        self.names = urdf_joint_names(self.model)
        urdf = urdf_from_model(self.model)
        self.create_publisher(String, '/robot_description', LATCHED_QOS).publish(String(data=urdf))
        self.pub = self.create_publisher(JointState, '/robot_joint_states', 10)
        self.sub = self.timer = None
        self.latest: JointState | None = None
        self.create_timer(self.p['idle_check_period'], self._follow_subscribers)
        self.get_logger().info(f'/robot_description: URDF of {self.model.name} ({len(urdf)} characters, '
                               f'joints {", ".join(self.names)})')

    def _follow_subscribers(self) -> None:
        """Subscribe to /joint_states while /robot_joint_states has a subscriber, else unsubscribe."""
        wanted = self.pub.get_subscription_count() > 0
        if wanted and self.sub is None:
            self.sub = self.create_subscription(JointState, '/joint_states', self._on_joint_states, 10)
            self.timer = self.create_timer(1.0 / self.p['rate'], self._publish)
        elif not wanted and self.sub is not None:
            self.destroy_subscription(self.sub)
            self.destroy_timer(self.timer)
            self.sub, self.timer, self.latest = None, None, None

    def _on_joint_states(self, msg: JointState) -> None:
        self.latest = msg

    def _publish(self) -> None:
        msg, self.latest = self.latest, None
        if msg is None:
            return
        try:
            sample = joint_state_from_msg(msg)
        except JointMsgError as exc:
            self.get_logger().warning(f'/joint_states refused: {exc}', throttle_duration_sec=5.0)
            return
        theta, theta_dot = urdf_joint_state(self.model, sample.q, sample.qd)
        out = joint_state_to_msg(sample.stamp, theta, theta_dot, self.names)
        self.pub.publish(out)


def main(args=None) -> int:
    return run_node(RobotDescription, args)


if __name__ == '__main__':
    sys.exit(main())
