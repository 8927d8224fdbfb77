# Parameter schema of the robot_description node (boom_bringup; format: boom_core.config.schema).
robot_description:
  robot_file:
    type: string
    default_value: ''
    description: 'robot description YAML (empty: config/boom.yaml)'
    read_only: true
  rate:
    type: double
    default_value: 30.0
    unit: Hz
    description: publish rate of /robot_joint_states (only while it has a subscriber)
    read_only: true
    validation: {bounds<>: [1.0, 1000.0]}
  idle_check_period:
    type: double
    default_value: 1.0
    unit: s
    description: period of the check for /robot_joint_states subscribers
    read_only: true
    validation: {bounds<>: [0.05, 60.0]}
