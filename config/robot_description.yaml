# Parameters of the robot_description node (boom_bringup; ROS params-file format).
# Every parameter, its default, unit and bounds: src/boom_core/boom_core/config/schemas/robot_description.yaml.
# List here only values that differ from the schema default, each with a comment saying why.
robot_description:
  ros__parameters: {}
