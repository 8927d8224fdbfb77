# The recorder that `boom launch` starts before the nodes (boom_tools.launcher, boom_tools.recorder):
# what the launch frontend has no attribute for. ROS params-file format.
#   publishes.<node name>: the topics node <node name> (the launch file's `name`) publishes, as
#       NAME:TYPE[:QOS] (QOS: a depth, default 10, or latched; the words of docs/interfaces.md).
#       The recorder subscribes to the topics of the nodes it launches before they start, so the
#       recording holds their first messages; every other topic is recorded once discovered.
#       /obstacles is left to discovery on purpose: it is latched (the recorder still gets its current
#       set) and obstacle_publisher starts its timeline when /obstacles has wait_for_subscribers
#       listeners (boom_teleop.yaml), which an early recorder subscription would count.
#   exclude: topics never recorded. /robot_joint_states is derived from /joint_states for viewers; a
#       recorder subscription would make robot_description compute it during every run.
boom_recorder:
  ros__parameters:
    exclude: [/rosout, /parameter_events, /robot_joint_states]
    publishes:
      hydraulic_drive_sim:
        - /joint_states:sensor_msgs/msg/JointState
        - /hydraulic_drive_sim/status:std_msgs/msg/String:latched
        - /drive/pressures:std_msgs/msg/Float64MultiArray
        - /diagnostics:diagnostic_msgs/msg/DiagnosticArray
      proximity_sensor_sim:
        - /proximity:sensor_msgs/msg/PointCloud2
        - /visualization:visualization_msgs/msg/MarkerArray
        - /diagnostics:diagnostic_msgs/msg/DiagnosticArray
      boom_controller:
        - /drive/command:trajectory_msgs/msg/JointTrajectory
        - /boom_controller/status:std_msgs/msg/String:latched
        - /boom_controller/setpoint:geometry_msgs/msg/PoseStamped
        - /visualization:visualization_msgs/msg/MarkerArray
        - /diagnostics:diagnostic_msgs/msg/DiagnosticArray
      boom_planner:
        - /tcp/trajectory:trajectory_msgs/msg/MultiDOFJointTrajectory:latched
        - /planner/band:nav_msgs/msg/Path:latched
        - /planner/status:std_msgs/msg/String:latched
        - /visualization:visualization_msgs/msg/MarkerArray
        - /diagnostics:diagnostic_msgs/msg/DiagnosticArray
      joy_teleop:
        - /joy:sensor_msgs/msg/Joy
      robot_description:
        - /robot_description:std_msgs/msg/String:latched
