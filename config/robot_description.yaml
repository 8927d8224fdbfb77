# Parameters of the robot_description node (boom_bringup; ROS params-file format).
robot_description:
  ros__parameters:
    robot_file: ''              # '' -> config/boom.yaml
    rate: 30.0                  # Hz, /robot_joint_states (only while it has a subscriber)
    idle_check_period: 1.0      # s
