# Issue 15, class 3: the tool is protected. The paper's slew along the facade; from t = 23 s to
# 26 s a sphere moves across the TCP path ahead of the brush and stops next to it, between the path
# and the facade: its surface 0.05 m from the planned TCP point at y = 4.5 (the brush would get
# there at t = 29 s; at t = 26 s it is 0.84 m from the sphere), inside the tool's safety margin
# (0.15 m). The brush has no proximity sensor: only its capsule clearance (the controller's
# capsule protection and protective stop) and the planner's band keep it clear. The sphere leaves
# at t = 40 s so that the task can end. Lockstep: the planner reports BLOCKED and stops the
# trajectory, the controller slows near the sphere and its PROTECTIVE_STOP holds the brush at about
# 0.2 m from it until it leaves, then the boom reaches the goal (tests/test_safety.py,
# tests/test_sim.py).
name: safety_tool_sphere
description: >-
  A sphere crosses the TCP path ahead of the brush and stops within the tool's safety margin of it,
  close to the facade; the brush keeps its margin or the boom stops before it (PROTECTIVE_STOP).
duration: 85.0   # the boom resumes at ~54 s after the stop and arrives at ~70 s
safety_margin: 0.15
start:
  q: [1.3964, 1.4988, 1.3557, 0.9851, 0.8695, 0.3, -0.4, 0.0, 0.3, 0.0, 0.0, 0.0]
goal:
  q: [1.2893, 1.6519, 1.3239, 0.9558, 0.9152, 0.3, 0.4, 0.0, 0.3, 0.0, 0.0, 2.3]
obstacles:
  - {id: 3, type: plane, position: [24.2, 0.0, 0.0], normal: [-1.0, 0.0, 0.0], group: facade}
obstacle_timeline:
  - {t: 23.0, op: add, id: 7, type: sphere, radius: 0.5, position: [21.0, 5.5, 7.41]}
  - {t: 23.0, op: move, id: 7, position: [23.0, 4.5, 7.41], duration: 3.0}
  - {t: 40.0, op: remove, id: 7}
expect:
  reach_goal: true
