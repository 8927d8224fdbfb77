"""Closed-loop runs without ROS: the lockstep simulation, run logs and the figures judged from them."""
