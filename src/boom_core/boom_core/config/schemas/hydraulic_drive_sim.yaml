# Parameter schema of the hydraulic_drive_sim node (format: boom_core.config.schema).
# The drive dynamics themselves are in config/drives.yaml (docs/drives.md).
hydraulic_drive_sim:
  robot_file:
    type: string
    default_value: ''
    description: 'robot description YAML (empty: config/boom.yaml)'
    read_only: true
  drives_file:
    type: string
    default_value: ''
    description: 'drive parameters YAML (empty: config/drives.yaml)'
    read_only: true
  plant:
    type: string
    default_value: dynamic
    description: 'plant model, one of boom_core.plant.registry.PLANT_KINDS (dynamic: rigid-body boom on hydraulic actuators; kinematic: velocity-source drives)'
    read_only: true
  payload_mass:
    type: double
    default_value: -1.0
    unit: kg
    description: 'payload at the tool (the truth); negative: the payload of the robot description'
    validation: {bounds<>: [-1.0, 5000.0]}
  payload_com:
    type: double_array
    default_value: [0.35, 0.0, 0.0]
    unit: m
    description: 'payload at the tool (the truth): centre of mass in the TCP link frame (used when payload_mass >= 0)'
    validation: {fixed_size<>: [3]}
  rate:
    type: double
    default_value: 250.0
    unit: Hz
    description: publish rate of /joint_states (integration runs at 1/integration_step of drives.yaml)
    read_only: true
    validation: {bounds<>: [1.0, 1000.0]}
  command_timeout:
    type: double
    default_value: 0.1
    unit: s
    description: 'hold when the last valid command is older than this (0 disables)'
    validation: {bounds<>: [0.0, 10.0]}
  initial_positions:
    type: double_array
    default_value: []
    unit: m | rad
    description: 'initial q, 12 values in eq. 1 order (empty: home of the robot description; ignored when scenario_file is set)'
    read_only: true
    validation: {size_one_of<>: [[0, 12]]}
  scenario_file:
    type: string
    default_value: ''
    description: scenario YAML (boom_core.world.scenario) whose start.q (12 values, eq. 1 order) sets the initial configuration
    read_only: true
  state_file:
    type: string
    default_value: ''
    description: 'keep the simulated state in this file (boom_core.plant.persist; empty: off); a drive restarted within state_max_age resumes from it, where the boom was, instead of the scenario start'
    read_only: true
  state_max_age:
    type: double
    default_value: 10.0
    unit: s
    description: 'a state file older than this is not the boom''s state (an earlier run): ignored'
    read_only: true
    validation: {bounds<>: [0.0, 3600.0]}
  diagnostics_period:
    type: double
    default_value: 1.0
    unit: s
    description: period of /diagnostics and of the status republish
    read_only: true
    validation: {bounds<>: [0.05, 60.0]}
  max_catch_up:
    type: double
    default_value: 0.1
    unit: s
    description: largest time integrated in one tick; a later tick skips ahead
    validation: {bounds<>: [0.005, 10.0]}
  extrapolation_horizon:
    type: double
    default_value: 0.05
    unit: s
    description: 'the last command (q, qd, qdd at its stamp) is extrapolated for at most this long; past it the valves close (LATE: brake and hold)'
    validation: {bounds<>: [0.0, 1.0]}
  rt_priority:
    type: int
    default_value: 0
    description: 'SCHED_FIFO priority of the drive loop thread (1-99; 0: normal scheduling; refused by the OS without CAP_SYS_NICE / an rtprio limit: one warning, normal scheduling)'
    read_only: true
    validation: {bounds<>: [0, 99]}
