# An obstacle stops within the tool's safety margin of the path and leaves no way around:
# during the paper's slew (without obstacle 2) a wall (a box from the facade 8 m out,
# 14 m high) slides across the path ahead of the tool and stays there. The band cannot
# pass (BLOCKED); the planner stops the boom before the wall, at rest, with the status
# saying so, and never keeps the trajectory through it.
name: stop_before_obstacle
description: >-
  The paper's slew; at t = 6 s a wall slides across the path ahead of the brush and
  stays: the boom stops before it (BLOCKED, stopping).
duration: 28.0
safety_margin: 0.15
start:
  q: [1.3964, 1.4988, 1.3557, 0.9851, 0.8695, 0.3, -0.4, 0.0, 0.3, 0.0, 0.0, 0.0]
goal:
  q: [1.2893, 1.6519, 1.3239, 0.9558, 0.9152, 0.3, 0.4, 0.0, 0.3, 0.0, 0.0, 2.3]
obstacles:
  - {id: 3, type: plane, position: [24.2, 0.0, 0.0], normal: [-1.0, 0.0, 0.0], group: facade}
obstacle_timeline:
  - {t: 6.0, op: add, id: 8, type: box, position: [8.0, 2.0, 7.0], size: [8.0, 0.6, 14.0]}
  - {t: 6.0, op: move, id: 8, position: [20.2, 2.0, 7.0], duration: 3.0}
expect:
  reach_goal: false
  planner_status: BLOCKED
