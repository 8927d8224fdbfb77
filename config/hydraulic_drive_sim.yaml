# Parameters of the hydraulic_drive_sim node (ROS params-file format).
# Drive dynamics are in config/drives.yaml; see docs/drives.md. Every parameter, its default, unit
# and bounds: src/boom_core/boom_core/config/schemas/hydraulic_drive_sim.yaml. List here only values
# that differ from the schema default, each with a comment saying why.
hydraulic_drive_sim:
  ros__parameters:
    rt_priority: 50  # why: in the launched graph the drive loop runs at real-time priority, as the controller's, so other load does not delay the 250 Hz joint states
