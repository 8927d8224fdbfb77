# Issue 15, class 4: allowed contacts. The paper's slew in front of a building entry: the facade is
# a building box with its ground half-space (group `ground`). The turret stands on the ground (its
# capsule reaches 0.6 m below z = 0): an allowed contact by default, so it neither counts as a
# collision in the metrics nor pushes through the proximity sensors or the capsule protection.
name: safety_building_entry
description: >-
  The paper's slew in front of a building (box + ground half-space); the turret stands on the
  ground: an allowed contact, no collision.
duration: 60.0
safety_margin: 0.15
start:
  q: [1.3964, 1.4988, 1.3557, 0.9851, 0.8695, 0.3, -0.4, 0.0, 0.3, 0.0, 0.0, 0.0]
goal:
  q: [1.2893, 1.6519, 1.3239, 0.9558, 0.9152, 0.3, 0.4, 0.0, 0.3, 0.0, 0.0, 2.3]
obstacles:
  - {id: 20, type: building, footprint_center: [29.2, 0.0, 0.0], size: [10.0, 30.0, 15.0]}
  - {id: 4, type: tree, base: [16.0, 7.5, 0.0], trunk_radius: 0.3, trunk_height: 4.0, crown_radius: 1.5}
expect:
  reach_goal: true
