# Inspection along an overhead power line: the TCP sweeps 13 m under a line
# (a 40 m cylinder of 3 cm radius, 1.3 m above the tool) that also crosses above the
# outer arm, while the brush turns by 63 deg.
name: power_line
description: >-
  Slew from beta1 = -0.3 to +0.3 rad under an overhead line that crosses above the
  boom's outer arm.
duration: 45.0
safety_margin: 0.15
start:
  q: [1.3964, 1.4988, 1.3557, 0.9851, 0.8695, 0.3, -0.3, 0.0, 0.3, 0.0, 0.0, 0.0]
goal:
  q: [1.3964, 1.4988, 1.3557, 0.9851, 0.8695, 0.3, 0.3, 0.0, 0.3, 0.0, 0.0, 1.0]
obstacles:
  - {id: 1, type: power_line, start: [21.0, -20.0, 8.2], end: [21.0, 20.0, 8.2], radius: 0.03}
expect:
  reach_goal: true
