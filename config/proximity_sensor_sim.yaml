# Parameters of the proximity_sensor_sim node (ROS params-file format).
# Topics and the /proximity wire format: docs/interfaces.md.
proximity_sensor_sim:
  ros__parameters:
    robot_file: ''               # '' -> config/boom.yaml (sensor points: `sensors:` there)
    rate: 100.0                  # [Hz] /proximity publish rate
    sensing_range: 2.0           # [m] farther obstacles -> flag 1 (distance = range)
    joint_state_timeout: 0.1     # [s] receive age after which every sensor is flagged stale (0 disables)
    visualization_rate: 10.0     # [Hz] /visualization arrows (0 disables)
    diagnostics_rate: 1.0        # [Hz] /diagnostics
    rt_priority: 40              # SCHED_FIFO priority of the update loop thread (0: normal scheduling)
    # imperfections, all off by default
    noise_std: 0.0               # [m] gaussian noise on measured distances
    dropout_probability: 0.0     # per sensor and update: reported as no obstacle in range
    frozen_sensors: ''           # stuck sensors, names or indices, e.g. 'arm1_a, 15'
    seed: 0                      # noise / dropout generator seed
