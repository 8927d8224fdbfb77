# Parameter schema of the proximity_sensor_sim node (format: boom_core.config.schema).
proximity_sensor_sim:
  robot_file:
    type: string
    default_value: ''
    description: 'robot description YAML (empty: config/boom.yaml; sensor points: its sensors:)'
    read_only: true
  rate:
    type: double
    default_value: 100.0
    unit: Hz
    description: publish rate of /proximity
    read_only: true
    validation: {bounds<>: [1.0, 1000.0]}
  sensing_range:
    type: double
    default_value: 2.0
    unit: m
    description: obstacles farther than this are reported as "no obstacle in range" (distance = range)
    validation: {bounds<>: [0.01, 50.0]}
  allowed_contacts:
    type: string
    default_value: ''
    description: 'allowed contacts beyond the default (the turret on the ground group) and the scenario_file''s: "link:group, ..." pairs whose obstacles the sensors and capsules of that link ignore'
    read_only: true
  scenario_file:
    type: string
    default_value: ''
    description: 'scenario YAML (boom_core.world.scenario) whose allowed_contacts the sensors use too (empty: none)'
    read_only: true
  joint_state_timeout:
    type: double
    default_value: 0.1
    unit: s
    description: 'publish every sensor stale when the last /joint_states was received longer ago than this (0 disables)'
    validation: {bounds<>: [0.0, 10.0]}
  visualization_rate:
    type: double
    default_value: 10.0
    unit: Hz
    description: 'publish rate of the /visualization markers (0 disables)'
    read_only: true
    validation: {bounds<>: [0.0, 100.0]}
  diagnostics_rate:
    type: double
    default_value: 1.0
    unit: Hz
    description: publish rate of /diagnostics
    read_only: true
    validation: {bounds<>: [0.01, 100.0]}
  noise_std:
    type: double
    default_value: 0.0
    unit: m
    description: standard deviation of gaussian noise on measured distances
    validation: {bounds<>: [0.0, 1.0]}
  dropout_probability:
    type: double
    default_value: 0.0
    description: probability per sensor and update of a dropout (reported as no obstacle in range)
    validation: {bounds<>: [0.0, 1.0]}
  frozen_sensors:
    type: string
    default_value: ''
    description: 'stuck sensors (names or indices, comma separated, e.g. "arm1_a, 15"): they repeat their first reading forever'
  seed:
    type: int
    default_value: 0
    description: seed of the noise / dropout generator
    read_only: true
    validation: {bounds<>: [0, 2147483647]}
  rt_priority:
    type: int
    default_value: 0
    description: 'SCHED_FIFO priority of the update loop thread (1-99; 0: normal scheduling; refused by the OS without CAP_SYS_NICE / an rtprio limit: one warning, normal scheduling)'
    read_only: true
    validation: {bounds<>: [0, 99]}
