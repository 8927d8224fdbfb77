"""The live graph a fault runs against, and the fault's own ROS node (loss relays, foreign publishers).

:class:`GraphRun` runs ``boom launch`` (the shipped launch file, changed only as the fault needs:
nodes made respawnable, topics remapped onto a relay, extra parameters) in its own ROS domain,
records it to MCAP, knows each node's current pid from the launcher's output and when the task is
finished (:class:`boom_tools.demo.Monitor`). :class:`FaultNode` is a node in a private context of
the runner: :meth:`FaultNode.relay` forwards a topic with loss injected, publishers send foreign
messages.
"""
from __future__ import annotations

import os
import pathlib
import random
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable

import yaml

#: ``[launch] started NAME (pid N)`` / ``[launch] respawned (start K) NAME (pid N)``
_STARTED = re.compile(r'\[launch\] (?:started|respawned \(start \d+\)) (\S+) \(pid (\d+)\)')


def launch_variant(src: pathlib.Path, dst: pathlib.Path, respawn: tuple[str, ...] = (),
                   remaps: dict | None = None, params: dict | None = None) -> pathlib.Path:
    """A copy of the launch file ``src`` at ``dst`` where the nodes (exec_name) in ``respawn`` are
    respawned after 1 s instead of ending the graph, ``remaps[label]`` = [(from, to)] are added and
    ``params[label]`` = {name: value} appended to the node's parameters."""
    doc = yaml.safe_load(src.read_text(encoding='utf-8'))
    remaps, params = remaps or {}, params or {}
    labels = set()
    for entry in doc['launch']:
        node = entry.get('node')
        if node is None:
            continue
        label = node.get('exec_name', node.get('exec'))
        labels.add(label)
        if label in respawn:
            node.pop('on_exit', None)
            node['respawn'] = 'true'
            node['respawn_delay'] = 1.0
        if label in remaps:
            node['remap'] = [*node.get('remap', []), *({'from': a, 'to': b} for a, b in remaps[label])]
        if label in params:
            node['param'] = [*node.get('param', []), *({'name': k, 'value': v} for k, v in params[label].items())]
    unknown = (set(respawn) | set(remaps) | set(params)) - labels
    if unknown:
        raise ValueError(f'launch file {src}: no node(s) {sorted(unknown)}')
    dst.write_text(yaml.safe_dump(doc, sort_keys=False), encoding='utf-8')
    return dst


class GraphRun:
    """``boom launch --scenario S`` of a launch variant in domain ``domain``, recorded to ``bag``."""

    def __init__(self, name: str, out_dir: pathlib.Path, domain: int, scenario_name: str = 'paper',
                 respawn: tuple[str, ...] = (), remaps: dict | None = None, params: dict | None = None,
                 duration: float = 150.0, exclude: tuple[str, ...] = ()):
        from boom_tools.launcher import default_launch_file
        self.name, self.scenario, self.domain, self.duration = name, scenario_name, domain, duration
        self.out_dir = out_dir
        out_dir.mkdir(parents=True, exist_ok=True)
        self.bag = out_dir / f'{name}.mcap'
        self.log_path = out_dir / f'{name}.log'
        self.launch_file = launch_variant(default_launch_file(), out_dir / f'{name}.launch.yaml',
                                          respawn, remaps, params)
        self.exclude = exclude
        self.stop_requested: float | None = None
        self.pids: dict[str, list[int]] = {}     # label -> pids in start order
        self.proc: subprocess.Popen | None = None
        self.monitor = None
        self.killed = False          # the launcher had to be killed (stop)
        self._lines: list[str] = []

    def start(self) -> GraphRun:
        os.environ['ROS_DOMAIN_ID'] = str(self.domain)      # the runner's own nodes join it too
        if self.bag.exists():
            self.bag.unlink()
        cmd = [sys.executable, '-m', 'boom_tools.cli', 'launch', '--launch-file', str(self.launch_file),
               '--scenario', self.scenario, '--duration', f'{self.duration}', '-o', str(self.bag)]
        if self.exclude:
            cmd += ['--exclude', ','.join(self.exclude)]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True)
        threading.Thread(target=self._read, daemon=True).start()
        from boom_core.robot.model import load_model
        from boom_core.simulation.lockstep import goal_pose
        from boom_core.world.scenario import load_scenario

        from boom_tools.demo import Monitor
        model = load_model()
        scenario = load_scenario(self.scenario, model)
        self.monitor = Monitor(model, scenario, goal_pose(model, scenario)[0])
        return self

    def _read(self) -> None:
        with open(self.log_path, 'w', encoding='utf-8') as log:
            for raw in iter(self.proc.stdout.readline, b''):
                line = raw.decode('utf-8', errors='replace')
                log.write(line)
                log.flush()
                self._lines.append(line)
                m = _STARTED.search(line)
                if m:
                    self.pids.setdefault(m.group(1), []).append(int(m.group(2)))

    def output(self) -> str:
        return ''.join(self._lines)

    def pid(self, label: str) -> int:
        return self.pids[label][-1]

    def starts(self, label: str) -> int:
        return len(self.pids.get(label, ()))

    def wait(self, condition: Callable[[], bool], timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if condition():
                return True
            if self.proc.poll() is not None:
                return False
            time.sleep(0.02)
        return False

    def wait_motion(self, timeout: float = 60.0) -> bool:
        """Wait until the controller tracks a trajectory (status OK)."""
        return self.wait(lambda: self.monitor.status['controller'] == 'OK', timeout)

    def wait_finished(self, timeout: float) -> bool:
        """Wait until the task is finished (:meth:`boom_tools.demo.Monitor.task_finished`)."""
        from boom_tools.demo import SETTLE
        return self.wait(lambda: self.monitor.task_finished(SETTLE), timeout)

    def stop(self) -> int:
        """SIGINT to the launcher (it stops the nodes and finishes the recording); its exit code.
        ``stop_requested``: the time [s since the epoch] of the request (the judged run ends there)."""
        if self.stop_requested is None:
            self.stop_requested = time.time()
        if self.monitor is not None:
            self.monitor.close()
            self.monitor = None
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=120)
            except subprocess.TimeoutExpired:      # the recording is then cut: judge.load salvages it
                self.killed = True
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
                with open(self.log_path, 'a', encoding='utf-8') as log:
                    log.write('[faults] the launcher did not stop within 120 s of SIGINT: SIGKILL\n')
        time.sleep(0.2)
        return self.proc.returncode


class Window:
    """Loss in a time window: ``drop()`` is True between ``start(duration)`` and its end."""

    def __init__(self):
        self.t0 = self.t1 = -1.0

    def start(self, duration: float) -> float:
        self.t0 = time.time()
        self.t1 = self.t0 + duration
        return self.t0

    def __call__(self) -> bool:
        return self.t0 <= time.time() < self.t1


class Random:
    """Random loss: ``drop()`` is True with probability ``p`` (seeded)."""

    def __init__(self, p: float, seed: int):
        self.p = p
        self.rng = random.Random(seed)

    def __call__(self) -> bool:
        return self.rng.random() < self.p


class FaultNode:
    """The fault's ROS node, in its own context and executor thread (the runner's process).

    ``fifo_priority`` > 0: the executor thread runs under SCHED_FIFO at it where the OS allows (its
    callbacks are relays standing in for the transport between two nodes, which run at the graph's
    real-time priority: at normal priority a busy machine delayed the controller's relayed commands
    past the drive's 100 ms timeout). The executor waits with a timeout, it never busy-spins."""

    def __init__(self, name: str = 'fault_injector', fifo_priority: int = 0):
        import rclpy
        from rclpy.context import Context
        from rclpy.experimental import EventsExecutor
        self.ctx = Context()
        rclpy.init(context=self.ctx, args=[], signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.ctx, enable_rosout=False)
        self.executor = EventsExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.counts: dict[str, list[int]] = {}   # relay name -> [passed, dropped]
        self._stop = threading.Event()
        self.fifo_priority = fifo_priority
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        from boom_ros.node_utils import set_fifo_priority
        refused = set_fifo_priority(self.fifo_priority)
        if refused:
            print(f'[faults] relay thread at normal priority: {refused}', flush=True)
        while not self._stop.is_set() and self.ctx.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def relay(self, msg_type, src: str, dst: str, drop: Callable[[], bool], qos=10) -> None:
        """Forward ``src`` to ``dst`` (serialized, unchanged) except when ``drop()``."""
        pub = self.node.create_publisher(msg_type, dst, qos)
        count = self.counts.setdefault(dst, [0, 0])

        def forward(data: bytes) -> None:
            if drop():
                count[1] += 1
            else:
                count[0] += 1
                pub.publish(data)
        self.node.create_subscription(msg_type, src, forward, qos, raw=True)

    def latest(self, msg_type, topic: str, qos=10) -> dict:
        """``holder['msg']`` is the newest message of ``topic``."""
        holder: dict = {}
        self.node.create_subscription(msg_type, topic, lambda m: holder.__setitem__('msg', m), qos)
        return holder

    def publisher(self, msg_type, topic: str, qos=10):
        return self.node.create_publisher(msg_type, topic, qos)

    def close(self) -> None:
        import rclpy
        self._stop.set()
        self.thread.join(timeout=2.0)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)
