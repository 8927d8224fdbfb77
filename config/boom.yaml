# Robot description of the 12-d.o.f. macro/micro manipulator (paper eq. 1).
# SI units, radians. Frame "world": z up, origin at the slewing bearing on the ground.
# Documented in docs/robot.md. Loaded and validated by boom_core.robot.model.load_model.
name: facade_boom_24m

# Generalized coordinates in paper eq. 1 order. Limits: position [m or rad],
# velocity [m/s or rad/s], acceleration [m/s^2 or rad/s^2]. For s1..s5 the
# position is the cylinder displacement from its retracted length (0 = retracted).
coordinates:
  s1:    {min: 0.0,  max: 1.86,  vel: 0.15, acc: 0.30, home: 1.396}
  s2:    {min: 0.0,  max: 2.03,  vel: 0.15, acc: 0.30, home: 1.499}
  s3:    {min: 0.0,  max: 1.71,  vel: 0.15, acc: 0.30, home: 1.356}
  s4:    {min: 0.0,  max: 1.38,  vel: 0.15, acc: 0.30, home: 0.985}
  s5:    {min: 0.0,  max: 1.18,  vel: 0.15, acc: 0.30, home: 0.869}
  s6:    {min: 0.0,  max: 0.60,  vel: 0.20, acc: 1.00, home: 0.30}
  beta1: {min: -3.0, max: 3.0,   vel: 0.15, acc: 0.20, home: 0.0}
  beta2: {min: -1.5, max: 1.5,   vel: 0.60, acc: 1.50, home: 0.0}
  beta3: {min: -1.5, max: 1.5,   vel: 0.60, acc: 1.50, home: 0.3}
  beta4: {min: -2.5, max: 2.5,   vel: 0.80, acc: 2.00, home: 0.0}
  beta5: {min: -1.5, max: 1.5,   vel: 0.80, acc: 2.00, home: 0.0}
  beta6: {min: -6.0, max: 6.0,   vel: 2.00, acc: 4.00, home: 0.0}

# Closed triangle linkages: the cylinder joins a pivot at distance pivot_a from
# the joint on the preceding body and a pivot at distance pivot_b on the driven
# link. With gamma the angle between the two pivot arms,
#   L(gamma)^2 = a^2 + b^2 - 2 a b cos(gamma),  L = retracted_length + s,
#   theta = gamma - offset   (theta: the joint angle, positive lifts the link).
linkages:
  s1: {pivot_a: 1.6, pivot_b: 1.8, offset: 0.9208, retracted_length: 1.2915}
  s2: {pivot_a: 1.4, pivot_b: 1.2, offset: 2.2708, retracted_length: 0.5180}
  s3: {pivot_a: 1.2, pivot_b: 1.0, offset: 2.2708, retracted_length: 0.4507}
  s4: {pivot_a: 1.0, pivot_b: 0.8, offset: 1.9708, retracted_length: 0.3857}
  s5: {pivot_a: 0.8, pivot_b: 0.7, offset: 1.9708, retracted_length: 0.2935}

# The kinematic chain, base to tool. Each joint: its coordinate, its type
# (revolute about `axis`, or prismatic along `axis`, in the parent link frame
# after the fixed `origin` translation), and the child link it moves.
# Collision geometry: a capsule from `from` to `to` (child-link frame) with `radius`.
# Inertia: solid cylinder along the capsule (mass in kg), used for dynamics.
chain:
  - {joint: beta1, type: revolute,  axis: [0, 0, 1],  origin: [0.0, 0.0, 0.0], link: turret,
     from: [0.0, 0.0, 0.0], to: [0.0, 0.0, 2.0], radius: 0.60, mass: 3000.0}
  - {joint: s1,    type: revolute,  axis: [0, -1, 0], origin: [0.4, 0.0, 2.0], link: arm1,
     from: [0.0, 0.0, 0.0], to: [6.0, 0.0, 0.0], radius: 0.35, mass: 2500.0}
  - {joint: s2,    type: revolute,  axis: [0, -1, 0], origin: [6.0, 0.0, 0.0], link: arm2,
     from: [0.0, 0.0, 0.0], to: [5.5, 0.0, 0.0], radius: 0.30, mass: 1800.0}
  - {joint: s3,    type: revolute,  axis: [0, -1, 0], origin: [5.5, 0.0, 0.0], link: arm3,
     from: [0.0, 0.0, 0.0], to: [5.0, 0.0, 0.0], radius: 0.25, mass: 1200.0}
  - {joint: s4,    type: revolute,  axis: [0, -1, 0], origin: [5.0, 0.0, 0.0], link: arm4,
     from: [0.0, 0.0, 0.0], to: [4.0, 0.0, 0.0], radius: 0.20, mass: 800.0}
  - {joint: s5,    type: revolute,  axis: [0, -1, 0], origin: [4.0, 0.0, 0.0], link: arm5,
     from: [0.0, 0.0, 0.0], to: [3.0, 0.0, 0.0], radius: 0.15, mass: 500.0}
  - {joint: beta2, type: revolute,  axis: [0, 0, 1],  origin: [3.0, 0.0, 0.0], link: wrist_yaw,
     from: [0.0, 0.0, 0.0], to: [0.25, 0.0, 0.0], radius: 0.12, mass: 60.0}
  - {joint: beta3, type: revolute,  axis: [0, -1, 0], origin: [0.25, 0.0, 0.0], link: wrist_pitch,
     from: [0.0, 0.0, 0.0], to: [0.25, 0.0, 0.0], radius: 0.12, mass: 50.0}
  - {joint: beta4, type: revolute,  axis: [1, 0, 0],  origin: [0.25, 0.0, 0.0], link: wrist_roll,
     from: [0.0, 0.0, 0.0], to: [0.30, 0.0, 0.0], radius: 0.10, mass: 40.0}
  - {joint: s6,    type: prismatic, axis: [1, 0, 0],  origin: [0.30, 0.0, 0.0], link: telescope,
     from: [-0.30, 0.0, 0.0], to: [0.0, 0.0, 0.0], radius: 0.08, mass: 30.0}
  - {joint: beta5, type: revolute,  axis: [0, -1, 0], origin: [0.10, 0.0, 0.0], link: tool_pitch,
     from: [0.0, 0.0, 0.0], to: [0.25, 0.0, 0.0], radius: 0.08, mass: 20.0}
  - {joint: beta6, type: revolute,  axis: [1, 0, 0],  origin: [0.25, 0.0, 0.0], link: brush,
     from: [0.0, 0.0, 0.0], to: [0.35, 0.0, 0.0], radius: 0.20, mass: 25.0}

# Tool center point: a fixed offset in the brush frame (the brush face).
tcp: {link: brush, offset: [0.35, 0.0, 0.0]}

# Payload carried by the tool (rigid-body dynamics): a point mass [kg] at com [m] in the frame of
# the TCP link (tcp.link, the brush frame; the TCP is at tcp.offset there). Scenarios may override
# it (`payload:`), the drive (truth) and the controller (its estimate) at run time by parameter.
payload: {mass: 0.0, com: [0.35, 0.0, 0.0]}

# Cartesian TCP limits for the planner's time law.
tcp_limits: {vel: 0.5, acc: 0.25, ang_vel: 0.30, ang_acc: 0.30}

# Proximity sensors: a point on a link (offset in the link frame, on the link axis),
# three on each macro arm element and one on the wrist. Distance to an obstacle
# minus the link radius is the surface clearance at that point.
sensors:
  - {name: arm1_a, link: arm1, offset: [1.2, 0.0, 0.0]}
  - {name: arm1_b, link: arm1, offset: [3.0, 0.0, 0.0]}
  - {name: arm1_c, link: arm1, offset: [5.1, 0.0, 0.0]}
  - {name: arm2_a, link: arm2, offset: [1.1, 0.0, 0.0]}
  - {name: arm2_b, link: arm2, offset: [2.75, 0.0, 0.0]}
  - {name: arm2_c, link: arm2, offset: [4.7, 0.0, 0.0]}
  - {name: arm3_a, link: arm3, offset: [1.0, 0.0, 0.0]}
  - {name: arm3_b, link: arm3, offset: [2.5, 0.0, 0.0]}
  - {name: arm3_c, link: arm3, offset: [4.25, 0.0, 0.0]}
  - {name: arm4_a, link: arm4, offset: [0.8, 0.0, 0.0]}
  - {name: arm4_b, link: arm4, offset: [2.0, 0.0, 0.0]}
  - {name: arm4_c, link: arm4, offset: [3.4, 0.0, 0.0]}
  - {name: arm5_a, link: arm5, offset: [0.6, 0.0, 0.0]}
  - {name: arm5_b, link: arm5, offset: [1.5, 0.0, 0.0]}
  - {name: arm5_c, link: arm5, offset: [2.55, 0.0, 0.0]}
  - {name: wrist,  link: wrist_roll, offset: [0.15, 0.0, 0.0]}
