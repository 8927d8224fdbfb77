# Parameters of the boom_controller node (ROS params-file format). See docs/controller.md.
# Controller gains and limits are validated as a whole by boom_core.control.controller.ControllerParams;
# a bad value makes the node exit 1 with the reason (at start) or is refused (set_parameters).
boom_controller:
  ros__parameters:
    robot_file: ''                # '' -> config/boom.yaml
    rate: 500.0                   # [Hz] control loop (timer)
    joint_state_timeout: 0.1      # [s] older /joint_states -> STALE_INPUT (brake)
    proximity_timeout: 0.1        # [s] older /proximity -> STALE_INPUT (brake)
    joy_timeout: 0.5              # [s] older /joy ends manual mode
    deadman_button: 4             # Joy button for manual mode (-1: none)
    joy_axes: [1, 0, 4, -1, -1, 3]  # Joy axis per twist component [vx vy vz wx wy wz], -1 unused
    joy_linear_scale: 0.2         # [m/s] at full deflection
    joy_angular_scale: 0.2        # [rad/s] at full deflection
    viz_rate: 10.0                # [Hz] /visualization and status republish
    diagnostics_period: 1.0       # [s]
    rt_priority: 50               # SCHED_FIFO priority of the control loop thread (0: normal scheduling; refused by the OS: one warning)
    # --- boom_core.control.controller.ControllerParams (PARAM_SPECS) ---
    kp: [4.0, 4.0, 4.0, 4.0, 4.0, 4.0]     # [1/s^2] TCP PD stiffness [x y z rx ry rz]
    kd: [4.0, 4.0, 4.0, 4.0, 4.0, 4.0]     # [1/s]   TCP PD damping (critically damped with kp)
    kv: [3.0, 3.0, 3.0, 3.0, 3.0, 3.0]     # [1/s]   manual-mode velocity gain
    weight_scale: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]  # w_i in P_ii = w_i/qdd_max_i^2
    limit_margin: 0.05            # [-] joint-limit potential margin (fraction of range)
    limit_gain: 0.3               # [-] push at the limit (fraction of qdd_max)
    nullspace_damping: [2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]  # [1/s] D
    repulsion_gain: 0.05          # Khatib gain k of eq. 4
    influence_distance: 2.0       # [m] d0 of eq. 4 (enlarge for moving obstacles, paper sec. 4)
    repulsion_min_distance: 0.1   # [m] clearance floor of kappa
    slow_distance: 0.4            # [m] approaching sensors below this scale the task down
    stop_distance: 0.15           # [m] task scale 0 at this clearance (approaching)
    approach_speed_min: 0.005     # [m/s] clearance rate counting as "approaching"
    collision_distance: 0.0       # [m] clearance <= this -> HALT_FOR_COLLISION
    use_link_radius: true         # clearance = sensor distance - link radius
    require_sensors: true         # no /proximity -> STALE_INPUT
    scale_rate: 1.0               # [1/s] largest rate of the task (time) scale (fed forward)
    singular_threshold: 0.2       # sigma_min(J P^-1/2) below which the task is damped and scaled
    damping_max: 0.1              # largest task damping mu at rank loss
    singular_scale_min: 0.2       # task scale at rank loss (> 0: never a hard lock)
    brake_fraction: 0.9           # [-] of qdd_max assumed for braking before a position limit
    drift_time: 1.0               # [s] reference -> measurement drift correction
    max_lead: 0.05                # [m | rad] largest |reference - measurement|
    max_iterations: 12            # SNS iterations
