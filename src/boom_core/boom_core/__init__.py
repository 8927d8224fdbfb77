"""Pure-Python core of the boom motion-control stack (no ROS imports).

Subpackages by concern, each importing only the ones listed before it:

* :mod:`boom_core.config` - the config-dir lookup, the finite-number check, the parameter schema of every node;
* :mod:`boom_core.geometry` - rotations, quaternions, the geodesic (eq. 19-27), the TCP state;
* :mod:`boom_core.robot` - robot description, cylinder linkages, kinematics in actuator coordinates;
* :mod:`boom_core.world` - obstacle primitives and groups, distances, proximity sensors, scenarios;
* :mod:`boom_core.planning` - elastic band, Bezier splines, time law, TCP trajectory, planner;
* :mod:`boom_core.control` - one control step assembled from its terms (eq. 3 KKT and SNS, the p and scale terms, the task);
* :mod:`boom_core.plant` - the simulated drives and boom behind one plant interface;
* :mod:`boom_core.simulation` - the lockstep closed loop, run logs and their figures.

Import the modules directly; the package files stay light so that a node imports only what it uses.
"""
