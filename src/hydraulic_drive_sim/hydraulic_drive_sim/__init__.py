"""Simulated electro-hydraulic drives of the 12 boom actuators; publishes /joint_states."""
