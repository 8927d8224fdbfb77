<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>boom_core</name>
  <version>0.1.0</version>
  <description>Pure-Python core of the boom motion-control stack: model, kinematics, redundancy resolution, obstacles, elastic band, splines, time law, orientation, hydraulics, lockstep simulation. No ROS imports.</description>
  <maintainer email="boom-stack@example.org">boom stack maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
