# What `boom launch` starts (boom_tools.launcher). One OS process per node.
#   name:           label (output prefix, --only/--exclude)
#   package/executable: resolved like `ros2 run` (ament index, else the working tree)
#   params:         params file(s) in config/ (a missing file is reported and skipped)
#   required:       when this node exits, the whole graph is shut down
#   scenario_param: parameter that receives the --scenario file path
#   ros_args:       extra --ros-args arguments
#   publishes:      topics the node publishes, NAME:TYPE[:QOS] (QOS: depth, default 10, or latched;
#                   as in docs/interfaces.md). The recorder subscribes to them before the nodes start,
#                   so the recording holds their first messages; other topics are recorded once
#                   discovered. /obstacles is left to discovery on purpose: it is latched (the
#                   recorder still gets its current set) and obstacle_publisher starts its timeline
#                   when /obstacles has wait_for_subscribers listeners (boom_teleop.yaml), which an
#                   early recorder subscription would count.
default_scenario: ''
nodes:
  - {name: drive, package: hydraulic_drive_sim, executable: drive_node,
     params: hydraulic_drive_sim.yaml, required: true, scenario_param: scenario_file,
     publishes: [/joint_states:sensor_msgs/msg/JointState,
                 /hydraulic_drive_sim/status:std_msgs/msg/String:latched,
                 /diagnostics:diagnostic_msgs/msg/DiagnosticArray]}
  - {name: proximity, package: proximity_sensor_sim, executable: proximity_node,
     params: proximity_sensor_sim.yaml, required: true,
     publishes: [/proximity:sensor_msgs/msg/PointCloud2,
                 /visualization:visualization_msgs/msg/MarkerArray,
                 /diagnostics:diagnostic_msgs/msg/DiagnosticArray]}
  - {name: controller, package: boom_controller_node, executable: controller_node,
     params: boom_controller.yaml, required: true,
     publishes: [/drive/command:trajectory_msgs/msg/JointTrajectory,
                 /boom_controller/status:std_msgs/msg/String:latched,
                 /boom_controller/setpoint:geometry_msgs/msg/PoseStamped,
                 /visualization:visualization_msgs/msg/MarkerArray,
                 /diagnostics:diagnostic_msgs/msg/DiagnosticArray]}
  - {name: planner, package: boom_planner_node, executable: planner_node,
     params: boom_planner.yaml, required: true, scenario_param: scenario,
     publishes: [/tcp/trajectory:trajectory_msgs/msg/MultiDOFJointTrajectory:latched,
                 /planner/band:nav_msgs/msg/Path:latched,
                 /planner/status:std_msgs/msg/String:latched,
                 /visualization:visualization_msgs/msg/MarkerArray,
                 /diagnostics:diagnostic_msgs/msg/DiagnosticArray]}
  - {name: obstacles, package: boom_teleop, executable: obstacle_publisher,
     params: boom_teleop.yaml, required: true, scenario_param: scenario_file}
  - {name: joy, package: boom_teleop, executable: joy_teleop,
     params: boom_teleop.yaml, required: false, scenario_param: timeline_file,
     publishes: [/joy:sensor_msgs/msg/Joy]}
record:
  topics: all
