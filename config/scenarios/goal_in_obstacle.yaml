# The goal lies inside an obstacle: no collision-free band exists. The planner must say
# so (BLOCKED; the pose itself is reachable within the joint limits, so not UNREACHABLE)
# and the boom must come to a safe stop before the conflict.
name: goal_in_obstacle
description: >-
  The paper's slew with a sphere around the goal pose: the task must end in a safe
  stop with a clear status.
duration: 45.0
safety_margin: 0.15
start:
  q: [1.3964, 1.4988, 1.3557, 0.9851, 0.8695, 0.3, -0.4, 0.0, 0.3, 0.0, 0.0, 0.0]
goal:
  q: [1.2893, 1.6519, 1.3239, 0.9558, 0.9152, 0.3, 0.4, 0.0, 0.3, 0.0, 0.0, 2.3]
obstacles:
  - {id: 1, type: sphere, radius: 1.2, position: [21.1, 8.9, 7.7]}
  - {id: 3, type: plane, position: [24.2, 0.0, 0.0], normal: [-1.0, 0.0, 0.0], group: facade}
expect:
  reach_goal: false
  planner_status: BLOCKED
