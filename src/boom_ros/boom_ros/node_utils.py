"""Node plumbing shared by every boom node: parameter declaration, diagnostics, ``main``.

Every node declares its parameters from its schema (``boom_core/config/schemas/<node>.yaml``,
:mod:`boom_core.config.schema`: type, default, description with units, bounds, read-only, cross
checks) with :func:`declare_parameters`, so that ``ros2 param describe`` tells the user what a value
means and a bad value or combination is refused with the reason before anything changes.
``run_node`` is the Jazzy-style ``main`` body: SIGINT exits 0, a configuration error exits 1 with
one clear message.
"""
from __future__ import annotations

import array
import math
import os
import signal
import sys
import threading
import time
from typing import Any
from collections.abc import Callable, Sequence

import rclpy
from boom_core.config.schema import NodeSchema, ParamError, ParamSpec, load_schema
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


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The ROS descriptor of one schema parameter: the description with unit and bounds
    (:meth:`ParamSpec.summary`), read-only, numeric ranges of scalars.

    Doubles and double arrays are dynamically typed (``rate: 200`` or ``kp: [4, 4, ...]`` in a
    params file is accepted and converted), and so is an array whose default is empty (its type
    cannot be inferred); the schema check refuses every value of another type.
    """
    d = ParameterDescriptor(description=spec.summary(), read_only=spec.read_only,
                            dynamic_typing=spec.element_type == 'double' or (spec.is_array and not spec.default))
    if spec.is_array or spec.type not in ('int', 'double') or (spec.lo is None and spec.hi is None):
        return d
    if spec.type == 'int':
        d.integer_range = [IntegerRange(from_value=int(spec.lo if spec.lo is not None else -2**31),
                                        to_value=int(spec.hi if spec.hi is not None else 2**31 - 1), step=0)]
    else:
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.lo if spec.lo is not None else -math.inf),
                                                     to_value=float(spec.hi if spec.hi is not None else math.inf),
                                                     step=0.0)]
    return d


def _value(value: Any) -> Any:
    """A ROS parameter value as plain Python (arrays as lists)."""
    return list(value) if isinstance(value, (array.array, tuple)) else value


def declare_parameters(node: Node, schema: str | NodeSchema,
                       check: Callable[[dict, dict], str | None] | None = None,
                       on_change: Callable[[dict], None] | None = None) -> dict:
    """Declare every parameter of the node's schema (:mod:`boom_core.config.schema`) on ``node`` and
    return the live ``{name: value}`` (kept equal to the ROS parameters).

    * start: the declared values (schema defaults, params file, ``--ros-args -p``) are checked
      against the schema, each one and the cross checks: an invalid one raises :class:`ConfigError`;
    * every later change (``set_parameters``, the SetParameters service) is checked *before anything
      is applied*, in the on-set callback: the value's own checks (type, size, bounds, choices), the
      schema's cross checks on the resulting set, then ``check(candidate, changed)`` (node rules the
      schema cannot express, e.g. names of the robot's sensors; returns the reason to refuse or
      None). A refusal returns ``successful=False`` with the reason, and neither the ROS parameter
      nor the returned values change;
    * an accepted change is applied after rclpy has set it (post-set callback): the values are
      updated, then ``on_change(changed)`` runs (it must not fail: everything was checked).
    """
    schema = load_schema(schema) if isinstance(schema, str) else schema
    declared = {}
    for spec in schema.params.values():
        try:
            declared[spec.name] = _value(node.declare_parameter(spec.name, spec.default, descriptor(spec)).value)
        except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
            raise ConfigError(f'{spec.name}: {exc}') from None
    try:
        values = schema.resolve(declared, where=node.get_name())
    except ParamError as exc:
        raise ConfigError(str(exc)) from None

    def _changes(params) -> dict:
        return {p.name: _value(p.value) for p in params if p.name in schema.params}

    def _validate(params) -> SetParametersResult:
        changed, reason = schema.check_change(values, _changes(params))
        if reason is None and check is not None and changed:
            reason = check({**values, **changed}, changed)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _apply(params) -> None:
        changed, _ = schema.check_change(values, _changes(params))
        if changed:
            values.update(changed)
            if on_change is not None:
                on_change(changed)

    node.add_on_set_parameters_callback(_validate)
    node.add_post_set_parameters_callback(_apply)
    return values


def payload_from_params(values: dict, model):
    """The :class:`boom_core.robot.model.Payload` of a node's ``payload_mass`` [kg] (negative: the robot
    description's payload) and ``payload_com`` [m] (TCP link frame) values; ConfigError if invalid."""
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


#: Python's GIL switch interval in a node with a :class:`FixedRateLoop` [s]: a thread that holds the GIL
#: (an executor callback) hands it to the waiting loop within this (the default 5 ms is 2.5 periods at 500 Hz)
LOOP_SWITCH_INTERVAL = 0.0005


def set_fifo_priority(priority: int) -> str | None:
    """Put the calling thread under SCHED_FIFO at ``priority`` (1-99; 0: leave it alone).

    Linux schedules threads individually: ``sched_setscheduler(0, ...)`` affects the calling thread
    only, so an executor spinning in another thread keeps normal scheduling. Returns None on success
    (or for 0), else the reason the OS refused (no CAP_SYS_NICE, RLIMIT_RTPRIO, no such policy).
    """
    if priority <= 0:
        return None
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(priority)))
    except (OSError, AttributeError, ValueError) as exc:
        return f'{type(exc).__name__}: {exc}'
    return None


def middleware_threads_fifo(priority: int, exclude: set[int]) -> int:
    """Put this process's threads other than ``exclude`` (native thread ids: the main / executor
    thread, the loop threads) under SCHED_FIFO ``priority``; the number changed.

    These are the middleware's threads (Fast DDS's shared-memory and UDP receive threads, its event
    thread, the EventsExecutor's timer thread): they move a message from the publisher's shared
    memory into the reader's queue, so under another process's load a loop at real-time priority
    would otherwise find its inputs late. They block between events, none of them spins. Threads
    the OS refuses, or that are gone, are skipped.
    """
    changed = 0
    if priority <= 0:
        return 0
    try:
        tids = [int(t) for t in os.listdir('/proc/self/task')]
    except OSError:
        return 0
    for tid in tids:
        if tid in exclude:
            continue
        try:
            if os.sched_getscheduler(tid) != os.SCHED_FIFO:
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
                changed += 1
        except (OSError, AttributeError):
            continue
    return changed


class WakeBudget:
    """A token bucket for a loop's extra (woken) calls: ``burst`` at once, then ``rate`` per second.

    The tokens refill continuously, :math:`n(t) = \\min(b,\\ n(t_0) + r\\,(t - t_0))`, and an extra call
    takes one (b = ``burst``, r = ``rate`` [1/s]); so over any interval of T seconds at most
    :math:`b + r T` extra calls run, however many wakes arrive, while an isolated wake (the bucket
    full) is served at once. Times are ``time.monotonic()`` [s]."""

    def __init__(self, burst: int, rate: float):
        if not (int(burst) >= 1 and rate > 0.0 and math.isfinite(rate)):
            raise ConfigError(f'WakeBudget: burst must be >= 1 and rate finite and > 0, got {burst!r}, {rate!r}')
        self.burst, self.rate = float(int(burst)), float(rate)
        self._tokens = self.burst
        self._t: float | None = None

    def _refill(self, now: float) -> None:
        if self._t is not None and now > self._t:
            self._tokens = min(self.burst, self._tokens + self.rate * (now - self._t))
        if self._t is None or now > self._t:
            self._t = now

    def ready_at(self, now: float) -> float:
        """When the next extra call may run: ``now`` when a token is there, else when it will be."""
        self._refill(now)
        return now if self._tokens >= 1.0 - 1e-9 else now + (1.0 - self._tokens) / self.rate

    def take(self, now: float) -> bool:
        """Take a token for an extra call at ``now``; False (nothing taken) when there is none."""
        if self.ready_at(now) > now:
            return False
        self._tokens = max(0.0, self._tokens - 1.0)
        return True


class FixedRateLoop:
    """Calls ``callback()`` every ``period`` s in its own thread, on absolute deadlines.

    Deadline k is ``t_start + k * period`` (time.monotonic); the thread sleeps until it, so the
    callback's own duration does not stretch the period. A callback that ends after the next deadline
    skips the deadlines already missed (no burst of catch-up calls) and counts an overrun. The thread
    runs at SCHED_FIFO ``rt_priority`` when the OS allows it (``warn`` gets one message when it does
    not); it never spins: between calls it sleeps. ``periods`` keeps the last ``keep`` measured
    periods [s] of the deadline calls (for benchmarks and diagnostics).

    ``wake_budget`` (:class:`WakeBudget`; None: not wakeable): :meth:`wake` (from any thread, e.g.
    an executor callback that queued an input which should not wait for the next deadline) asks for
    one extra call, which runs at once when the budget has a token,
    else when it gets one or at the next deadline, whichever comes first (a deadline call serves a
    pending wake). An extra call calls ``on_wake()`` (default: ``callback``); extra calls do not
    move the deadlines and are counted in ``woken`` (``calls`` counts both kinds).
    """

    def __init__(self, period: float, callback: Callable[[], None], name: str = 'loop',
                 rt_priority: int = 0, warn: Callable[[str], None] | None = None, keep: int = 0,
                 wake_budget: WakeBudget | None = None, on_wake: Callable[[], None] | None = None):
        if not (period > 0.0 and math.isfinite(period)):
            raise ConfigError(f'{name}: period must be finite and > 0, got {period!r} s')
        self.period = float(period)
        self.callback = callback
        self.on_wake = on_wake or callback
        self.name = name
        self.rt_priority = int(rt_priority)
        self.warn = warn
        self.overruns = 0
        self.calls = 0
        self.woken = 0                 # extra calls made for wake()
        self.rt_active = False
        self.keep = int(keep)
        self.periods: list[float] = []
        self.error: BaseException | None = None
        self.wake_budget = wake_budget
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> FixedRateLoop:
        self._thread = threading.Thread(target=self._run, name=self.name, daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout: float = 2.0) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout)

    def wake(self) -> None:
        """Ask for one extra call as soon as the wake budget allows (thread safe, never blocks)."""
        if self.wake_budget is None:
            raise RuntimeError(f'{self.name}: not wakeable (constructed without a wake_budget)')
        self._wake.set()

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    @property
    def native_id(self) -> int | None:
        return self._thread.native_id if self._thread is not None else None

    def _wait(self, delay: float, pending: bool) -> None:
        """Wait up to ``delay`` s: on the wake event when wakeable (a wake already ``pending`` waits
        for its token: plain sleep, however many wakes come meanwhile)."""
        if self.wake_budget is not None and not pending:
            self._wake.wait(delay)
        else:
            time.sleep(delay)

    def _run(self) -> None:
        refused = set_fifo_priority(self.rt_priority)
        self.rt_active = self.rt_priority > 0 and refused is None
        if refused and self.warn is not None:
            self.warn(f'{self.name}: SCHED_FIFO priority {self.rt_priority} refused by the OS ({refused}); '
                      'running with normal scheduling')
        self._loop()

    def _loop(self) -> None:
        period, budget, wake = self.period, self.wake_budget, self._wake
        deadline = time.monotonic() + period
        last = None
        while not self._stop.is_set():
            now = time.monotonic()
            until = deadline
            pending = budget is not None and wake.is_set()
            if pending:
                at = budget.ready_at(now)
                if at <= now:              # an extra call now
                    budget.take(now)
                    wake.clear()
                    if not self._call(self.on_wake):
                        return
                    self.woken += 1
                    continue
                until = min(deadline, at)
            if until > now:
                self._wait(until - now, pending)
                continue
            if budget is not None:
                wake.clear()               # this deadline call serves a pending wake too
            if self.keep:
                if last is not None:
                    self.periods.append(now - last)
                    if len(self.periods) > 2 * self.keep:
                        del self.periods[:-self.keep]
                last = now
            if not self._call(self.callback):
                return
            deadline += period
            late = time.monotonic() - deadline
            if late > 0.0:          # missed one or more deadlines: skip them
                self.overruns += 1
                deadline += period * math.ceil(late / period)

    def _call(self, callback: Callable[[], None]) -> bool:
        """One call of ``callback``; False (and ``error`` set) when it raised."""
        try:
            callback()
        except Exception as exc:  # noqa: BLE001 - reported by run_node, which stops the node
            self.error = exc
            return False
        self.calls += 1
        return True


class LatestInput:
    """The newest message of a topic, taken when asked: no callback, no executor wake-up per message.

    The subscription (raw: serialized bytes) belongs to an input node that no executor spins
    (:func:`input_node`); :meth:`take` takes everything queued since the last call (rclpy's
    ``take_message``, as its executors do) and keeps the newest. A consumer that runs at its own rate
    (a control loop) and only needs the latest sample thus pays neither the executor's dispatch nor
    the decoding of the samples it would overwrite. ``depth`` bounds what queues between two calls.
    """

    def __init__(self, node: Node, msg_type, topic: str, qos: QoSProfile | int = 10):
        self.msg_type = msg_type
        self.topic = topic
        self.sub = node.create_subscription(msg_type, topic, _never_called, qos, raw=True)
        self.taken = 0

    def take(self) -> bytes | None:
        """Serialized bytes of the newest message queued since the last call, or None."""
        newest = None
        with self.sub.handle:
            while (got := self.sub.handle.take_message(self.msg_type, True)) is not None:
                newest = got[0]
                self.taken += 1
        return newest

    def take_all(self) -> list[bytes]:
        """Serialized bytes of every message queued since the last call, oldest first (for a topic
        whose messages are changes, not states: e.g. /obstacles, applied in order)."""
        out = []
        with self.sub.handle:
            while (got := self.sub.handle.take_message(self.msg_type, True)) is not None:
                out.append(got[0])
        self.taken += len(out)
        return out


def _never_called(_msg) -> None:  # pragma: no cover - input nodes are never spun
    raise AssertionError('an input node must not be spun')


def input_node(node: Node) -> Node:
    """A hidden companion node (``_<name>_inputs``, same context and namespace) for :class:`LatestInput`
    subscriptions; never added to an executor. Destroyed with ``node`` by :func:`run_node`."""
    import rclpy
    companion = rclpy.create_node(f'_{node.get_name()}_inputs', namespace=node.get_namespace(),
                                  context=node.context, enable_rosout=False, start_parameter_services=False)
    node._input_nodes = [*getattr(node, '_input_nodes', []), companion]
    return companion


def security_refusal(environ=None) -> str | None:
    """Why no node may start in this environment, or None.

    ``ROS_SECURITY_ENABLE=true`` asks for SROS2 (authenticated, encrypted DDS); the Fast DDS of the
    PyPI wheels is built without its security plugins, so a participant could only run unsecured.
    With ``ROS_SECURITY_STRATEGY=Enforce`` that must not happen: every node and tool refuses to start
    (one sentence, exit 1) instead of running open. Permissive (or unset) strategy: rcl's own rule
    (run unsecured when no keystore matches) applies."""
    env = os.environ if environ is None else environ
    if env.get('ROS_SECURITY_ENABLE', '').strip().lower() != 'true':
        return None
    if env.get('ROS_SECURITY_STRATEGY', '').strip() != 'Enforce':
        return None
    return ('ROS_SECURITY_ENABLE=true with ROS_SECURITY_STRATEGY=Enforce, but DDS Security is compiled '
            'out of this Fast DDS (the PyPI wheels): refusing to start rather than run unsecured; '
            'unset ROS_SECURITY_ENABLE or use a ROS 2 install built with security')


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """Jazzy ``main`` body: init, build the node, spin, shut down; returns the exit code.

    SIGINT and SIGTERM set a stop flag (rclpy's own handler is disabled so
    that the node can still publish in ``on_shutdown()``, e.g. a zero joystick
    command or a hold), the loop ends and the process exits 0. A
    :class:`ConfigError` at construction prints one line and exits 1. The
    spin uses ``EventsExecutor.spin_once`` with a finite timeout (an infinite
    one busy-spins with these wheels).

    A node may own :class:`FixedRateLoop` s in ``node.loops`` (its control loop): they are started once
    the node is in the executor and stopped before ``on_shutdown()``; a loop whose callback raised
    ends the node with exit code 1 (the exception is printed). The executor thread keeps normal
    scheduling whatever the loops' priority; when the loops run at SCHED_FIFO, the middleware's
    threads get one priority below them (:func:`middleware_threads_fifo`).
    """
    from rclpy.signals import SignalHandlerOptions
    refusal = security_refusal()
    if refusal:
        print(f'[ERROR] {refusal}', file=sys.stderr, flush=True)
        return 1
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
        loops = list(getattr(node, 'loops', ()))
        if loops:
            sys.setswitchinterval(LOOP_SWITCH_INTERVAL)
        for loop in loops:
            loop.start()
        rt = [lp for lp in loops if lp.rt_priority > 0]
        next_rt = time.monotonic() + 0.5        # once the loops run (they set their own priority)
        while not stop and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
            if rt and time.monotonic() >= next_rt:
                # the middleware's threads one below the loops (re-checked: threads come and go)
                next_rt = time.monotonic() + 5.0
                exclude = {threading.main_thread().native_id} | {lp.native_id for lp in rt}
                if all(lp.rt_active for lp in rt):
                    middleware_threads_fifo(min(lp.rt_priority for lp in rt) - 1, exclude)
            failed = [lp for lp in loops if lp.error is not None]
            if failed:
                import traceback
                for lp in failed:
                    traceback.print_exception(lp.error, file=sys.stderr)
                code = 1
                break
    except ConfigError as exc:
        print(f'[ERROR] configuration: {exc}', file=sys.stderr, flush=True)
        code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for loop in getattr(node, 'loops', ()):
            loop.stop()
        if node is not None:
            on_exit = getattr(node, 'on_shutdown', None)
            if callable(on_exit) and rclpy.ok():
                on_exit()
            for companion in getattr(node, '_input_nodes', ()):
                companion.destroy_node()
            node.destroy_node()
        rclpy.try_shutdown()
    return code
