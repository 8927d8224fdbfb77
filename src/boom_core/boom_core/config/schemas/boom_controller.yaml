# Parameter schema of the boom_controller node: the one place of every default, type, unit,
# description, bound and cross check (format: boom_core.config.schema).
# The controller's own parameters (kp ... max_iterations) are read by
# boom_core.control.params.ControllerParams; the others by the node.
boom_controller:
  robot_file:
    type: string
    default_value: ''
    description: 'robot description YAML (empty: config/boom.yaml)'
    read_only: true
  rate:
    type: double
    default_value: 500.0
    unit: Hz
    description: control loop rate (timer)
    read_only: true
    validation: {bounds<>: [10.0, 2000.0]}
  joint_state_timeout:
    type: double
    default_value: 0.1
    unit: s
    description: /joint_states older than this are missing (STALE_INPUT, brake)
    validation: {bounds<>: [0.001, 10.0]}
  proximity_timeout:
    type: double
    default_value: 0.1
    unit: s
    description: /proximity older than this is missing (STALE_INPUT, brake)
    validation: {bounds<>: [0.001, 10.0]}
  max_start_offset:
    type: double
    default_value: 0.1
    unit: m
    description: 'a trajectory received while none is active is refused (HOLD) when its first position is farther than this from the measured TCP, or before any joint state: a plan for another state (e.g. latched from before this controller restarted)'
    validation: {bounds<>: [0.001, 1000.0]}
  switch_blend_time:
    type: double
    default_value: 0.2
    unit: s
    description: 'shortest blend of the setpoint offset at a trajectory switch (a plan that arrived after its own start time, or that continues a plan this controller did not follow): the setpoint goes from the old plan to the new one continuously instead of jumping; longer when the offset needs it to keep the blend within the robot''s TCP acceleration limits'
    validation: {bounds<>: [0.001, 10.0]}
  joy_timeout:
    type: double
    default_value: 0.5
    unit: s
    description: /joy older than this ends manual mode
    validation: {bounds<>: [0.01, 10.0]}
  deadman_button:
    type: int
    default_value: 4
    description: 'Joy button that must be held for manual mode (-1: none)'
    validation: {bounds<>: [-1, 63]}
  joy_axes:
    type: int_array
    default_value: [1, 0, 4, -1, -1, 3]
    description: 'Joy axis per twist component [vx vy vz wx wy wz] (-1: unused)'
    validation: {fixed_size<>: [6], gt_eq<>: [-1]}
  joy_linear_scale:
    type: double
    default_value: 0.2
    unit: m/s
    description: TCP speed at full joystick deflection
    validation: {bounds<>: [0.0, 5.0]}
  joy_angular_scale:
    type: double
    default_value: 0.2
    unit: rad/s
    description: TCP angular speed at full joystick deflection
    validation: {bounds<>: [0.0, 5.0]}
  viz_rate:
    type: double
    default_value: 10.0
    unit: Hz
    description: rate of /visualization and of the status republish
    read_only: true
    validation: {bounds<>: [0.1, 100.0]}
  setpoint_rate:
    type: double
    default_value: 50.0
    unit: Hz
    description: rate of /boom_controller/setpoint (rounded to a divisor of rate)
    read_only: true
    validation: {bounds<>: [1.0, 1000.0]}
  diagnostics_period:
    type: double
    default_value: 1.0
    unit: s
    description: period of /diagnostics
    read_only: true
    validation: {bounds<>: [0.05, 60.0]}
  rt_priority:
    type: int
    default_value: 0
    description: 'SCHED_FIFO priority of the control loop thread (1-99; 0: normal scheduling; refused by the OS without CAP_SYS_NICE / an rtprio limit: one warning, normal scheduling)'
    read_only: true
    validation: {bounds<>: [0, 99]}
  inverse_dynamics:
    type: bool
    default_value: true
    description: "send the feedforward actuator forces of the inverse dynamics (effort of /drive/command); off, keep kp <= 4 (the loop was measured unstable above: the node warns)"
  payload_mass:
    type: double
    default_value: -1.0
    unit: kg
    description: 'payload estimate at the tool; negative: the payload of the robot description'
    validation: {bounds<>: [-1.0, 5000.0]}
  payload_com:
    type: double_array
    default_value: [0.35, 0.0, 0.0]
    unit: m
    description: 'payload estimate at the tool: centre of mass in the TCP link frame (used when payload_mass >= 0)'
    validation: {fixed_size<>: [3]}
  # --- the control law (boom_core.control, docs/controller.md) ---
  kp:
    type: double_array
    default_value: [16.0, 16.0, 16.0, 16.0, 16.0, 16.0]
    unit: 1/s^2
    description: TCP PD stiffness per axis [x y z rx ry rz]
    validation: {fixed_size<>: [6], element_bounds<>: [0.0, 1.0e+4]}
  kd:
    type: double_array
    default_value: [8.0, 8.0, 8.0, 8.0, 8.0, 8.0]
    unit: 1/s
    description: TCP PD damping per axis [x y z rx ry rz] (critically damped, kd = 2 sqrt(kp), with kp = 16)
    validation: {fixed_size<>: [6], element_bounds<>: [0.0, 1.0e+3]}
  rest_gain_fraction:
    type: double
    default_value: 0.25
    unit: '-'
    description: 'PD gains for a setpoint at rest: kp x this, kd x its square root (same damping ratio); 1: the full gains always (kp 16 hunted at rest, 0.3 mm/s in lockstep; kp 4 settles)'
    validation: {bounds<>: [0.01, 1.0]}
  rest_gain_speed:
    type: double
    default_value: 0.05
    unit: m/s or rad/s
    description: 'setpoint speed (the larger of linear and angular, time-scaled) from which the full kp/kd act; blended linearly below (0: always the full gains)'
    validation: {bounds<>: [0.0, 10.0]}
  kv:
    type: double_array
    default_value: [3.0, 3.0, 3.0, 3.0, 3.0, 3.0]
    unit: 1/s
    description: 'manual mode: TCP velocity gain per axis'
    validation: {fixed_size<>: [6], element_bounds<>: [0.0, 1.0e+3]}
  weight_scale:
    type: double_array
    default_value: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    unit: '-'
    description: factor w_i of P_ii = w_i / qdd_max_i^2 per coordinate (eq. 1 order)
    validation: {fixed_size<>: [12], element_bounds<>: [1.0e-6, 1.0e+6]}
  limit_margin:
    type: double
    default_value: 0.05
    unit: '-'
    description: joint-limit potential margin, fraction of the range
    validation: {bounds<>: [1.0e-3, 0.5]}
  limit_gain:
    type: double
    default_value: 0.3
    unit: '-'
    description: joint-limit push at the limit, fraction of qdd_max
    validation: {bounds<>: [0.0, 10.0]}
  nullspace_damping:
    type: double_array
    default_value: [2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]
    unit: 1/s
    description: self-motion damping D per coordinate (p = -P D qd)
    validation: {fixed_size<>: [12], element_bounds<>: [0.0, 1.0e+3]}
  repulsion_gain:
    type: double
    default_value: 0.05
    unit: m^3 (P-weighted)
    description: Khatib gain k_i of eq. 4 (all sensors)
    validation: {bounds<>: [0.0, 1.0e+6]}
  influence_distance:
    type: double
    default_value: 2.0
    unit: m
    description: 'd0 of eq. 4: repulsion acts on clearances below it (enlarge for moving obstacles, paper sec. 4)'
    validation: {bounds<>: [0.01, 100.0]}
  repulsion_min_distance:
    type: double
    default_value: 0.1
    unit: m
    description: clearance floor of kappa (keeps it finite)
    validation: {bounds<>: [1.0e-4, 10.0]}
  slow_distance:
    type: double
    default_value: 0.4
    unit: m
    description: 'approaching sensors below this clearance scale the task down (0: never)'
    validation: {bounds<>: [0.0, 100.0]}
  stop_distance:
    type: double
    default_value: 0.15
    unit: m
    description: task scale reaches 0 at this clearance (approaching)
    validation: {bounds<>: [0.0, 100.0]}
  approach_speed_min:
    type: double
    default_value: 0.005
    unit: m/s
    description: a sensor counts as approaching when its clearance decreases faster than this
    validation: {bounds<>: [0.0, 10.0]}
  protective_stop_distance:
    type: double
    default_value: 0.15
    unit: m
    description: 'protective stop zone: a sensor or link capsule closer than this (plus the time-to-collision distance) whose clearance the current or the intended motion decreases stops the task at once (PROTECTIVE_STOP); motion away stays allowed (0: no stop zone)'
    validation: {bounds<>: [0.0, 100.0]}
  protective_stop_time:
    type: double
    default_value: 0.3
    unit: s
    description: 'time-to-collision horizon of the protective stop: the stop zone grows by this time times the approach speed'
    validation: {bounds<>: [0.0, 10.0]}
  path_tolerance_position:
    type: double
    default_value: 0.1
    unit: m
    description: 'TCP position error beyond which the trajectory counts as not followed (0: not checked)'
    validation: {bounds<>: [0.0, 100.0]}
  path_tolerance_orientation:
    type: double
    default_value: 0.2
    unit: rad
    description: 'TCP orientation error beyond which the trajectory counts as not followed (0: not checked)'
    validation: {bounds<>: [0.0, 3.2]}
  path_tolerance_joint:
    type: double
    default_value: 0.045
    unit: m or rad
    description: 'largest |reference - measurement| of any coordinate beyond which the trajectory counts as not followed (0: not checked; the reference keeps within max_lead of the measurement)'
    validation: {bounds<>: [0.0, 10.0]}
  path_tolerance_time:
    type: double
    default_value: 1.0
    unit: s
    description: 'a path tolerance exceeded for longer than this without the error halving stops the boom (PATH_TOLERANCE_VIOLATED, latched until a setpoint within the tolerances; 0: never)'
    validation: {bounds<>: [0.0, 60.0]}
  collision_distance:
    type: double
    default_value: 0.0
    unit: m
    description: clearance at or below which the step halts (HALT_FOR_COLLISION)
    validation: {bounds<>: [-10.0, 10.0]}
  use_link_radius:
    type: bool
    default_value: true
    description: clearance = sensor distance - radius of its link
  require_sensors:
    type: bool
    default_value: true
    description: 'no sensor data is STALE_INPUT (false: no obstacles known)'
  scale_rate:
    type: double
    default_value: 1.0
    unit: 1/s
    description: largest rate of change of the task (time) scale s; its rate is fed forward (s^2 a + s_dot v)
    validation: {bounds<>: [1.0e-3, 1.0e+3]}
  singular_threshold:
    type: double
    default_value: 0.2
    unit: m/s^2 (weighted)
    description: sigma_min(J P^-1/2) below which the task is damped and scaled
    validation: {bounds<>: [0.0, 100.0]}
  damping_max:
    type: double
    default_value: 0.1
    unit: m/s^2 (weighted)
    description: largest damping mu of the task at rank loss
    validation: {bounds<>: [0.0, 100.0]}
  singular_scale_min:
    type: double
    default_value: 0.2
    unit: '-'
    description: 'task scale at rank loss (> 0: never a hard lock)'
    validation: {bounds<>: [0.0, 1.0]}
  brake_fraction:
    type: double
    default_value: 0.9
    unit: '-'
    description: fraction of qdd_max assumed for braking before a position limit
    validation: {bounds<>: [0.05, 1.0]}
  drift_time:
    type: double
    default_value: 1.0
    unit: s
    description: time constant pulling the reference (last command) to the measurement
    validation: {bounds<>: [1.0e-4, 100.0]}
  max_lead:
    type: double
    default_value: 0.05
    unit: m or rad
    description: largest |reference - measurement| per coordinate
    validation: {bounds<>: [1.0e-4, 10.0]}
  max_iterations:
    type: int
    default_value: 12
    unit: '-'
    description: saturation-in-the-nullspace (SNS) iterations
    validation: {bounds<>: [1, 12]}
cross_checks:
  - rule: path_tolerance_joint < max_lead
    unless: path_tolerance_joint <= 0.0
    description: the reference keeps within max_lead of the measurement, a larger joint tolerance could never be exceeded
  - rule: stop_distance < slow_distance
    unless: slow_distance <= 0.0
    description: the task scale ramps from 1 at slow_distance down to 0 at stop_distance
  - rule: repulsion_min_distance < influence_distance
    description: the repulsion (eq. 4) acts below influence_distance, its clearance floor must lie below it
