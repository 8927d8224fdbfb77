"""Teleop: js_event decoding, keyboard map, deadman, timelines; /joy and /obstacles from a scripted scenario.

Timing tolerance of the node tests: a value change is seen within
``TOL`` = 60 ms + one publish period of its scheduled time (2 shared cores,
receive-time stamps on the test side).
"""
import json
import pathlib
import re
import struct

import pytest
from boom_core.world.obstacles import ObstacleError
from boom_teleop.joystick import (
    JS_EVENT_AXIS,
    JS_EVENT_BUTTON,
    JS_EVENT_INIT,
    JoyState,
    TeleopError,
    apply_js_event,
    apply_key,
    decode_js_events,
    gate_deadman,
    parse_joy_timeline,
)
from boom_core.world.scenario import ScenarioError, parse_timeline
from boom_teleop.obstacle_edit import apply_command, parse_command_text
from boom_teleop.obstacle_node import load_scenario
from harness import launch_nodes, ros_node  # noqa: F401
from sensor_msgs.msg import Joy
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray

SCENARIO = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'scenarios' / 'teleop_demo.yaml'
TOL = 0.06


def test_js_events_decode_from_the_8_byte_kernel_layout_and_scale_axes():
    raw = b''.join(struct.pack('<IhBB', t, v, ty, n) for t, v, ty, n in
                   [(10, 32767, JS_EVENT_AXIS | JS_EVENT_INIT, 1), (11, 1, JS_EVENT_BUTTON, 3),
                    (12, -16384, JS_EVENT_AXIS, 0)])
    events = decode_js_events(raw + b'\x01\x02')  # trailing partial event ignored
    assert events == [(10, 32767, 0x82, 1), (11, 1, 1, 3), (12, -16384, 2, 0)]
    state = JoyState.zero(2, 2)
    for ev in events:
        state = apply_js_event(state, ev)
    assert state.axes == (-16384 / 32767, 1.0) and state.buttons == (0, 0, 0, 1)


def test_keys_set_axes_and_space_toggles_the_deadman_button():
    s = apply_key(JoyState.zero(6, 8), 'w', 4)
    assert s.axes[1] == 1.0 and s.buttons[4] == 0
    s = apply_key(s, ' ', 4)
    assert s.buttons[4] == 1
    assert apply_key(s, ' ', 4).buttons[4] == 0
    assert apply_key(s, 'x', 4) == s


def test_deadman_zeroes_axes_unless_held_and_can_be_disabled():
    s = JoyState((0.3, -0.2), (0, 0, 0, 0, 0))
    assert gate_deadman(s, 4).axes == (0.0, 0.0)
    held = JoyState((0.3, -0.2), (0, 0, 0, 0, 1))
    assert gate_deadman(held, 4) == held
    assert gate_deadman(s, -1) == s


def test_joy_timeline_holds_each_entry_until_the_next_and_rejects_bad_entries():
    tl = parse_joy_timeline([{'t': 0.0, 'axes': [0.1]}, {'t': 1.0, 'axes': [0.2], 'buttons': [1]}], 2, 2)
    assert tl.sample(-0.1) is None
    assert tl.sample(0.99).axes == (0.1, 0.0) and tl.sample(1.0).buttons == (1, 0)
    for bad, field in (([{'t': 1.0}, {'t': 0.5}], r'\[1\]\.t'), ([{'t': 0, 'axes': [2.0]}], 'axes'),
                       ([{'t': 0, 'buttons': [3]}], 'buttons'), ([], 'non-empty')):
        with pytest.raises(TeleopError, match=field):
            parse_joy_timeline(bad, 2, 2)


def test_obstacle_commands_move_add_remove_and_clear_without_mutating_the_input():
    obstacles, timeline = load_scenario(str(SCENARIO))
    assert obstacles.ids == (1, 2, 3) and [ev.t for ev in timeline] == [1.0, 1.6, 2.2]
    moved = apply_command(obstacles, {'op': 'move', 'id': 1, 'position': [0, 0, 1]})
    assert list(moved.get(1).pose.position) == [0, 0, 1]
    assert list(obstacles.get(1).pose.position) == [6.0, 2.0, 3.0]
    added = apply_command(moved, parse_command_text('{op: add, id: 9, type: sphere, position: [1, 2, 3], radius: 0.1}')[0])
    assert added.get(9).radius == 0.1
    assert 2 not in apply_command(added, {'op': 'remove', 'id': 2})
    assert len(apply_command(added, {'op': 'clear'})) == 0
    with pytest.raises(ObstacleError, match='not in the obstacle set'):
        apply_command(obstacles, {'op': 'remove', 'id': 42})
    with pytest.raises(ObstacleError, match='op in'):
        parse_command_text(json.dumps({'op': 'explode', 'id': 1}))
    assert [ev.action for ev in timeline if ev.t <= 1.7] == ['move', 'add']
    with pytest.raises(ScenarioError, match=r'obstacle_timeline\[1\]\.t'):
        parse_timeline([{'t': 2.0, 'op': 'clear'}, {'t': -1.0, 'op': 'clear'}])


def _t0(proc) -> float:
    return int(proc.wait_for_output(r't0_wall_ns=(\d+)').group(1)) / 1e9


@pytest.mark.graph
def test_scripted_joy_timeline_is_published_at_its_times_gated_by_deadman_and_zeroed_on_exit(
        launch_nodes, ros_node):  # noqa: F811
    rate = 50.0
    joy = launch_nodes('boom_teleop.joy_node', name='joy_teleop',
                       params={'source': 'timeline', 'timeline_file': str(SCENARIO), 'rate': rate,
                               'wait_for_subscribers': 1})
    col = ros_node.subscribe('/joy', Joy, qos=50)
    t0 = _t0(joy)
    got = col.wait(lambda items: items and items[-1].wall_ns / 1e9 - t0 > 1.8, timeout=10.0)
    expected = parse_joy_timeline([
        {'t': 0.0, 'axes': [0.0, 0.0, 0.0], 'buttons': [0, 0, 0, 0, 1]},
        {'t': 0.5, 'axes': [0.5, 0.0, -0.25], 'buttons': [0, 0, 0, 0, 1]},
        {'t': 1.0, 'axes': [0.0, 0.0, 0.0], 'buttons': [0, 0, 0, 0, 0]},  # deadman released
        {'t': 1.5, 'axes': [0.0, 0.0, 0.0], 'buttons': [0, 0, 0, 0, 1]}], 6, 8)
    tol = TOL + 1.0 / rate
    checked = 0
    for r in got:
        t = r.wall_ns / 1e9 - t0
        if any(abs(t - tb) < tol for tb in expected.times[1:]) or t < 0:
            continue  # too close to a scheduled change to tell which side it is on
        want = expected.sample(t)
        assert list(r.msg.axes) == pytest.approx(want.axes) and tuple(r.msg.buttons) == want.buttons, t
        checked += 1
    assert checked >= 0.6 * 1.8 * rate
    n_before = len(col.items)
    assert joy.stop() == 0

    def zeroed(items):    # every message from t > 1.5 s holds the deadman (button 4): only the exit's is all zero
        return len(items) > n_before and set(items[-1].msg.axes) == {0.0} and set(items[-1].msg.buttons) == {0}
    # (on a loaded machine messages published before the exit may still arrive after n_before was taken:
    # wait for the exit's message instead of taking the next one that comes)
    try:
        col.wait(zeroed, timeout=5.0)
    except AssertionError as exc:
        raise AssertionError(f'no all-zero /joy after the node exited (last: {col.items[-1].msg}): {exc}') from None


def _ids(arr: MarkerArray) -> list[int]:
    return sorted(m.id for m in arr.markers if m.action == Marker.ADD)


@pytest.mark.graph
def test_obstacle_timeline_and_live_commands_change_the_latched_marker_array(
        launch_nodes, ros_node):  # noqa: F811
    obs = launch_nodes('boom_teleop.obstacle_node', name='obstacle_publisher',
                       params={'scenario_file': str(SCENARIO), 'wait_for_subscribers': 1, 'rate': 2.0})
    ros_node.wait_for_publishers('/obstacles')
    col = ros_node.subscribe('/obstacles', MarkerArray)  # adapts to transient-local
    t0 = _t0(obs)
    first = col.wait(1)[0].msg
    assert _ids(first) == [1, 2, 3]
    sphere = next(m for m in first.markers if m.id == 1)
    assert sphere.type == Marker.SPHERE and sphere.scale.x == pytest.approx(1.0)  # diameter
    plane = next(m for m in first.markers if m.id == 3)
    assert plane.ns == 'plane' and plane.type == Marker.CUBE
    assert plane.pose.position.z + plane.scale.z / 2 == pytest.approx(0.0)  # top face = the plane

    def first_time(pred):
        items = col.wait(lambda items: any(pred(r.msg) for r in items), timeout=10.0)
        return next(r.wall_ns / 1e9 - t0 for r in items if pred(r.msg))

    def position(arr, i):
        return next((m.pose.position for m in arr.markers if m.id == i and m.action == Marker.ADD), None)

    t_move = first_time(lambda a: position(a, 1) is not None and position(a, 1).y == pytest.approx(1.0))
    t_add = first_time(lambda a: 4 in _ids(a))
    t_remove = first_time(lambda a: 2 not in _ids(a) and 4 in _ids(a))
    for seen, scheduled in ((t_move, 1.0), (t_add, 1.6), (t_remove, 2.2)):
        assert scheduled - 0.005 <= seen <= scheduled + TOL + 0.01, (seen, scheduled)

    ros_node.publish('/obstacle_publisher/command', String(data='{"op": "explode"}'), wait_for_subscribers=1)
    obs.wait_for_output(r'~/command refused')
    ros_node.publish('/obstacle_publisher/command',
                     String(data=json.dumps({'op': 'add', 'id': 9, 'type': 'sphere',
                                             'position': [1, 2, 3], 'radius': 0.25})))
    final = first_time(lambda a: 9 in _ids(a))
    assert final > 2.2 and re.search('add 9', obs.output)
