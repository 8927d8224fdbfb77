# Parameter schema of the joy_teleop node (boom_teleop; format: boom_core.config.schema).
joy_teleop:
  source:
    type: string
    default_value: auto
    description: input source (auto picks a joystick, else the terminal, else the timeline, else zero input)
    read_only: true
    validation: {one_of<>: [[auto, joystick, keyboard, timeline]]}
  device:
    type: string
    default_value: /dev/input/js0
    description: Linux joystick device (js_event protocol)
    read_only: true
  timeline_file:
    type: string
    default_value: ''
    description: YAML file with a joy_timeline list of {t, axes, buttons}
    read_only: true
  rate:
    type: double
    default_value: 50.0
    unit: Hz
    description: publish rate of /joy
    read_only: true
    validation: {bounds<>: [1.0, 1000.0]}
  n_axes:
    type: int
    default_value: 6
    description: number of axes published
    read_only: true
    validation: {bounds<>: [1, 32]}
  n_buttons:
    type: int
    default_value: 8
    description: number of buttons published
    read_only: true
    validation: {bounds<>: [1, 64]}
  deadman_button:
    type: int
    default_value: 4
    description: 'button index that must be held for non-zero axes (-1: no deadman)'
    validation: {bounds<>: [-1, 63]}
  wait_for_subscribers:
    type: int
    default_value: 0
    description: 'timeline: start the clock once /joy has this many subscribers'
    validation: {bounds<>: [0, 100]}
  exit_after_timeline:
    type: bool
    default_value: false
    description: 'timeline: stop publishing (exit 0) after the last entry + 1 period'
