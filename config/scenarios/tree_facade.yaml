# Cleaning next to a tree in front of a facade: the brush rises 7 m along the facade
# (x = 23.4 m) while turning by 69 deg; a tree stands between the boom and the
# facade, its crown 0.7 m beside the arm.
name: tree_facade
description: >-
  The brush climbs from z = 4 m to z = 11 m, 1 m in front of a facade, next to a
  tree whose crown is close to the boom.
duration: 45.0
safety_margin: 0.15
start:
  q: [1.3563, 1.4366, 1.3169, 0.9771, 0.8791, 0.2996, 0.1025, -0.0028, 0.3771, 0.0005, 0.089, 0.001]
goal:
  q: [1.3963, 1.5769, 1.4369, 1.0211, 0.8743, 0.3018, 0.1007, 0.0164, 0.2269, 0.1671, -0.0812, 1.024]
obstacles:
  - {id: 1, type: plane, position: [23.4, 0.0, 0.0], normal: [-1.0, 0.0, 0.0], group: facade}
  - {id: 2, type: tree, base: [18.0, 4.2, 0.0], trunk_radius: 0.3, trunk_height: 4.0, crown_radius: 1.5}
expect:
  reach_goal: true
