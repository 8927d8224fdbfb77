# Parameters of the boom_planner node (ROS params-file format); see docs/planner.md.
# Every parameter, its default, unit, bounds and cross checks: the node's schema,
# src/boom_core/boom_core/config/schemas/boom_planner.yaml (`ros2 param describe /boom_planner <name>`
# prints the same). List here only values that differ from the schema default, each with a comment
# saying why.
boom_planner:
  ros__parameters: {}
