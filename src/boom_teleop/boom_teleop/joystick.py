"""Input sources for the joystick teleop: Linux js device, terminal keyboard, scripted timeline.

Each source keeps a :class:`JoyState` (axes in [-1, 1], buttons 0/1) that
the node samples at its publish rate. The pure parts (event decoding, the key
map, timeline sampling) are functions on plain data so they are tested
without devices or terminals.
"""
from __future__ import annotations

import bisect
import os
import select
import struct
import sys
import time
from dataclasses import dataclass, replace

# linux/joystick.h: struct js_event { __u32 time; __s16 value; __u8 type; __u8 number; }
JS_EVENT = struct.Struct('<IhBB')
JS_EVENT_BUTTON = 0x01
JS_EVENT_AXIS = 0x02
JS_EVENT_INIT = 0x80
JS_AXIS_MAX = 32767.0


class TeleopError(ValueError):
    """Invalid teleop input description; the message names the field and value."""


@dataclass(frozen=True)
class JoyState:
    """Axes (each in [-1, 1], dimensionless) and buttons (0 or 1) of a joystick."""

    axes: tuple[float, ...]
    buttons: tuple[int, ...]

    @staticmethod
    def zero(n_axes: int, n_buttons: int) -> JoyState:
        return JoyState((0.0,) * n_axes, (0,) * n_buttons)


def _set(values: tuple, index: int, value) -> tuple:
    if index >= len(values):
        values = values + (type(value)(0),) * (index + 1 - len(values))
    return values[:index] + (value,) + values[index + 1:]


def decode_js_events(data: bytes) -> list[tuple[int, int, int, int]]:
    """Split raw bytes of a js device into ``(time_ms, value, type, number)`` events (8 bytes each)."""
    n = len(data) // JS_EVENT.size
    return [JS_EVENT.unpack_from(data, i * JS_EVENT.size) for i in range(n)]


def apply_js_event(state: JoyState, event: tuple[int, int, int, int]) -> JoyState:
    """The state after one js event; axis value v in [-32767, 32767] maps to v/32767 (clipped).

    The INIT flag (initial state sent on open) is treated like a normal event;
    unknown event types leave the state unchanged.
    """
    _, value, etype, number = event
    kind = etype & ~JS_EVENT_INIT
    if kind == JS_EVENT_AXIS:
        return replace(state, axes=_set(state.axes, number, max(-1.0, min(1.0, value / JS_AXIS_MAX))))
    if kind == JS_EVENT_BUTTON:
        return replace(state, buttons=_set(state.buttons, number, 1 if value else 0))
    return state


class JsDevice:
    """A Linux joystick (``/dev/input/js*``) read non-blocking."""

    def __init__(self, path: str, n_axes: int, n_buttons: int):
        self.path = path
        self.fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        self.state = JoyState.zero(n_axes, n_buttons)
        self._partial = b''

    def poll(self) -> JoyState:
        """Apply every pending event; the current state."""
        while True:
            try:
                data = os.read(self.fd, JS_EVENT.size * 64)
            except BlockingIOError:
                break
            if not data:
                break
            data = self._partial + data
            usable = len(data) - len(data) % JS_EVENT.size
            self._partial = data[usable:]
            for ev in decode_js_events(data[:usable]):
                self.state = apply_js_event(self.state, ev)
        return self.state

    def close(self) -> None:
        os.close(self.fd)


def find_js_device(path: str) -> str | None:
    """``path`` if it is a readable js device, else the first readable ``/dev/input/js*``, else None."""
    candidates = [path] if path else []
    if os.path.isdir('/dev/input'):
        candidates += sorted(os.path.join('/dev/input', n) for n in os.listdir('/dev/input')
                             if n.startswith('js'))
    for c in candidates:
        if os.path.exists(c) and os.access(c, os.R_OK):
            return c
    return None


# Keyboard: key -> (axis index, value). Layout of teleop_twist_keyboard: w/s forward,
# a/d sideways, r/f up/down; i/k, j/l, u/o the three rotation axes.
KEY_AXES = {
    'w': (1, 1.0), 's': (1, -1.0), 'a': (0, 1.0), 'd': (0, -1.0), 'r': (2, 1.0), 'f': (2, -1.0),
    'i': (4, 1.0), 'k': (4, -1.0), 'j': (3, 1.0), 'l': (3, -1.0), 'u': (5, 1.0), 'o': (5, -1.0),
}
KEY_DEADMAN_TOGGLE = ' '


def apply_key(state: JoyState, key: str, deadman_button: int) -> JoyState:
    """The state after one key: a mapped key sets its axis, space toggles the deadman button."""
    if key == KEY_DEADMAN_TOGGLE and deadman_button >= 0:
        pressed = deadman_button < len(state.buttons) and state.buttons[deadman_button]
        return replace(state, buttons=_set(state.buttons, deadman_button, 0 if pressed else 1))
    if key in KEY_AXES:
        axis, value = KEY_AXES[key]
        return replace(state, axes=_set(state.axes, axis, value))
    return state


class Keyboard:
    """Terminal keyboard in raw mode (restored by :meth:`close`); axes decay after ``hold`` s."""

    def __init__(self, n_axes: int, n_buttons: int, deadman_button: int, hold: float = 0.3):
        import termios
        import tty
        self.fd = sys.stdin.fileno()
        self._saved = termios.tcgetattr(self.fd)
        tty.setcbreak(self.fd)
        self.state = JoyState.zero(n_axes, n_buttons)
        self.deadman_button = deadman_button
        self.hold = hold
        self._last_key = 0.0

    def poll(self) -> JoyState:
        while select.select([self.fd], [], [], 0.0)[0]:
            key = os.read(self.fd, 1).decode('utf-8', errors='ignore').lower()
            if not key:
                break
            self.state = apply_key(self.state, key, self.deadman_button)
            if key in KEY_AXES:
                self._last_key = time.monotonic()
        if time.monotonic() - self._last_key > self.hold:  # no repeat: key released
            self.state = replace(self.state, axes=(0.0,) * len(self.state.axes))
        return self.state

    def close(self) -> None:
        import termios
        termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)


@dataclass(frozen=True)
class JoyTimeline:
    """Piecewise-constant scripted joystick input: entry k holds from ``times[k]`` [s] to the next."""

    times: tuple[float, ...]
    states: tuple[JoyState, ...]

    def sample(self, t: float) -> JoyState | None:
        """The state at ``t`` s after the timeline start; None before the first entry."""
        k = bisect.bisect_right(self.times, t) - 1
        return self.states[k] if k >= 0 else None

    @property
    def duration(self) -> float:
        return self.times[-1] if self.times else 0.0


def parse_joy_timeline(entries, n_axes: int, n_buttons: int) -> JoyTimeline:
    """Validate ``[{t, axes, buttons}, ...]`` (t increasing, axes in [-1, 1], buttons 0/1).

    Short ``axes``/``buttons`` lists are padded with zeros to the node's counts.
    """
    if not isinstance(entries, list) or not entries:
        raise TeleopError(f'joy_timeline: expected a non-empty list, got {entries!r}')
    times, states = [], []
    for i, e in enumerate(entries):
        if not isinstance(e, dict) or 't' not in e:
            raise TeleopError(f'joy_timeline[{i}]: expected a mapping with t, got {e!r}')
        t = float(e['t'])
        if times and t <= times[-1]:
            raise TeleopError(f'joy_timeline[{i}].t: {t} is not after {times[-1]}')
        axes = [float(a) for a in e.get('axes', [])]
        buttons = [int(b) for b in e.get('buttons', [])]
        if len(axes) > n_axes or any(not -1.0 <= a <= 1.0 for a in axes):
            raise TeleopError(f'joy_timeline[{i}].axes: {axes} (at most {n_axes} values in [-1, 1])')
        if len(buttons) > n_buttons or any(b not in (0, 1) for b in buttons):
            raise TeleopError(f'joy_timeline[{i}].buttons: {buttons} (at most {n_buttons} values 0/1)')
        times.append(t)
        states.append(JoyState(tuple(axes + [0.0] * (n_axes - len(axes))),
                               tuple(buttons + [0] * (n_buttons - len(buttons)))))
    return JoyTimeline(tuple(times), tuple(states))


def gate_deadman(state: JoyState, deadman_button: int) -> JoyState:
    """Axes zeroed unless the deadman button is held (``deadman_button < 0`` disables the gate)."""
    if deadman_button < 0:
        return state
    held = deadman_button < len(state.buttons) and state.buttons[deadman_button] == 1
    return state if held else replace(state, axes=(0.0,) * len(state.axes))
