"""Parameter tables: bounds and types are enforced at start-up and on every later change."""
import math

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

from boom_ros.node_utils import ConfigError, Param, declare_parameters

TABLE = (
    Param('rate', 100.0, 'loop rate', 'Hz', lo=1.0, hi=1000.0),
    Param('count', 3, 'how many', lo=1, hi=10),
    Param('mode', 'fast', 'mode', choices=('fast', 'slow')),
    Param('flag', False, 'a switch'),
)


@pytest.fixture
def make_node():
    ctx = Context()
    nodes = []

    def factory(*overrides):
        args = ['--ros-args'] + [x for o in overrides for x in ('-p', o)]
        rclpy.init(context=ctx, args=args) if not ctx.ok() else None
        node = Node(f'utils_test_{len(nodes)}', context=ctx, cli_args=args)
        nodes.append(node)
        return node

    yield factory
    for n in nodes:
        n.destroy_node()
    if ctx.ok():
        rclpy.shutdown(context=ctx)


def test_defaults_are_declared_with_units_in_the_description(make_node):
    node = make_node()
    values = declare_parameters(node, TABLE)
    assert values == {'rate': 100.0, 'count': 3, 'mode': 'fast', 'flag': False}
    desc = node.describe_parameter('rate')
    assert '[Hz]' in desc.description
    assert desc.floating_point_range[0].from_value == 1.0 and desc.floating_point_range[0].to_value == 1000.0


@pytest.mark.parametrize('override, words', [
    ('rate:=5000.0', ['rate']),
    ('count:=0', ['count']),
    ('mode:=medium', ['mode', 'medium']),
    ('rate:=.nan', ['rate']),
])
def test_bad_startup_value_is_a_config_error_naming_the_parameter(make_node, override, words):
    node = make_node(override)
    with pytest.raises(ConfigError) as err:
        declare_parameters(node, TABLE)
    for w in words:
        assert w in str(err.value)


def test_integer_given_for_a_float_parameter_is_accepted(make_node):
    node = make_node('rate:=200')
    assert declare_parameters(node, TABLE)['rate'] == 200.0


def test_later_changes_are_checked_and_reported(make_node):
    node = make_node()
    seen = {}
    values = declare_parameters(node, TABLE, on_change=seen.update)
    bad = node.set_parameters([Parameter('mode', value='medium')])[0]
    assert not bad.successful and 'medium' in bad.reason
    good = node.set_parameters([Parameter('rate', value=250.0)])[0]
    assert good.successful and values['rate'] == 250.0 and seen == {'rate': 250.0}
    out_of_range = node.set_parameters([Parameter('rate', value=math.inf)])[0]
    assert not out_of_range.successful and values['rate'] == 250.0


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
