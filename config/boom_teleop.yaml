# Parameters of the boom_teleop nodes (ROS params-file format).
# Every parameter, its default and bounds: src/boom_core/boom_core/config/schemas/joy_teleop.yaml and
# obstacle_publisher.yaml. List here only values that differ from the schema default, each with a
# comment saying why.
joy_teleop:
  ros__parameters: {}
obstacle_publisher:
  ros__parameters:
    wait_for_subscribers: 2  # why: in the launched graph, start the timeline once the planner and the proximity sensors listen
