# Parameter schema of the obstacle_publisher node (boom_teleop; format: boom_core.config.schema).
obstacle_publisher:
  scenario_file:
    type: string
    default_value: ''
    description: 'scenario YAML with obstacles and obstacle_timeline (empty: none)'
    read_only: true
  rate:
    type: double
    default_value: 2.0
    unit: Hz
    description: periodic republish rate of /obstacles (every change is published at once too)
    read_only: true
    validation: {bounds<>: [0.1, 100.0]}
  timeline_rate:
    type: double
    default_value: 20.0
    unit: Hz
    description: timeline sampling rate (moving obstacles are republished at it)
    read_only: true
    validation: {bounds<>: [1.0, 200.0]}
  frame_id:
    type: string
    default_value: world
    description: frame of the markers
  wait_for_subscribers:
    type: int
    default_value: 0
    description: start the timeline once /obstacles has this many subscribers
    validation: {bounds<>: [0, 100]}
