"""Node plumbing shared by every boom node: parameter tables, diagnostics, ``main``.

Every node declares its parameters from one table of :class:`Param` rows
(type, default, description with units, bounds, read-only) so that
``ros2 param describe`` tells the user what a value means and a bad value is
refused with the reason. ``run_node`` is the Jazzy-style ``main`` body:
SIGINT exits 0, a configuration error exits 1 with one clear message.
"""
from __future__ import annotations

import math
import signal
import sys
from dataclasses import dataclass
from typing import Any
from collections.abc import Callable, Sequence

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

#: "latched" of docs/interfaces.md: reliable, transient local, depth 1 (a late subscriber gets the
#: last message); every latched publisher and subscriber of the stack uses it
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class ConfigError(ValueError):
    """A node's configuration (parameters, files) is invalid; the node exits 1."""


@dataclass(frozen=True)
class Param:
    """One row of a node's parameter table.

    ``lo``/``hi`` bound numbers (inclusive); ``choices`` restricts strings.
    """

    name: str
    default: Any
    description: str
    units: str = ''
    lo: float | None = None
    hi: float | None = None
    read_only: bool = False
    choices: tuple[str, ...] = ()

    def descriptor(self) -> ParameterDescriptor:
        """The ROS descriptor, with units in the description and numeric bounds."""
        text = self.description + (f' [{self.units}]' if self.units else '')
        if self.choices:
            text += ' (one of: ' + ', '.join(self.choices) + ')'
        # float parameters accept integers too ("rate: 200" in a params file);
        # the bounds are then enforced by check() rather than by rclpy
        d = ParameterDescriptor(description=text, read_only=self.read_only,
                                dynamic_typing=isinstance(self.default, float))
        if isinstance(self.default, bool):
            return d
        if isinstance(self.default, int) and (self.lo is not None or self.hi is not None):
            d.integer_range = [IntegerRange(from_value=int(self.lo if self.lo is not None else -2**31),
                                            to_value=int(self.hi if self.hi is not None else 2**31 - 1),
                                            step=0)]
        elif isinstance(self.default, float) and (self.lo is not None or self.hi is not None):
            d.floating_point_range = [FloatingPointRange(
                from_value=float(self.lo if self.lo is not None else -math.inf),
                to_value=float(self.hi if self.hi is not None else math.inf), step=0.0)]
        return d

    def check(self, value: Any) -> str | None:
        """Return the reason ``value`` is refused, or None when it is valid."""
        if isinstance(self.default, bool):
            return None if isinstance(value, bool) else f'{self.name}: expected a bool, got {value!r}'
        if isinstance(self.default, (int, float)):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                return f'{self.name}: expected a number, got {value!r}'
            if not math.isfinite(float(value)):
                return f'{self.name}: must be finite, got {value!r}'
            if self.lo is not None and value < self.lo:
                return f'{self.name}: {value!r} is below the minimum {self.lo!r} {self.units}'.rstrip()
            if self.hi is not None and value > self.hi:
                return f'{self.name}: {value!r} is above the maximum {self.hi!r} {self.units}'.rstrip()
        if self.choices and value not in self.choices:
            return f'{self.name}: {value!r} is not one of {list(self.choices)}'
        return None


def declare_parameters(node: Node, table: Sequence[Param],
                       on_change: Callable[[dict], None] | None = None) -> dict:
    """Declare every row of ``table`` on ``node`` and return ``{name: value}``.

    Values given at start-up (params file, ``--ros-args -p``) are checked too:
    an invalid one raises :class:`ConfigError`. Later ``set_parameters`` calls
    are refused with the reason; accepted changes are passed to ``on_change``.
    """
    rows = {p.name: p for p in table}
    values = {}
    for p in table:
        try:
            value = node.declare_parameter(p.name, p.default, p.descriptor()).value
        except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
            raise ConfigError(f'{p.name}: {exc}') from None
        if isinstance(p.default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        reason = p.check(value)
        if reason:
            raise ConfigError(reason)
        values[p.name] = value

    def _callback(params) -> SetParametersResult:
        changed = {}
        for prm in params:
            row = rows.get(prm.name)
            if row is None:
                continue
            reason = row.check(prm.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            changed[prm.name] = float(prm.value) if isinstance(row.default, float) else prm.value
        values.update(changed)
        if on_change and changed:
            on_change(changed)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(_callback)
    return values


def payload_params(what: str) -> tuple[Param, ...]:
    """``payload_mass`` [kg] (negative: the robot description's payload) and ``payload_com`` [m] (TCP
    link frame) parameter rows; ``what`` says whose payload (the drive's truth, the controller's estimate)."""
    return (Param('payload_mass', -1.0, f'{what}; negative: the robot description\'s', 'kg', lo=-1.0, hi=5000.0),
            Param('payload_com', [0.35, 0.0, 0.0], f'{what}: centre of mass in the TCP link frame (3 values)', 'm'))


def payload_from_params(values: dict, model):
    """The :class:`boom_core.robot.model.Payload` of the :func:`payload_params` values; ConfigError if invalid."""
    from boom_core.robot.model import ModelError, Payload
    if values['payload_mass'] < 0.0:
        return model.payload
    try:
        return Payload(float(values['payload_mass']), [float(v) for v in values['payload_com']])
    except (ModelError, TypeError, ValueError) as exc:
        raise ConfigError(str(exc)) from exc


LEVELS = {'OK': DiagnosticStatus.OK, 'WARN': DiagnosticStatus.WARN,
          'ERROR': DiagnosticStatus.ERROR, 'STALE': DiagnosticStatus.STALE}


def diagnostic_array(node: Node, level: str, message: str, values: dict | None = None,
                     hardware_id: str = 'boom') -> DiagnosticArray:
    """A one-status ``DiagnosticArray`` named after the node; ``level`` in LEVELS."""
    status = DiagnosticStatus(level=LEVELS[level], name=node.get_fully_qualified_name(),
                              message=message, hardware_id=hardware_id)
    status.values = [KeyValue(key=str(k), value=str(v)) for k, v in (values or {}).items()]
    arr = DiagnosticArray(status=[status])
    arr.header.stamp = node.get_clock().now().to_msg()
    return arr


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """Jazzy ``main`` body: init, build the node, spin, shut down; returns the exit code.

    SIGINT and SIGTERM set a stop flag (rclpy's own handler is disabled so
    that the node can still publish in ``on_shutdown()``, e.g. a zero joystick
    command or a hold), the loop ends and the process exits 0. A
    :class:`ConfigError` at construction prints one line and exits 1. The
    spin uses ``EventsExecutor.spin_once`` with a finite timeout (an infinite
    one busy-spins with these wheels).
    """
    from rclpy.signals import SignalHandlerOptions
    rclpy.init(args=args if args is not None else sys.argv,
               signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    node = None
    code = 0
    try:
        node = factory()
        try:
            from rclpy.experimental import EventsExecutor
            executor = EventsExecutor()
        except ImportError:  # pragma: no cover - older rclpy
            executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(node)
        while not stop and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except ConfigError as exc:
        print(f'[ERROR] configuration: {exc}', file=sys.stderr, flush=True)
        code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            on_exit = getattr(node, 'on_shutdown', None)
            if callable(on_exit) and rclpy.ok():
                on_exit()
            node.destroy_node()
        rclpy.try_shutdown()
    return code
