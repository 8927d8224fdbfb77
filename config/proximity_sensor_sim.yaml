# Parameters of the proximity_sensor_sim node (ROS params-file format).
# Topics and the /proximity wire format: docs/interfaces.md. Every parameter, its default, unit and
# bounds: src/boom_core/boom_core/config/schemas/proximity_sensor_sim.yaml. List here only values
# that differ from the schema default, each with a comment saying why.
proximity_sensor_sim:
  ros__parameters:
    rt_priority: 40  # why: in the launched graph the update loop runs at real-time priority, below the controller and the drive (50)
