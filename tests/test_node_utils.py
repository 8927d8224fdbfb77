"""boom_ros.node_utils.declare_parameters: a schema's parameters declared on a node, checked at start
and refused before anything changes on a later set (in-process node; the node processes are tested
through the SetParameters service in tests/test_parameters.py)."""
import math

import numpy as np
import pytest
import rclpy
from boom_core.config.schema import parse_schema
from boom_ros.node_utils import ConfigError, declare_parameters
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

SCHEMA = parse_schema({
    'utils_test': {
        'rate': {'type': 'double', 'default_value': 100.0, 'unit': 'Hz', 'description': 'loop rate',
                 'validation': {'bounds<>': [1.0, 1000.0]}},
        'count': {'type': 'int', 'default_value': 3, 'description': 'how many', 'validation': {'bounds<>': [1, 10]}},
        'mode': {'type': 'string', 'default_value': 'fast', 'description': 'mode',
                 'validation': {'one_of<>': [['fast', 'slow']]}},
        'flag': {'type': 'bool', 'default_value': False, 'description': 'a switch'},
        'gains': {'type': 'double_array', 'default_value': [1.0, 2.0], 'description': 'two gains',
                  'validation': {'fixed_size<>': [2], 'element_bounds<>': [0.0, 5.0]}},
        'low': {'type': 'double', 'default_value': 0.2, 'unit': 'm', 'description': 'lower distance'},
        'high': {'type': 'double', 'default_value': 1.0, 'unit': 'm', 'description': 'upper distance'},
        'fixed': {'type': 'int', 'default_value': 7, 'description': 'set at start only', 'read_only': True},
    },
    'cross_checks': [{'rule': 'low < high', 'description': 'low lies below high'}],
})
DEFAULTS = SCHEMA.defaults()


@pytest.fixture
def make_node():
    ctx = Context()
    nodes = []

    def factory(*overrides):
        args = ['--ros-args'] + [x for o in overrides for x in ('-p', o)]
        rclpy.init(context=ctx, args=args) if not ctx.ok() else None
        node = Node('utils_test', context=ctx, cli_args=args)
        nodes.append(node)
        return node

    yield factory
    for n in nodes:
        n.destroy_node()
    if ctx.ok():
        rclpy.shutdown(context=ctx)


def _ros(node, name):
    value = node.get_parameter(name).value
    return list(value) if not isinstance(value, (int, float, str, bool)) else value


def test_the_schema_defaults_are_declared_with_units_and_bounds_in_the_descriptor(make_node):
    node = make_node()
    values = declare_parameters(node, SCHEMA)
    assert values == DEFAULTS
    assert {name: _ros(node, name) for name in DEFAULTS} == DEFAULTS
    desc = node.describe_parameter('rate')
    assert '[Hz]' in desc.description and 'in [1.0, 1000.0]' in desc.description
    assert desc.floating_point_range[0].from_value == 1.0 and desc.floating_point_range[0].to_value == 1000.0
    assert node.describe_parameter('fixed').read_only


@pytest.mark.parametrize('override, words', [
    ('rate:=5000.0', ['rate', '5000']),
    ('count:=0', ['count']),
    ('mode:=medium', ['mode', 'medium']),
    ('rate:=.nan', ['rate']),
    ('gains:=[1.0,2.0,3.0]', ['gains', '2 values']),
    ('low:=2.0', ['low', 'high']),          # the cross check at start
])
def test_a_bad_startup_value_is_a_config_error_naming_the_parameter(make_node, override, words):
    node = make_node(override)
    with pytest.raises(ConfigError) as err:
        declare_parameters(node, SCHEMA)
    for w in words:
        assert w in str(err.value)


def test_an_integer_given_for_a_double_is_accepted_as_a_float(make_node):
    node = make_node('rate:=200', 'gains:=[1,3]')
    values = declare_parameters(node, SCHEMA)
    assert values['rate'] == 200.0 and isinstance(values['rate'], float)
    assert values['gains'] == [1.0, 3.0]


def test_a_refused_change_leaves_the_ros_parameter_and_the_values_unchanged(make_node):
    node = make_node()
    seen = []
    values = declare_parameters(node, SCHEMA, on_change=seen.append)
    for name, value, words in (('mode', 'medium', ['medium']), ('rate', math.inf, ['rate']),
                               ('gains', [1.0, 9.0], ['gains[1]', '9.0']), ('low', 1.5, ['low', 'high']),
                               ('count', 2.5, [])):
        result = node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful and all(w in result.reason for w in words), result.reason
        assert values[name] == DEFAULTS[name] and _ros(node, name) == DEFAULTS[name]
    assert seen == []


def test_an_accepted_change_is_applied_after_it_is_set_and_cross_checks_see_it(make_node):
    node = make_node()
    seen = []
    values = declare_parameters(node, SCHEMA, on_change=seen.append)
    good = node.set_parameters([Parameter('high', value=3.0)])[0]
    assert good.successful and values['high'] == 3.0 and _ros(node, 'high') == 3.0 and seen == [{'high': 3.0}]
    # low = 2.0 is valid only because high was raised first; then lowering high below it is refused
    assert node.set_parameters([Parameter('low', value=2.0)])[0].successful
    bad = node.set_parameters([Parameter('high', value=1.5)])[0]
    assert not bad.successful and 'low' in bad.reason
    assert (values['low'], values['high']) == (2.0, 3.0) == (_ros(node, 'low'), _ros(node, 'high'))
    assert seen == [{'high': 3.0}, {'low': 2.0}]


def test_the_node_check_runs_before_anything_is_applied(make_node):
    node = make_node()
    calls = []

    def check(candidate, changed):
        calls.append((dict(changed), candidate['count']))
        return 'count 4 is unlucky' if changed.get('count') == 4 else None

    values = declare_parameters(node, SCHEMA, check=check)
    refused = node.set_parameters([Parameter('count', value=4)])[0]
    assert not refused.successful and refused.reason == 'count 4 is unlucky'
    assert values['count'] == 3 and _ros(node, 'count') == 3
    assert node.set_parameters([Parameter('count', value=5)])[0].successful and values['count'] == 5
    assert calls == [({'count': 4}, 4), ({'count': 5}, 5)]


def test_a_read_only_parameter_is_refused_by_rclpy(make_node):
    node = make_node()
    values = declare_parameters(node, SCHEMA)
    result = node.set_parameters([Parameter('fixed', value=8)])[0]
    assert not result.successful and values['fixed'] == 7 and _ros(node, 'fixed') == 7


def test_fixed_rate_loop_keeps_its_period_skips_missed_deadlines_and_reports_a_refused_priority(monkeypatch):
    import os
    import time

    from boom_ros.node_utils import FixedRateLoop

    calls = []
    loop = FixedRateLoop(0.01, lambda: calls.append(time.monotonic()), keep=100).start()
    time.sleep(0.5)
    loop.stop()
    assert 20 <= len(calls) <= 55                       # ~50 on a quiet machine; never a burst
    slow = FixedRateLoop(0.01, lambda: time.sleep(0.025)).start()
    time.sleep(0.3)
    slow.stop()
    assert slow.overruns >= 5 and slow.calls <= 14     # one call per ~3 periods, no catch-up burst

    def refuse(*_a):
        raise PermissionError(1, 'Operation not permitted')
    monkeypatch.setattr(os, 'sched_setscheduler', refuse)
    warnings = []
    rt = FixedRateLoop(0.01, lambda: None, rt_priority=50, warn=warnings.append).start()
    time.sleep(0.05)
    rt.stop()
    assert len(warnings) == 1 and 'SCHED_FIFO priority 50 refused' in warnings[0] and not rt.rt_active
    assert rt.calls >= 2                                # still runs, with normal scheduling
    boom = FixedRateLoop(0.01, lambda: 1 / 0).start()
    time.sleep(0.05)
    assert isinstance(boom.error, ZeroDivisionError) and not boom.running


def test_wake_budget_serves_the_burst_at_once_then_the_rate_and_never_more():
    """Token bucket: ``burst`` takes at once, then one per 1/rate; over T seconds of wakes every
    millisecond at most burst + rate * T succeed and at least that minus two (the budget is used),
    spaced 1/rate apart after the burst; a long pause refills to the burst, not beyond."""
    from boom_ros.node_utils import WakeBudget
    b = WakeBudget(3, 20.0)
    assert [b.take(0.0) for _ in range(4)] == [True, True, True, False]
    assert b.ready_at(0.0) == pytest.approx(0.05)
    assert not b.take(0.049) and b.take(0.0501)
    b = WakeBudget(5, 20.0)
    times = [k * 1e-3 for k in range(10_000)]              # 10 s of wakes at 1 kHz
    ok = [t for t in times if b.take(t)]
    assert len(ok) <= 5 + 20.0 * 10.0
    assert len(ok) >= 5 + 20.0 * 10.0 - 2                  # the budget is used, not wasted
    gaps = np.diff(ok[5:])
    assert gaps.min() >= 0.05 - 1.5e-3                      # after the burst: the rate, to the tick
    b.take(20.0)                                            # a long pause refills to the burst, not beyond
    assert sum(b.take(20.0) for _ in range(10)) == 4
    for burst, rate in ((0, 1.0), (1, 0.0), (1, math.inf), (1, -1.0)):
        with pytest.raises(ConfigError):
            WakeBudget(burst, rate)


def test_a_woken_loop_calls_on_wake_within_its_budget_between_unmoved_deadlines():
    """Period 5 s: two wakes from another thread run on_wake at once (budget 2), the third waits for
    its token (rate 1/s: >= 0.9 s later, never earlier); the woken calls bring no deadline call
    forward (none before 5 s); unwakeable loops refuse wake()."""
    import time

    from boom_ros.node_utils import FixedRateLoop, WakeBudget
    woken, periodic = [], []
    loop = FixedRateLoop(5.0, lambda: periodic.append(time.monotonic()), wake_budget=WakeBudget(2, 1.0),
                         on_wake=lambda: woken.append(time.monotonic())).start()
    try:
        t0 = time.monotonic()
        for _ in range(3):
            loop.wake()
            time.sleep(0.05)
        end = time.monotonic() + 4.0
        while len(woken) < 3 and time.monotonic() < end:
            time.sleep(0.01)
    finally:
        loop.stop()
    assert len(woken) == 3 and loop.woken == 3, woken
    assert woken[2] - t0 >= 0.9 and woken[1] - t0 < 1.0, [w - t0 for w in woken]
    assert not periodic or periodic[0] - t0 >= 4.9
    with pytest.raises(RuntimeError, match='not wakeable'):
        FixedRateLoop(0.01, lambda: None).wake()


def test_enforced_security_is_refused_with_one_sentence():
    """DDS Security is compiled out of the wheels' Fast DDS: Enforce must refuse, not run open."""
    from boom_ros.node_utils import security_refusal
    assert security_refusal({}) is None
    assert security_refusal({'ROS_SECURITY_ENABLE': 'false', 'ROS_SECURITY_STRATEGY': 'Enforce'}) is None
    assert security_refusal({'ROS_SECURITY_ENABLE': 'true', 'ROS_SECURITY_STRATEGY': 'Permissive'}) is None
    why = security_refusal({'ROS_SECURITY_ENABLE': 'true', 'ROS_SECURITY_STRATEGY': 'Enforce'})
    assert 'DDS Security is compiled out' in why and '\n' not in why


def test_a_node_under_enforced_security_exits_1_with_one_line(tmp_path):
    """run_node refuses before rclpy.init (which would fail with an RCLError traceback)."""
    import os
    import subprocess
    import sys
    code = ('import sys\nfrom boom_ros.node_utils import run_node\n'
            'sys.exit(run_node(lambda: (_ for _ in ()).throw(AssertionError("built")), []))\n')
    env = {**os.environ, 'ROS_SECURITY_ENABLE': 'true', 'ROS_SECURITY_STRATEGY': 'Enforce'}
    p = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True, timeout=60)
    assert p.returncode == 1
    lines = [ln for ln in (p.stdout + p.stderr).splitlines() if ln.strip()]
    assert len(lines) == 1 and 'refusing to start' in lines[0], lines
