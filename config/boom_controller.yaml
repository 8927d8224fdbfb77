# Parameters of the boom_controller node (ROS params-file format). See docs/controller.md.
# Every parameter, its default, unit, bounds and cross checks: the node's schema,
# src/boom_core/boom_core/config/schemas/boom_controller.yaml. List here only values that differ
# from the schema default, each with a comment saying why; a bad value makes the node exit 1 with
# the reason (at start) or is refused (set_parameters).
boom_controller:
  ros__parameters:
    rt_priority: 50  # why: in the launched graph the control loop runs at real-time priority (above the proximity loop), so other load on the machine does not delay its ticks
