# The goal lies outside the boom's workspace: 30.4 m from the base, beyond the reach
# radius of 27.64 m (boom_core.planning.reachability). The planner must say so
# (UNREACHABLE, before any motion: nothing is planned) and the boom must stay at rest.
name: unreachable_goal
description: >-
  The brush is sent 13 m up the facade above the paper's goal, beyond the reach of the
  boom: the planner reports UNREACHABLE and the boom never moves.
duration: 10.0
safety_margin: 0.15
start:
  q: [1.3964, 1.4988, 1.3557, 0.9851, 0.8695, 0.3, -0.4, 0.0, 0.3, 0.0, 0.0, 0.0]
goal:
  position: [21.1, 8.9, 20.0]
  orientation: [0.0, 0.0, 0.0, 1.0]
obstacles:
  - {id: 3, type: plane, position: [24.2, 0.0, 0.0], normal: [-1.0, 0.0, 0.0], group: facade}
expect:
  reach_goal: false
  planner_status: UNREACHABLE
