# Parameters of the boom_planner node (ROS params-file format); see docs/planner.md.
# Units in brackets; bounds and descriptions: `ros2 param describe /boom_planner <name>`.
boom_planner:
  ros__parameters:
    robot_file: ''               # '' -> config/boom.yaml
    scenario: ''                 # scenario name (config/scenarios/<name>.yaml) or path; '' -> /planner/goal + /joint_states
    rate: 20.0                   # [Hz] band relaxation / replanning rate
    joint_line_nodes: 50         # samples of the joint-space straight line (global path)
    wait_for_obstacles: true     # plan only after the first /obstacles message
    wait_for_controller: boom_controller  # plan once this node subscribes /tcp/trajectory and its status is not STALE/INVALID ('' = no wait)
    diagnostics_period: 1.0      # [s]
    # elastic band (paper eq. 5-10, sec. 4)
    c_int: 1.0                   # [N] tension
    c_ext: 10.0                  # [N/m] repulsion
    d0: 1.0                      # [m] influence distance of static obstacles
    k_v: 0.5                     # [s] moving obstacles: d0_eff = d0 + k_v |v|
    alpha: 0.05                  # [m/N] step gain
    max_step: 0.05               # [m] per node and iteration
    min_spacing: 0.2             # [m] node spacing bounds (max >= 2 min)
    max_spacing: 0.5             # [m]
    tolerance: 0.02              # [N] converged when max |f| < tolerance
    iterations_per_update: 30    # band iterations per tick
    patience_updates: 10         # ticks before an unconverged band counts as settled / blocked
    # trajectory (eq. 11-27)
    spline_kind: approximating   # interpolating | approximating
    vel: 0.5                     # [m/s] TCP limits (defaults: tcp_limits of config/boom.yaml)
    acc: 0.25                    # [m/s^2]
    ang_vel: 0.3                 # [rad/s]
    ang_acc: 0.3                 # [rad/s^2]
    sample_dt: 0.1               # [s] trajectory sample period
    replan_tolerance: 0.05       # [m] band deviation that triggers a new trajectory
    safety_margin: 0.5           # [m] smallest TCP clearance (< d0): brush radius 0.2 + boom margin 0.15 + tracking
    lead_time: 0.2               # [s] a new trajectory starts this long after the tick
    conflict_horizon: 5.0        # [s] stop at once when the active trajectory conflicts this soon
    orientation_blend_time: 1.0  # [s] a replanned orientation joins the current angular velocity within this
