# Fault 9 of the fault suite (docs/reliability.md): an obstacle appears inside the protective
# distance. The paper's slew along the facade; at t = 10 s a sphere (r = 0.3 m) appears 0.275 m
# ahead of the brush, on its line of motion (the TCP moves at 0.5 m/s towards it): inside the
# controller's protective stop zone (protective_stop_distance 0.15 m + protective_stop_time 0.3 s x
# the approach speed 0.5 m/s = 0.30 m), outside the braking distance (nearer, no stop can avoid it).
# The controller stops the task within one period (PROTECTIVE_STOP), the planner replans around it
# or stops; the sphere disappears at t = 18 s and the boom goes on to the goal. Position: the
# lockstep TCP at t = 10 s plus 0.78 m along its velocity (boom_core capsule_clearance: 0.275 m).
name: protective_stop_appear
description: >-
  The paper's slew; at t = 10 s a sphere appears 0.275 m ahead of the moving brush (inside the
  protective distance) and vanishes at 18 s: the protective stop acts at once, the task completes.
duration: 70.0
safety_margin: 0.10
start:
  q: [1.3964, 1.4988, 1.3557, 0.9851, 0.8695, 0.3, -0.4, 0.0, 0.3, 0.0, 0.0, 0.0]
goal:
  q: [1.2893, 1.6519, 1.3239, 0.9558, 0.9152, 0.3, 0.4, 0.0, 0.3, 0.0, 0.0, 2.3]
obstacles:
  - {id: 3, type: plane, position: [24.2, 0.0, 0.0], normal: [-1.0, 0.0, 0.0], group: facade}
obstacle_timeline:
  - {t: 10.0, op: add, id: 9, type: sphere, radius: 0.3, position: [22.369, -4.196, 7.031]}
  - {t: 18.0, op: remove, id: 9}
expect:
  reach_goal: true
