"""Bringup of the boom stack: the launch file (launch/boom.launch.yaml) and the robot description node."""
