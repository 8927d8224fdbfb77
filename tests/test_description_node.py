"""robot_description (boom_bringup): the URDF latched on /robot_description and the URDF joint states.

A late subscriber gets the URDF of boom_core.robot.urdf; /robot_joint_states carries the URDF joints
(theta1..theta5 = the linkage angles, s6, beta1..beta6) of each /joint_states with its stamp:
positions = Kinematics.joint_angles(q) (the chain angles of boom_core's FK), velocities = the linkage
transmission times qd, checked against a finite difference of the angles.
"""
import numpy as np
import pytest
from boom_core.robot.kinematics import Kinematics
from boom_core.robot.model import LINKAGE_NAMES
from boom_core.robot.urdf import urdf_from_model, urdf_joint_names
from boom_ros.joint_msgs import joint_state_to_msg
from boom_ros.node_utils import LATCHED_QOS
from harness import launch_nodes, ros_node  # noqa: F401
from sensor_msgs.msg import JointState
from std_msgs.msg import String

pytestmark = pytest.mark.graph


def test_description_is_latched_and_joint_states_follow_in_urdf_joints(launch_nodes, ros_node, model):  # noqa: F811
    launch_nodes('boom_bringup.description_node', name='robot_description',
                 params={'rate': 50.0, 'idle_check_period': 0.1})
    ros_node.wait_for_publishers('/robot_description')
    (urdf,) = ros_node.collect('/robot_description', String, 1, qos=LATCHED_QOS)
    assert urdf.msg.data == urdf_from_model(model)
    col = ros_node.subscribe('/robot_joint_states', JointState)
    ros_node.wait_for_subscribers('/joint_states', 1, timeout=10.0)     # it follows our subscription
    rng = np.random.default_rng(8)
    q = rng.uniform(model.q_min, model.q_max)
    qd = rng.uniform(-model.qd_max, model.qd_max)
    pub = ros_node.publisher('/joint_states', JointState, 10)
    msg = joint_state_to_msg(123.25, q, qd)
    got = None
    for _ in range(100):
        pub.publish(msg)
        if col.wait(1, timeout=0.1):
            got = col.items[-1].msg
            break
    assert got is not None, 'no /robot_joint_states'
    assert list(got.name) == list(urdf_joint_names(model))
    assert (got.header.stamp.sec, got.header.stamp.nanosec) == (123, 250_000_000)
    kin = Kinematics(model)
    np.testing.assert_allclose(got.position, kin.joint_angles(q), atol=1e-12)
    h = 1e-6                                     # theta_dot = d theta/dt along qd
    fd = (kin.joint_angles(q + h * qd) - kin.joint_angles(q - h * qd)) / (2 * h)
    np.testing.assert_allclose(got.velocity, fd, atol=1e-6)
    assert {f'theta{c[1]}' for c in LINKAGE_NAMES} <= set(got.name)
