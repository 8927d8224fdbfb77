"""The manipulator: robot description (model), cylinder linkages, kinematics in actuator coordinates."""
