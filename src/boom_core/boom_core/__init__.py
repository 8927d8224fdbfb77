"""Pure-Python core of the boom motion-control stack (no ROS imports).

One concept per module: :mod:`~boom_core.model` (robot description),
:mod:`~boom_core.linkage` (cylinder <-> angle), :mod:`~boom_core.kinematics`
(FK, Jacobians in actuator coordinates), :mod:`~boom_core.redundancy` (eq. 3 KKT,
P and p), :mod:`~boom_core.controller` (one control step),
:mod:`~boom_core.obstacles` / :mod:`~boom_core.obstacle_groups` /
:mod:`~boom_core.distances` / :mod:`~boom_core.proximity` (primitives and distances),
:mod:`~boom_core.band` (elastic band), :mod:`~boom_core.spline`,
:mod:`~boom_core.timing`, :mod:`~boom_core.orientation`,
:mod:`~boom_core.tcp_trajectory`, :mod:`~boom_core.planner`,
:mod:`~boom_core.hydraulics` (drive model), :mod:`~boom_core.scenario`,
:mod:`~boom_core.runlog`, :mod:`~boom_core.metrics`, :mod:`~boom_core.sim`
(lockstep closed loop). Import the modules directly; this package file stays
light so that a node imports only what it uses.
"""
