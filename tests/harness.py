"""Process-level ROS test harness in the style of launch_testing.

Use from a test module::

    from harness import NodeProcess, TestNode, launch_nodes, ros_node  # noqa: F401

* :class:`NodeProcess` runs ``sys.executable -m <pkg>.<module> --ros-args ...``
  with PYTHONUNBUFFERED=1 and the environment tests/conftest.py prepared
  (per-run ROS_DOMAIN_ID, LOCALHOST discovery, PYTHONPATH = working tree),
  captures stdout/stderr into one buffer (``wait_for_output``) and stops with
  SIGINT -> SIGTERM (5 s) -> SIGKILL, returning the exit code; segments in
  /dev/shm of a SIGKILLed process are removed.
* :class:`TestNode` is the test-side node: its own rclpy ``Context`` and a
  spin thread joined by :meth:`TestNode.close`. Waiting is done by polling
  graph state / collected messages with short ``Event.wait`` calls, never by
  sleeping a fixed time.
* fixtures ``launch_nodes`` (a :class:`NodeGroup`: call it to start a
  process; at teardown everything is stopped and every exit code is asserted
  to be in the process's ``expected_returncodes``, default ``(0,)``),
  ``launch_nodes_module`` (same, module scope) and ``ros_node`` (a TestNode),
  ``ros_node_module``.
"""
from __future__ import annotations

import itertools
import os
import re
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, Self

import pytest
import yaml
from boom_tools.process import StopResult, kill_process, stop_process

DEFAULT_TIMEOUT = 30.0   # s: waits end as soon as their condition holds; long for a loaded machine
_POLL = 0.02  # s, Event.wait period while polling graph state
_names = itertools.count()


def _param_value(value: Any) -> str:
    """``-p name:=value`` text: YAML flow style, so strings, numbers and lists keep their types."""
    text = yaml.safe_dump(value, default_flow_style=True, width=1 << 30).strip()
    return text.removesuffix('...').strip()


def ros_args(name: str | None = None, params: dict | None = None,
             params_file: str | os.PathLike | None = None,
             remaps: dict | None = None, extra: Sequence[str] = ()) -> list[str]:
    """``--ros-args`` tail: ``-r __node:=name``, ``--params-file``, ``-p k:=v``, ``-r a:=b``."""
    args = ['--ros-args']
    if name:
        args += ['-r', f'__node:={name}']
    if params_file:
        args += ['--params-file', str(params_file)]
    for k, v in (params or {}).items():
        args += ['-p', f'{k}:={_param_value(v)}']
    for a, b in (remaps or {}).items():
        args += ['-r', f'{a}:={b}']
    return args + list(extra)


#: every NodeProcess started in this test session (stop_leftovers() ends the ones still running)
_STARTED: list[NodeProcess] = []


def stop_leftovers() -> list[str]:
    """Stop (SIGINT -> SIGTERM -> SIGKILL) every started process still running; their names.

    Run after each test (tests/conftest.py) so that a test failing before its own cleanup
    leaves no node, launch or recorder behind for the following tests.
    """
    left = [p for p in _STARTED if p.running]
    for p in left:
        p.stop(sigterm_timeout=2.0, sigkill_timeout=2.0)
    _STARTED[:] = [p for p in _STARTED if p.running]
    return [p.name for p in left]


class NodeProcess:
    """One node (or any command) as a child process with captured output.

    ``NodeProcess('boom_teleop.joy_node', name='joy', params={'rate': 50.0})``
    runs ``python -m boom_teleop.joy_node --ros-args -r __node:=joy -p rate:=50.0``.
    Pass ``cmd=[...]`` instead of a module for an arbitrary command line.
    """

    def __init__(self, module: str | None = None, *, cmd: Sequence[str] | None = None,
                 name: str | None = None, params: dict | None = None,
                 params_file: str | os.PathLike | None = None, remaps: dict | None = None,
                 args: Sequence[str] = (), extra_ros_args: Sequence[str] = (),
                 env: dict | None = None, cwd: str | os.PathLike | None = None,
                 expected_returncodes: Iterable[int] = (0,)):
        if (module is None) == (cmd is None):
            raise ValueError('NodeProcess: give exactly one of module or cmd')
        if cmd is None:
            cmd = [sys.executable, '-m', module, *args,
                   *ros_args(name, params, params_file, remaps, extra_ros_args)]
        self.cmd = list(cmd)
        self.name = name or (module.rsplit('.', 1)[-1] if module else os.path.basename(cmd[0]))
        self.env = {**os.environ, 'PYTHONUNBUFFERED': '1', **(env or {})}
        self.cwd = cwd
        self.expected_returncodes = tuple(expected_returncodes)
        self.proc: subprocess.Popen | None = None
        self.stop_result: StopResult | None = None
        self._chunks: list[str] = []
        self._streams: dict[str, list[str]] = {'stdout': [], 'stderr': []}
        self._cond = threading.Condition()
        self._readers: list[threading.Thread] = []

    # -- life cycle -------------------------------------------------------
    def start(self) -> NodeProcess:
        """Spawn the process (own session, so a terminal Ctrl-C does not reach it)."""
        self.proc = subprocess.Popen(self.cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     stdin=subprocess.DEVNULL, env=self.env, cwd=self.cwd,
                                     start_new_session=True)
        _STARTED.append(self)
        for stream_name in ('stdout', 'stderr'):
            t = threading.Thread(target=self._pump, args=(stream_name,),
                                 name=f'{self.name}-{stream_name}', daemon=True)
            t.start()
            self._readers.append(t)
        return self

    def _pump(self, stream_name: str) -> None:
        stream = getattr(self.proc, stream_name)
        for raw in iter(stream.readline, b''):
            text = raw.decode('utf-8', errors='replace')
            with self._cond:
                self._chunks.append(text)
                self._streams[stream_name].append(text)
                self._cond.notify_all()
        stream.close()
        with self._cond:
            self._cond.notify_all()

    @property
    def pid(self) -> int:
        return self.proc.pid

    @property
    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    @property
    def returncode(self) -> int | None:
        return None if self.proc is None else self.proc.poll()

    def stop(self, sigterm_timeout: float = 5.0, sigkill_timeout: float = 5.0) -> int:
        """SIGINT, SIGTERM after ``sigterm_timeout`` s, SIGKILL after ``sigkill_timeout`` s; the exit code."""
        if self.stop_result is None:
            self.stop_result = stop_process(self.proc, sigterm_timeout, sigkill_timeout)
            self._join_readers()
        return self.stop_result.returncode

    def kill(self) -> int:
        """SIGKILL now (cleaning its shared memory); the exit code (-9)."""
        if self.stop_result is None:
            self.stop_result = kill_process(self.proc)
            self._join_readers()
        return self.stop_result.returncode

    def wait_for_exit(self, timeout: float = DEFAULT_TIMEOUT) -> int:
        """Wait until the process exits by itself; its exit code (AssertionError on timeout)."""
        try:
            code = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f'{self.name} still running after {timeout} s\n'
                                 f'{self.tail()}') from None
        self._join_readers()
        if self.stop_result is None:
            self.stop_result = StopResult(code, 'none')
        return code

    def _join_readers(self) -> None:
        for t in self._readers:
            t.join(timeout=5.0)

    # -- output -----------------------------------------------------------
    @property
    def output(self) -> str:
        """stdout and stderr so far, interleaved line by line in arrival order."""
        with self._cond:
            return ''.join(self._chunks)

    def stream(self, which: str) -> str:
        """Only ``'stdout'`` or only ``'stderr'``."""
        with self._cond:
            return ''.join(self._streams[which])

    def tail(self, n: int = 30) -> str:
        return ''.join(self.output.splitlines(keepends=True)[-n:])

    def wait_for_output(self, pattern: str | re.Pattern, timeout: float = DEFAULT_TIMEOUT,
                        start: int = 0) -> re.Match:
        """First match of ``pattern`` in the output (from character ``start``).

        Raises AssertionError with the output tail when it does not appear
        within ``timeout`` s or the process exits first.
        """
        rx = re.compile(pattern, re.MULTILINE) if isinstance(pattern, str) else pattern
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                m = rx.search(''.join(self._chunks), start)
                if m:
                    return m
                done = self.proc.poll() is not None and not any(t.is_alive() for t in self._readers)
                left = deadline - time.monotonic()
                if done or left <= 0:
                    why = f'exited with {self.proc.returncode}' if done else f'not within {timeout} s'
                    raise AssertionError(f'{self.name}: {rx.pattern!r} {why}; output:\n{self.tail()}')
                self._cond.wait(min(left, 0.2))

    def __repr__(self) -> str:
        return f'NodeProcess({self.name!r}, pid={self.proc.pid if self.proc else None})'


class NodeGroup:
    """Processes started for one test (or module); callable like ``NodeProcess(...)``."""

    def __init__(self):
        self.processes: list[NodeProcess] = []

    def __call__(self, module: str | None = None, **kwargs) -> NodeProcess:
        proc = NodeProcess(module, **kwargs).start()
        self.processes.append(proc)
        return proc

    def shutdown(self) -> dict[str, int]:
        """Stop every process (reverse start order); ``{name: exit code}``."""
        return {p.name: p.stop() for p in reversed(self.processes)}

    def assert_exit_codes(self) -> None:
        """Every exit code is one of the process's ``expected_returncodes`` (launch_testing's assertExitCodes)."""
        bad = [f'{p.name}: exit code {p.returncode} not in {p.expected_returncodes}\n{p.tail()}'
               for p in self.processes if p.returncode not in p.expected_returncodes]
        assert not bad, '\n'.join(bad)


@dataclass
class Received:
    """A message and when the test node received it (``time.monotonic()`` s, wall ns)."""

    msg: Any
    t: float
    wall_ns: int


@dataclass
class Collector:
    """Messages of one subscription, appended by the spin thread."""

    topic: str
    items: list[Received] = field(default_factory=list)
    cond: threading.Condition = field(default_factory=threading.Condition)

    def _on_msg(self, msg) -> None:
        with self.cond:
            self.items.append(Received(msg, time.monotonic(), time.time_ns()))
            self.cond.notify_all()

    def wait(self, until: int | Callable[[list[Received]], bool] = 1,
             timeout: float = DEFAULT_TIMEOUT) -> list[Received]:
        """Wait until ``until`` messages arrived (or ``until(items)`` is true); a copy of the items."""
        pred = until if callable(until) else (lambda items, n=until: len(items) >= n)
        deadline = time.monotonic() + timeout
        with self.cond:
            while not pred(self.items):
                left = deadline - time.monotonic()
                if left <= 0:
                    raise AssertionError(f'{self.topic}: condition not met within {timeout} s '
                                         f'({len(self.items)} messages received)')
                self.cond.wait(min(left, 0.2))
            return list(self.items)


class TestNode:
    """Test-side rclpy node in a private Context, spun by a thread joined at :meth:`close`."""

    __test__ = False  # not a pytest test class

    def __init__(self, name: str | None = None):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name or f'harness_{os.getpid()}_{next(_names)}',
                                      context=self.context)
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._publishers: dict[str, Any] = {}
        self._clients: dict[str, Any] = {}
        self._thread = threading.Thread(target=self._spin, name='harness-spin', daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            self._executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        """Stop and join the spin thread, destroy the node, shut the context down."""
        self._stop.set()
        self._thread.join(timeout=5.0)
        self._executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.context.try_shutdown()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- graph ------------------------------------------------------------
    def _poll(self, what: str, probe: Callable[[], Any], ok: Callable[[Any], bool],
              timeout: float) -> Any:
        deadline = time.monotonic() + timeout
        while True:
            value = probe()
            if ok(value):
                return value
            if time.monotonic() >= deadline:
                raise AssertionError(f'{what}: not within {timeout} s (last: {value!r})')
            self._stop.wait(_POLL)

    def wait_for_publishers(self, topic: str, n: int = 1, timeout: float = DEFAULT_TIMEOUT) -> int:
        """Wait until ``topic`` has at least ``n`` publishers; the count."""
        return self._poll(f'{n} publisher(s) on {topic}', lambda: self.node.count_publishers(topic),
                          lambda c: c >= n, timeout)

    def wait_for_subscribers(self, topic: str, n: int = 1, timeout: float = DEFAULT_TIMEOUT) -> int:
        """Wait until ``topic`` has at least ``n`` subscribers; the count."""
        return self._poll(f'{n} subscriber(s) on {topic}', lambda: self.node.count_subscribers(topic),
                          lambda c: c >= n, timeout)

    def wait_for_nodes(self, names: Iterable[str], timeout: float = DEFAULT_TIMEOUT) -> set[str]:
        """Wait until every node name (without namespace) is in the graph; the names seen."""
        want = set(names)
        return self._poll(f'nodes {sorted(want)}', lambda: set(self.node.get_node_names()),
                          lambda seen: want <= seen, timeout)

    def topic_qos(self, topic: str):
        """A subscription profile compatible with the publishers currently on ``topic``."""
        from boom_tools.qos import adapted_subscription_qos
        offered = [i.qos_profile for i in self.node.get_publishers_info_by_topic(topic)]
        return adapted_subscription_qos(offered)

    # -- messages ---------------------------------------------------------
    def subscribe(self, topic: str, msg_type, qos=None) -> Collector:
        """Start collecting ``topic`` in the background; ``qos=None`` adapts to its publishers."""
        col = Collector(topic)
        with self._lock:
            self.node.create_subscription(msg_type, topic, col._on_msg,
                                          qos if qos is not None else self.topic_qos(topic))
        return col

    def collect(self, topic: str, msg_type, until: int | Callable[[list[Received]], bool] = 1,
                timeout: float = DEFAULT_TIMEOUT, qos=None) -> list[Received]:
        """Subscribe and wait for ``until`` messages (or predicate over the list); the messages."""
        return self.subscribe(topic, msg_type, qos).wait(until, timeout)

    def publisher(self, topic: str, msg_type, qos=10):
        """The test node's (cached) publisher for ``topic``."""
        with self._lock:
            if topic not in self._publishers:
                self._publishers[topic] = self.node.create_publisher(msg_type, topic, qos)
            return self._publishers[topic]

    def publish(self, topic: str, msg, qos=10, wait_for_subscribers: int = 0,
                timeout: float = DEFAULT_TIMEOUT) -> None:
        """Publish ``msg`` on ``topic``, first waiting for ``wait_for_subscribers`` matches."""
        pub = self.publisher(topic, type(msg), qos)
        if wait_for_subscribers:
            self._poll(f'{wait_for_subscribers} matched subscription(s) on {topic}',
                       pub.get_subscription_count, lambda c: c >= wait_for_subscribers, timeout)
        pub.publish(msg)

    # -- parameters (what ``ros2 param`` does, through the node's parameter services) ----
    def _call(self, srv_type, service: str, request, timeout: float):
        with self._lock:
            client = self._clients.get(service)
            if client is None:
                client = self._clients[service] = self.node.create_client(srv_type, service)
        if not client.wait_for_service(timeout_sec=timeout):
            raise AssertionError(f'{service}: no service within {timeout} s')
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(timeout):
            raise AssertionError(f'{service}: no response within {timeout} s')
        return future.result()

    def set_parameters(self, target: str, values: dict, timeout: float = DEFAULT_TIMEOUT) -> list:
        """SetParameters on node ``target`` (e.g. '/boom_planner'), one result per value, in order."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        request = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg()
                                                    for k, v in values.items()])
        return list(self._call(SetParameters, f'{target}/set_parameters', request, timeout).results)

    def get_parameters(self, target: str, names: Iterable[str], timeout: float = DEFAULT_TIMEOUT) -> dict:
        """GetParameters on node ``target``: ``{name: value}`` (plain Python, arrays as lists)."""
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python
        names = list(names)
        reply = self._call(GetParameters, f'{target}/get_parameters', GetParameters.Request(names=names), timeout)
        out = {}
        for name, value in zip(names, reply.values):
            v = parameter_value_to_python(value)
            out[name] = list(v) if not isinstance(v, (bool, int, float, str, type(None))) else v
        return out

    def list_parameters(self, target: str, timeout: float = DEFAULT_TIMEOUT) -> list[str]:
        """ListParameters on node ``target``: every declared name."""
        from rcl_interfaces.srv import ListParameters
        reply = self._call(ListParameters, f'{target}/list_parameters', ListParameters.Request(), timeout)
        return list(reply.result.names)

    def describe_parameters(self, target: str, names: Iterable[str], timeout: float = DEFAULT_TIMEOUT) -> dict:
        """DescribeParameters on node ``target``: ``{name: ParameterDescriptor}``."""
        from rcl_interfaces.srv import DescribeParameters
        names = list(names)
        reply = self._call(DescribeParameters, f'{target}/describe_parameters',
                           DescribeParameters.Request(names=names), timeout)
        return dict(zip(names, reply.descriptors))


@pytest.fixture
def launch_nodes():
    """Start processes with ``launch_nodes(module, **NodeProcess kwargs)``; all stopped and exit codes asserted at teardown."""
    group = NodeGroup()
    yield group
    group.shutdown()
    group.assert_exit_codes()


@pytest.fixture(scope='module')
def launch_nodes_module():
    """Module-scoped :func:`launch_nodes`."""
    group = NodeGroup()
    yield group
    group.shutdown()
    group.assert_exit_codes()


@pytest.fixture
def ros_node():
    """A :class:`TestNode` for one test."""
    node = TestNode()
    yield node
    node.close()


@pytest.fixture(scope='module')
def ros_node_module():
    """Module-scoped :class:`TestNode`."""
    node = TestNode()
    yield node
    node.close()
