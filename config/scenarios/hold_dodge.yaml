# Hold here and let the boom dodge (paper eq. 4): the goal is the start pose itself, so
# the planner plans a hold; a sphere comes down onto the middle of the boom (arm3) and
# stops 0.28 m above where arm3 started. The TCP must stay at its pose within the tracking tolerance
# while the controller's self-motion moves the boom away from the sphere.
name: hold_dodge
description: >-
  The brush holds its pose at the paper's start while a sphere descends onto the boom;
  the boom's self-motion avoids it.
duration: 30.0
safety_margin: 0.15
start:
  q: [1.3964, 1.4988, 1.3557, 0.9851, 0.8695, 0.3, -0.4, 0.0, 0.3, 0.0, 0.0, 0.0]
goal:
  q: [1.3964, 1.4988, 1.3557, 0.9851, 0.8695, 0.3, -0.4, 0.0, 0.3, 0.0, 0.0, 0.0]
obstacles:
  - {id: 1, type: sphere, radius: 0.8, position: [10.8, -4.6, 15.0]}
  - {id: 3, type: plane, position: [24.2, 0.0, 0.0], normal: [-1.0, 0.0, 0.0], group: facade}
obstacle_timeline:
  - {t: 4.0, op: move, id: 1, position: [10.8, -4.6, 10.3], duration: 10.0}
expect:
  reach_goal: true
  planner_status: DONE
  hold: true
