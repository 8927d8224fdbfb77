# The paper's demonstration (sec. 5, Fig. 6-8): the global path (the shortest path in
# joint space, mapped through forward kinematics) from start to goal runs through
# obstacle 2; obstacle 1 moves to 1' during the motion, towards the boom; a building
# facade (half-space) stands behind the path; the tool turns by 134 deg (geodesic).
name: paper
description: >-
  Slew from beta1 = -0.4 to +0.4 rad along a facade; obstacle 2 blocks the joint-space
  path, obstacle 1 moves next to the boom (1 -> 1'), the brush turns by 134 deg.
duration: 60.0
safety_margin: 0.15
start:
  q: [1.3964, 1.4988, 1.3557, 0.9851, 0.8695, 0.3, -0.4, 0.0, 0.3, 0.0, 0.0, 0.0]
goal:
  q: [1.2893, 1.6519, 1.3239, 0.9558, 0.9152, 0.3, 0.4, 0.0, 0.3, 0.0, 0.0, 2.3]
obstacles:
  - {id: 1, type: sphere, radius: 0.8, position: [14.0, -7.0, 12.5]}
  - {id: 2, type: sphere, radius: 1.0, position: [23.2, 0.5, 7.0]}
  - {id: 3, type: plane, position: [24.2, 0.0, 0.0], normal: [-1.0, 0.0, 0.0], group: facade}
  - {id: 4, type: tree, base: [16.0, 7.5, 0.0], trunk_radius: 0.3, trunk_height: 4.0, crown_radius: 1.5}
obstacle_timeline:
  - {t: 3.0, op: move, id: 1, position: [15.0, -1.5, 10.2], duration: 5.0}
expect:
  reach_goal: true
