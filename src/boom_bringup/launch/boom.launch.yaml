# The node graph of the boom stack in the ROS 2 launch frontend format (YAML).
#   ros2 launch boom_bringup boom.launch.yaml scenario:=paper     (a full ROS 2 Jazzy install)
#   boom launch --scenario paper                                  (this repository: boom_tools.launcher)
# Both read this file: nodes, their params files and arguments are described here once.
# boom launch accepts exactly the tags, attributes and substitutions used by the launch frontend
# that it implements (boom_tools.launch_file; docs/tools.md) and refuses anything else.
# exec_name labels a node's output and names it for `boom launch --only/--exclude`.
# on_exit: shutdown = required: when the node exits, the whole graph stops.
# respawn: restarted with the same command after respawn_delay s (never combined with on_exit).
# What the frontend has no attribute for (the recorder's early subscriptions) is in
# config/boom_recorder.yaml (share/boom_tools/config).
launch:
- arg:
    name: scenario
    default: paper
    description: scenario name (config/scenarios/<scenario>.yaml, share/boom_core)
- arg:
    name: scenario_file
    default: $(find-pkg-share boom_core)/config/scenarios/$(var scenario).yaml
    description: scenario YAML (overrides scenario)
- arg:
    name: view
    default: 'false'
    description: also start the Foxglove WebSocket relay (boom view)
- arg:
    name: view_port
    default: '8765'
    description: TCP port of the Foxglove WebSocket relay (0 picks a free one)
- node:
    pkg: hydraulic_drive_sim
    exec: drive_node
    name: hydraulic_drive_sim
    exec_name: drive
    on_exit: shutdown
    param:
    - from: $(find-pkg-share hydraulic_drive_sim)/config/hydraulic_drive_sim.yaml
    - name: scenario_file
      value: $(var scenario_file)
- node:
    pkg: proximity_sensor_sim
    exec: proximity_node
    name: proximity_sensor_sim
    exec_name: proximity
    respawn: 'true'
    respawn_delay: 1.0
    param:
    - from: $(find-pkg-share proximity_sensor_sim)/config/proximity_sensor_sim.yaml
    - name: scenario_file
      value: $(var scenario_file)
- node:
    pkg: boom_controller_node
    exec: controller_node
    name: boom_controller
    exec_name: controller
    on_exit: shutdown
    param:
    - from: $(find-pkg-share boom_controller_node)/config/boom_controller.yaml
- node:
    pkg: boom_planner_node
    exec: planner_node
    name: boom_planner
    exec_name: planner
    on_exit: shutdown
    param:
    - from: $(find-pkg-share boom_planner_node)/config/boom_planner.yaml
    - name: scenario
      value: $(var scenario_file)
- node:
    pkg: boom_teleop
    exec: obstacle_publisher
    name: obstacle_publisher
    exec_name: obstacles
    on_exit: shutdown
    param:
    - from: $(find-pkg-share boom_teleop)/config/boom_teleop.yaml
    - name: scenario_file
      value: $(var scenario_file)
- node:
    pkg: boom_teleop
    exec: joy_teleop
    name: joy_teleop
    exec_name: joy
    param:
    - from: $(find-pkg-share boom_teleop)/config/boom_teleop.yaml
    - name: timeline_file
      value: $(var scenario_file)
- node:
    pkg: boom_bringup
    exec: robot_description
    name: robot_description
    exec_name: description
    respawn: 'true'
    respawn_delay: 1.0
    param:
    - from: $(find-pkg-share boom_bringup)/config/robot_description.yaml
- node:
    if: $(var view)
    pkg: boom_tools
    exec: boom_view
    name: boom_view
    exec_name: view
    args: --port $(var view_port)
    respawn: 'true'
    respawn_delay: 1.0
