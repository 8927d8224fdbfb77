"""Teleoperation: joystick (device, keyboard or scripted timeline) and obstacle publishers."""
