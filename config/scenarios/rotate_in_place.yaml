# An in-place task: turn the brush by exactly 180 deg about its own axis where it is
# (goal = the start configuration with beta6 + pi: same TCP position, the relative
# rotation is exactly pi). The planner plans a pure rotation along the geodesic about
# one axis, chosen by the rule at pi (boom_core.geometry.orientation.Geodesic: the world
# direction's largest component positive), timed by the angular limits alone.
name: rotate_in_place
description: >-
  At the paper's start pose in front of the facade, the brush turns by 180 deg about its
  own axis without moving the TCP.
duration: 25.0
safety_margin: 0.15
start:
  q: [1.3964, 1.4988, 1.3557, 0.9851, 0.8695, 0.3, -0.4, 0.0, 0.3, 0.0, 0.0, 0.0]
goal:
  q: [1.3964, 1.4988, 1.3557, 0.9851, 0.8695, 0.3, -0.4, 0.0, 0.3, 0.0, 0.0, 3.141592653589793]
obstacles:
  - {id: 3, type: plane, position: [24.2, 0.0, 0.0], normal: [-1.0, 0.0, 0.0], group: facade}
expect:
  reach_goal: true
  planner_status: DONE
