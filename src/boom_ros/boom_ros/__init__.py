"""Shared ROS 2 glue for the boom nodes: message conversions, parameter tables, main runner."""
