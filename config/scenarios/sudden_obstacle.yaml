# An obstacle appears suddenly while the boom moves: at t = 6 s a sphere appears ahead
# of the tool and moves onto the path for 4 s (a moving obstacle: the band's influence
# distance grows with its speed, paper sec. 4).
name: sudden_obstacle
description: >-
  The paper's slew without obstacle 2; at t = 6 s a sphere appears and moves onto the
  path ahead of the tool.
duration: 60.0
safety_margin: 0.15
start:
  q: [1.3964, 1.4988, 1.3557, 0.9851, 0.8695, 0.3, -0.4, 0.0, 0.3, 0.0, 0.0, 0.0]
goal:
  q: [1.2893, 1.6519, 1.3239, 0.9558, 0.9152, 0.3, 0.4, 0.0, 0.3, 0.0, 0.0, 2.3]
obstacles:
  - {id: 3, type: plane, position: [24.2, 0.0, 0.0], normal: [-1.0, 0.0, 0.0], group: facade}
obstacle_timeline:
  - {t: 6.0, op: add, id: 7, type: sphere, radius: 0.7, position: [23.0, 6.0, 8.5]}
  - {t: 6.0, op: move, id: 7, position: [22.7, 2.5, 7.3], duration: 4.0}
expect:
  reach_goal: true
