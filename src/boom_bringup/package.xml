<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>boom_bringup</name>
  <version>0.1.0</version>
  <description>Bringup of the boom stack: the ROS 2 launch file of the node graph (launch/boom.launch.yaml) and the robot description node (URDF on /robot_description, URDF joint states on /robot_joint_states).</description>
  <maintainer email="boom-stack@example.org">boom stack maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>boom_core</exec_depend>
  <exec_depend>boom_ros</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>launch_yaml</exec_depend>
  <exec_depend>hydraulic_drive_sim</exec_depend>
  <exec_depend>proximity_sensor_sim</exec_depend>
  <exec_depend>boom_controller_node</exec_depend>
  <exec_depend>boom_planner_node</exec_depend>
  <exec_depend>boom_teleop</exec_depend>
  <exec_depend>boom_tools</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
