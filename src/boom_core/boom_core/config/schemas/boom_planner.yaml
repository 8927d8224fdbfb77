# Parameter schema of the boom_planner node (format: boom_core.config.schema).
# The planner's own parameters (c_int ... orientation_blend_time) are read by
# boom_core.planning.planner.PlannerParams (the band's by BandParams); the others by the node.
boom_planner:
  robot_file:
    type: string
    default_value: ''
    description: 'robot description YAML (empty: config/boom.yaml)'
    read_only: true
  scenario:
    type: string
    default_value: ''
    description: 'scenario name (config/scenarios) or YAML path giving start and goal (empty: /planner/goal + /joint_states)'
    read_only: true
  rate:
    type: double
    default_value: 20.0
    unit: Hz
    description: band relaxation / replanning rate
    read_only: true
    validation: {bounds<>: [1.0, 200.0]}
  joint_line_nodes:
    type: int
    default_value: 50
    description: samples of the joint-space straight line (global path)
    validation: {bounds<>: [2, 2000]}
  wait_for_obstacles:
    type: bool
    default_value: true
    description: plan only after the first /obstacles message
  wait_for_controller:
    type: string
    default_value: boom_controller
    description: >-
      plan only once this node subscribes /tcp/trajectory and reports on /<name>/status a state other
      than STALE_INPUT / INVALID_INPUT, so that it follows the first trajectory from its start
      (empty: do not wait)
    read_only: true
  diagnostics_period:
    type: double
    default_value: 1.0
    unit: s
    description: period of /diagnostics
    read_only: true
    validation: {bounds<>: [0.05, 60.0]}
  # --- elastic band (paper eq. 5-10, sec. 4) ---
  c_int:
    type: double
    default_value: 1.0
    unit: N
    description: band tension constant (eq. 5)
    validation: {bounds<>: [1.0e-6, 1.0e+6]}
  c_ext:
    type: double
    default_value: 10.0
    unit: N/m
    description: band repulsion constant (eq. 7)
    validation: {bounds<>: [1.0e-6, 1.0e+6]}
  d0:
    type: double
    default_value: 1.0
    unit: m
    description: influence distance of static obstacles (eq. 7)
    validation: {bounds<>: [1.0e-3, 100.0]}
  k_v:
    type: double
    default_value: 0.5
    unit: s
    description: 'moving-obstacle gain: d0_eff = d0 + k_v |v| (sec. 4)'
    validation: {bounds<>: [0.0, 100.0]}
  alpha:
    type: double
    default_value: 0.05
    unit: m/N
    description: band step gain (eq. 10)
    validation: {bounds<>: [1.0e-6, 10.0]}
  max_step:
    type: double
    default_value: 0.05
    unit: m
    description: largest node step per iteration
    validation: {bounds<>: [1.0e-4, 10.0]}
  min_spacing:
    type: double
    default_value: 0.2
    unit: m
    description: smallest band node spacing
    validation: {bounds<>: [1.0e-3, 100.0]}
  max_spacing:
    type: double
    default_value: 0.5
    unit: m
    description: largest band node spacing (>= 2 min_spacing)
    validation: {bounds<>: [2.0e-3, 200.0]}
  tolerance:
    type: double
    default_value: 0.02
    unit: N
    description: the band has converged when max |f| is below this
    validation: {bounds<>: [1.0e-9, 1.0e+3]}
  iterations_per_update:
    type: int
    default_value: 30
    description: band iterations per timer tick
    validation: {bounds<>: [1, 10000]}
  patience_updates:
    type: int
    default_value: 10
    description: ticks before an unconverged band counts as settled or blocked
    validation: {bounds<>: [1, 100000]}
  # --- trajectory (eq. 11-27) ---
  spline_kind:
    type: string
    default_value: approximating
    description: >-
      spline through (interpolating) or near (approximating) the band nodes; the approximating one
      smooths the band's node-to-node wiggles (docs/architecture.md)
    validation: {one_of<>: [[interpolating, approximating]]}
  vel:
    type: double
    default_value: 0.0
    unit: m/s
    description: 'TCP speed limit (0: tcp_limits.vel of the robot description)'
    validation: {bounds<>: [0.0, 100.0]}
  acc:
    type: double
    default_value: 0.0
    unit: m/s^2
    description: 'TCP acceleration limit, norm (0: tcp_limits.acc of the robot description)'
    validation: {bounds<>: [0.0, 100.0]}
  ang_vel:
    type: double
    default_value: 0.0
    unit: rad/s
    description: 'TCP angular speed limit (0: tcp_limits.ang_vel of the robot description)'
    validation: {bounds<>: [0.0, 100.0]}
  ang_acc:
    type: double
    default_value: 0.0
    unit: rad/s^2
    description: 'TCP angular acceleration limit (0: tcp_limits.ang_acc of the robot description)'
    validation: {bounds<>: [0.0, 100.0]}
  sample_dt:
    type: double
    default_value: 0.1
    unit: s
    description: trajectory sample period
    validation: {bounds<>: [1.0e-3, 10.0]}
  replan_tolerance:
    type: double
    default_value: 0.05
    unit: m
    description: band deviation that triggers a new trajectory
    validation: {bounds<>: [1.0e-4, 100.0]}
  safety_margin:
    type: double
    default_value: 0.5
    unit: m
    description: 'smallest admissible TCP clearance (< d0): brush radius 0.2 + boom margin 0.15 + tracking'
    validation: {bounds<>: [1.0e-4, 100.0]}
  lead_time:
    type: double
    default_value: 0.2
    unit: s
    description: a new trajectory starts this long after the tick
    validation: {bounds<>: [0.0, 10.0]}
  conflict_horizon:
    type: double
    default_value: 5.0
    unit: s
    description: stop at once when the active trajectory meets a conflict within this time
    validation: {bounds<>: [1.0e-3, 1000.0]}
  orientation_blend_time:
    type: double
    default_value: 1.0
    unit: s
    description: a replanned trajectory bends its orientation during this time so that its angular velocity starts at the current one
    validation: {bounds<>: [1.0e-3, 100.0]}
cross_checks:
  - rule: safety_margin < d0
    description: the band only repels within d0, so a larger margin could never be kept
  - rule: max_spacing >= 2.0 * min_spacing
    description: splitting a long band segment must never create a short one
