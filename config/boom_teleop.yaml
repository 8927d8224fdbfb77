# Parameters of the boom_teleop nodes (ROS params-file format).
joy_teleop:
  ros__parameters:
    source: auto            # auto | joystick | keyboard | timeline
    device: /dev/input/js0
    rate: 50.0              # Hz
    n_axes: 6
    n_buttons: 8
    deadman_button: 4       # -1 disables the deadman gate
obstacle_publisher:
  ros__parameters:
    rate: 2.0               # Hz, periodic republish (plus on every change)
    timeline_rate: 20.0     # Hz, timeline sampling (moving obstacles are republished at it)
    frame_id: world
    wait_for_subscribers: 2 # start the timeline once the planner and the proximity sensors listen
