# Parameters of the hydraulic_drive_sim node (ROS params-file format).
# Drive dynamics are in config/drives.yaml; see docs/drives.md.
hydraulic_drive_sim:
  ros__parameters:
    robot_file: ''              # '' -> config/boom.yaml
    drives_file: ''             # '' -> config/drives.yaml
    plant: kinematic            # plant model (boom_core.plant.registry.PLANT_KINDS)
    rate: 250.0                 # [Hz] /joint_states publish rate (integration: 1 kHz)
    command_timeout: 0.1        # [s] hold after this command age (0 disables)
    # initial_positions: [12 values, eq. 1 order]  # default: home of config/boom.yaml
    scenario_file: ''           # scenario YAML whose start.q overrides initial_positions
    diagnostics_period: 1.0     # [s]
    max_catch_up: 0.1           # [s] largest time integrated in one tick
