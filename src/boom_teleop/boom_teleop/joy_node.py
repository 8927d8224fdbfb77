"""``joy_teleop``: publishes sensor_msgs/Joy on /joy from a joystick, the keyboard or a timeline.

Source ``auto`` picks a readable ``/dev/input/js*`` device, else the keyboard
when stdin is a terminal (and no ``timeline_file`` is set), else the timeline
when ``timeline_file`` is set, else publishes the all-zero state.
Axes are zeroed unless the deadman button is held. On exit one all-zero Joy
is published (axes and buttons), so a controller in manual mode stops.
"""
from __future__ import annotations

import sys
import time

import yaml
from boom_ros.node_utils import ConfigError, declare_parameters, run_node
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import Joy

from boom_teleop.joystick import (
    JoyState,
    JsDevice,
    Keyboard,
    TeleopError,
    find_js_device,
    gate_deadman,
    parse_joy_timeline,
)

NODE_NAME = 'joy_teleop'
#: [s] longest wait on exit for the subscribers to acknowledge the all-zero /joy
EXIT_ACK_TIMEOUT = 1.0


def joy_message(state: JoyState, stamp, frame_id: str = 'joy') -> Joy:
    """A Joy message of ``state`` (axes float32, buttons int32)."""
    msg = Joy()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.axes = [float(a) for a in state.axes]
    msg.buttons = [int(b) for b in state.buttons]
    return msg


class _Idle:
    """Source of the all-zero state (no input device available)."""

    def __init__(self, n_axes: int, n_buttons: int):
        self.state = JoyState.zero(n_axes, n_buttons)

    def poll(self) -> JoyState:
        return self.state

    def close(self) -> None:
        pass


class JoyTeleop(Node):
    """Samples the selected input source at ``rate`` and publishes /joy."""

    def __init__(self):
        super().__init__(NODE_NAME)
        self.p = declare_parameters(self, NODE_NAME)
        self.pub = self.create_publisher(Joy, '/joy', 10)
        self.source = self._open_source(self.p['source'])
        self.t0: float | None = None
        self.finished = False
        self.timer = self.create_timer(1.0 / self.p['rate'], self._tick)
        self.get_logger().info(f'joy source: {self.source_name}')

    def _open_source(self, source: str):
        n_axes, n_buttons = self.p['n_axes'], self.p['n_buttons']
        self.timeline = None
        if source in ('auto', 'joystick'):
            path = find_js_device(self.p['device'])
            if path:
                self.source_name = f'joystick {path}'
                return JsDevice(path, n_axes, n_buttons)
            if source == 'joystick':
                raise ConfigError(f'device: no readable joystick at {self.p["device"]!r}')
        if source == 'keyboard' or (source == 'auto' and sys.stdin.isatty() and not self.p['timeline_file']):
            self.source_name = 'keyboard (w/s a/d r/f i/k j/l u/o, space toggles deadman)'
            return Keyboard(n_axes, n_buttons, self.p['deadman_button'])
        if not self.p['timeline_file']:
            if source == 'auto':  # nothing to read: publish the released (all-zero) state
                self.source_name = 'none (no joystick, terminal or timeline): zero input'
                return _Idle(n_axes, n_buttons)
            raise ConfigError('timeline_file: empty, and no joystick or terminal is available')
        try:
            with open(self.p['timeline_file'], encoding='utf-8') as f:
                doc = yaml.safe_load(f) or {}
            if source == 'auto' and isinstance(doc, dict) and 'joy_timeline' not in doc:
                # a scenario without a joystick script (boom launch passes every scenario)
                self.source_name = f'none ({self.p["timeline_file"]} has no joy_timeline): zero input'
                return _Idle(n_axes, n_buttons)
            self.timeline = parse_joy_timeline(doc.get('joy_timeline'), n_axes, n_buttons)
        except (OSError, TeleopError, TypeError, ValueError) as exc:
            raise ConfigError(f'timeline_file {self.p["timeline_file"]!r}: {exc}') from exc
        self.source_name = f'timeline {self.p["timeline_file"]} ({len(self.timeline.times)} entries)'
        return None

    def _state(self) -> JoyState | None:
        if self.timeline is None:
            return self.source.poll()
        if self.t0 is None:
            if self.pub.get_subscription_count() < self.p['wait_for_subscribers']:
                return None
            self.t0 = time.monotonic()
            self.get_logger().info(f'timeline started t0_wall_ns={time.time_ns()}')
        t = time.monotonic() - self.t0
        if t > self.timeline.duration + 1.0 / self.p['rate'] and self.p['exit_after_timeline']:
            self.finished = True
            raise SystemExit(0)
        return self.timeline.sample(t)

    def _tick(self) -> None:
        state = self._state()
        if state is None:
            return
        state = gate_deadman(state, self.p['deadman_button'])
        self.pub.publish(joy_message(state, self.get_clock().now().to_msg()))

    def on_shutdown(self) -> None:
        """Publish one all-zero Joy and release the input device / terminal."""
        zero = JoyState.zero(self.p['n_axes'], self.p['n_buttons'])
        self.pub.publish(joy_message(zero, self.get_clock().now().to_msg()))
        # a reliable writer destroyed right after its last write can lose it (a fresh-clone suite next
        # to a CPU hog received no all-zero /joy after the exit): wait until the readers have it
        self.pub.wait_for_all_acked(Duration(seconds=EXIT_ACK_TIMEOUT))
        if self.source is not None:
            self.source.close()


def main(args=None) -> int:
    return run_node(JoyTeleop, args)


if __name__ == '__main__':
    sys.exit(main())
