# Teleop / obstacle timeline used by tests/test_teleop.py and as a demo of the obstacle editor.
# obstacles: scenario schema of boom_core.world.obstacle_groups; obstacle_timeline: commands of
# boom_teleop.obstacle_edit with a time t [s]; joy_timeline: piecewise-constant Joy input.
obstacles:
  - {id: 1, type: sphere, position: [6.0, 2.0, 3.0], radius: 0.5}
  - {id: 2, type: box, position: [8.0, -2.0, 1.0], size: [1.0, 2.0, 2.0], orientation: [0.0, 0.0, 0.3826834, 0.9238795]}
  - {id: 3, type: plane, position: [0.0, 0.0, 0.0]}
obstacle_timeline:
  - {t: 1.0, op: move, id: 1, position: [6.0, 1.0, 3.0]}
  - {t: 1.6, op: add, id: 4, type: cylinder, position: [4.0, 0.0, 2.0], radius: 0.2, height: 4.0}
  - {t: 2.2, op: remove, id: 2}
joy_timeline:
  - {t: 0.0, axes: [0.0, 0.0, 0.0], buttons: [0, 0, 0, 0, 1]}
  - {t: 0.5, axes: [0.5, 0.0, -0.25], buttons: [0, 0, 0, 0, 1]}
  - {t: 1.0, axes: [0.5, 0.0, -0.25], buttons: [0, 0, 0, 0, 0]}
  - {t: 1.5, axes: [0.0, 0.0, 0.0], buttons: [0, 0, 0, 0, 1]}
