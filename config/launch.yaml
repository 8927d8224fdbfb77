# What `boom launch` starts (boom_tools.launcher). One OS process per node.
#   name:           label (output prefix, --only/--exclude)
#   package/executable: resolved like `ros2 run` (ament index, else the working tree)
#   params:         params file(s) in config/ (a missing file is reported and skipped)
#   required:       when this node exits, the whole graph is shut down
#   scenario_param: parameter that receives the --scenario file path
#   ros_args:       extra --ros-args arguments
default_scenario: ''
nodes:
  - {name: drive, package: hydraulic_drive_sim, executable: drive_node,
     params: hydraulic_drive_sim.yaml, required: true, scenario_param: scenario_file}
  - {name: proximity, package: proximity_sensor_sim, executable: proximity_node,
     params: proximity_sensor_sim.yaml, required: true}
  - {name: controller, package: boom_controller_node, executable: controller_node,
     params: boom_controller.yaml, required: true}
  - {name: planner, package: boom_planner_node, executable: planner_node,
     params: boom_planner.yaml, required: true, scenario_param: scenario}
  - {name: obstacles, package: boom_teleop, executable: obstacle_publisher,
     params: boom_teleop.yaml, required: true, scenario_param: scenario_file}
  - {name: joy, package: boom_teleop, executable: joy_teleop,
     params: boom_teleop.yaml, required: false, scenario_param: timeline_file}
record:
  topics: all
