# Parameters of the hydraulic_drive_sim node (ROS params-file format).
# Drive dynamics are in config/drives.yaml; see docs/drives.md.
hydraulic_drive_sim:
  ros__parameters:
    robot_file: ''              # '' -> config/boom.yaml
    drives_file: ''             # '' -> config/drives.yaml
    plant: kinematic            # plant model (boom_core.plant.registry.PLANT_KINDS): kinematic | dynamic
    payload_mass: -1.0          # [kg] payload carried (truth; negative: config/boom.yaml payload)
    payload_com: [0.35, 0.0, 0.0]  # [m] its centre of mass in the TCP link frame
    rate: 250.0                 # [Hz] /joint_states publish rate (integration: 1 kHz)
    command_timeout: 0.1        # [s] hold after this command age (0 disables)
    # initial_positions: [12 values, eq. 1 order]  # default: home of config/boom.yaml
    scenario_file: ''           # scenario YAML whose start.q overrides initial_positions
    diagnostics_period: 1.0     # [s]
    max_catch_up: 0.1           # [s] largest time integrated in one tick
    extrapolation_horizon: 0.05 # [s] the last command is extrapolated this long, then brake and hold (LATE)
    rt_priority: 50             # SCHED_FIFO priority of the drive loop thread (0: normal scheduling)
