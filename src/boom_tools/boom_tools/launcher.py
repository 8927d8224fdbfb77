"""``boom launch``: start the node graph as OS processes, prefix their output, stop them together.

Semantics of ros2 launch: every node is its own process; when a node marked
``required`` exits (by itself), or on SIGINT/SIGTERM of the launcher, or
after ``duration`` s, every node gets SIGINT, then SIGTERM after
``sigterm_timeout`` s, then SIGKILL after ``sigkill_timeout`` s (shared
memory of killed nodes is cleaned up). The exit code is 0 only if every node
exited with 0 and no node died with a non-zero code before the shutdown.
"""
from __future__ import annotations

import datetime
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import yaml

from boom_tools.process import (
    mapped_shm_segments,
    remove_shm_segments,
    resolve_executable,
    stop_process,
)
from boom_tools.topics import TopicSpec, parse_topic


class LaunchConfigError(ValueError):
    """Invalid launch file; the message names the entry and field."""


@dataclass(frozen=True)
class NodeSpec:
    """One entry of config/launch.yaml."""

    name: str
    package: str
    executable: str
    params: tuple[str, ...] = ()  # params files (relative to the config dir)
    required: bool = True
    scenario_param: str = ''  # parameter receiving the scenario file path
    ros_args: tuple[str, ...] = ()
    publishes: tuple[TopicSpec, ...] = ()  # topics the recorder subscribes to before the node starts


@dataclass(frozen=True)
class LaunchConfig:
    nodes: tuple[NodeSpec, ...]
    config_dir: pathlib.Path
    default_scenario: str = ''
    record_topics: tuple[str, ...] = ()  # empty = all


def default_config_dir() -> pathlib.Path:
    """The repository's config/ (working tree) or ``<share>/boom_tools/config`` when installed."""
    env = os.environ.get('BOOM_CONFIG_DIR')
    if env:
        return pathlib.Path(env)
    here = pathlib.Path(__file__).resolve()
    for parent in here.parents:
        if (parent / 'config' / 'launch.yaml').is_file():
            return parent / 'config'
    cwd = pathlib.Path.cwd() / 'config'
    if (cwd / 'launch.yaml').is_file():
        return cwd
    try:
        from ament_index_python.packages import get_package_share_directory
        return pathlib.Path(get_package_share_directory('boom_tools')) / 'config'
    except Exception:  # noqa: BLE001 - not installed
        return cwd


def load_launch_config(path: str | os.PathLike | None = None) -> LaunchConfig:
    """Parse and validate a launch file (default ``<config>/launch.yaml``)."""
    path = pathlib.Path(path) if path else default_config_dir() / 'launch.yaml'
    try:
        doc = yaml.safe_load(path.read_text(encoding='utf-8')) or {}
    except OSError as exc:
        raise LaunchConfigError(f'launch file {str(path)!r}: {exc}') from exc
    entries = doc.get('nodes')
    if not isinstance(entries, list) or not entries:
        raise LaunchConfigError(f'{path}: nodes: expected a non-empty list, got {entries!r}')
    nodes, names = [], set()
    for i, e in enumerate(entries):
        if not isinstance(e, dict):
            raise LaunchConfigError(f'{path}: nodes[{i}]: expected a mapping, got {e!r}')
        for key in ('name', 'package', 'executable'):
            if not isinstance(e.get(key), str) or not e[key]:
                raise LaunchConfigError(f'{path}: nodes[{i}].{key}: expected a string, got {e.get(key)!r}')
        if e['name'] in names:
            raise LaunchConfigError(f'{path}: nodes[{i}].name: duplicate {e["name"]!r}')
        names.add(e['name'])
        params = e.get('params') or []
        params = [params] if isinstance(params, str) else list(params)
        publishes = []
        for text in e.get('publishes') or ():
            try:
                name, spec = parse_topic(text)
            except ValueError as exc:
                raise LaunchConfigError(f'{path}: nodes[{i}].publishes: {exc}') from exc
            if spec is None:
                raise LaunchConfigError(f'{path}: nodes[{i}].publishes: {name!r}: expected NAME:TYPE[:QOS]')
            publishes.append(spec)
        nodes.append(NodeSpec(e['name'], e['package'], e['executable'], tuple(params),
                              bool(e.get('required', True)), str(e.get('scenario_param') or ''),
                              tuple(str(a) for a in e.get('ros_args') or ()), tuple(publishes)))
    rec = doc.get('record') or {}
    topics = rec.get('topics', 'all')
    return LaunchConfig(tuple(nodes), path.parent, str(doc.get('default_scenario') or ''),
                        () if topics in ('all', None) else tuple(topics))


def select_nodes(nodes: Sequence[NodeSpec], only: Sequence[str] = (),
                 exclude: Sequence[str] = ()) -> list[NodeSpec]:
    """Nodes named in ``only`` (all when empty) minus ``exclude``; unknown names raise."""
    known = {n.name for n in nodes}
    unknown = (set(only) | set(exclude)) - known
    if unknown:
        raise LaunchConfigError(f'unknown node name(s) {sorted(unknown)}; known: {sorted(known)}')
    return [n for n in nodes if (not only or n.name in only) and n.name not in exclude]


def scenario_path(config_dir: pathlib.Path, scenario: str) -> pathlib.Path:
    """``<config>/scenarios/<scenario>.yaml`` (or ``scenario`` itself if it is a file path)."""
    p = pathlib.Path(scenario)
    if p.suffix in ('.yaml', '.yml') and p.is_file():
        return p.resolve()
    p = config_dir / 'scenarios' / f'{scenario}.yaml'
    if not p.is_file():
        raise LaunchConfigError(f'scenario {scenario!r}: no file {p}')
    return p


def node_command(spec: NodeSpec, config_dir: pathlib.Path, scenario_file: pathlib.Path | None) -> list[str]:
    """Executable (ament index or working tree) plus ``--ros-args`` with params files and scenario."""
    cmd = resolve_executable(spec.package, spec.executable)
    ros = []
    for pf in spec.params:
        path = config_dir / pf
        if path.is_file():
            ros += ['--params-file', str(path)]
        else:
            print(f'[launch] {spec.name}: params file {path} missing, using defaults', file=sys.stderr)
    if spec.scenario_param and scenario_file is not None:
        ros += ['-p', f'{spec.scenario_param}:={scenario_file}']
    ros += list(spec.ros_args)
    return cmd + (['--ros-args', *ros] if ros else [])


@dataclass
class Child:
    spec: NodeSpec
    proc: subprocess.Popen
    readers: list = field(default_factory=list)
    premature: bool = False  # exited before the shutdown began
    segments: set = field(default_factory=set)  # Fast DDS shm it maps (refreshed periodically)


class Launcher:
    """Run a set of nodes until a required one exits, a signal, or ``duration`` s."""

    def __init__(self, nodes: Sequence[NodeSpec], config_dir: pathlib.Path,
                 scenario_file: pathlib.Path | None = None, duration: float | None = None,
                 sigterm_timeout: float = 5.0, sigkill_timeout: float = 5.0, out=None):
        self.nodes = list(nodes)
        self.config_dir = config_dir
        self.scenario_file = scenario_file
        self.duration = duration
        self.sigterm_timeout = sigterm_timeout
        self.sigkill_timeout = sigkill_timeout
        self.out = out or sys.stdout
        self.children: list[Child] = []
        self.shutdown_event = threading.Event()
        self.reason = ''
        self._print_lock = threading.Lock()

    def log(self, text: str) -> None:
        with self._print_lock:
            print(f'[launch] {text}', file=self.out, flush=True)

    def request_shutdown(self, reason: str) -> None:
        if not self.shutdown_event.is_set():
            self.reason = reason
            self.shutdown_event.set()

    def _pump(self, name: str, stream) -> None:
        width = max(len(n.name) for n in self.nodes)
        for raw in iter(stream.readline, b''):
            line = raw.decode('utf-8', errors='replace').rstrip('\n')
            with self._print_lock:
                print(f'[{name:<{width}}] {line}', file=self.out, flush=True)
        stream.close()

    def start(self) -> None:
        env = {**os.environ, 'PYTHONUNBUFFERED': '1'}
        cmds = [node_command(s, self.config_dir, self.scenario_file) for s in self.nodes]  # fail before any start
        for spec, cmd in zip(self.nodes, cmds):
            proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, env=env, start_new_session=True)
            child = Child(spec, proc)
            t = threading.Thread(target=self._pump, args=(spec.name, proc.stdout), daemon=True)
            t.start()
            child.readers.append(t)
            self.children.append(child)
            self.log(f'started {spec.name} (pid {proc.pid}): {" ".join(cmd)}')

    def monitor(self) -> None:
        """Block until a shutdown is requested (signal, required node exit, duration)."""
        t_end = time.monotonic() + self.duration if self.duration else None
        reported = set()
        next_scan = time.monotonic() + 2.0
        while not self.shutdown_event.wait(0.1):
            # remember the shm segments of each node (for nodes killed from outside): every
            # poll until its data segment (not only port segments) is mapped, then every 2 s
            rescan = time.monotonic() >= next_scan
            for c in self.children:
                seen = any('_port' not in s for s in c.segments)  # its own data segment is mapped
                if c.proc.poll() is None and (rescan or not seen):
                    c.segments = mapped_shm_segments(c.proc.pid) or c.segments
                    if not seen and any('_port' not in s for s in c.segments):
                        self.log(f'{c.spec.name}: tracking {len(c.segments)} shared-memory segments')
            if rescan:
                next_scan = time.monotonic() + 2.0
            for c in self.children:
                code = c.proc.poll()
                if code is None or c.spec.name in reported:
                    continue
                reported.add(c.spec.name)
                c.premature = True
                self.log(f'{c.spec.name} exited with code {code}')
                if code < 0 and c.segments:
                    removed = remove_shm_segments(c.segments, c.proc.pid)
                    self.log(f'{c.spec.name}: removed {len(removed)} stale shared-memory files')
                if c.spec.required:
                    self.request_shutdown(f'required node {c.spec.name} exited ({code})')
            if t_end is not None and time.monotonic() >= t_end:
                self.request_shutdown(f'duration {self.duration} s reached')

    def stop_all(self) -> dict[str, int]:
        """SIGINT -> SIGTERM -> SIGKILL escalation on every node in parallel; ``{name: exit code}``."""
        self.log(f'shutting down: {self.reason or "requested"}')
        results = {}

        def stop(c: Child) -> None:
            r = stop_process(c.proc, self.sigterm_timeout, self.sigkill_timeout)
            results[c.spec.name] = r.returncode
            if r.escalation in ('SIGTERM', 'SIGKILL'):
                self.log(f'{c.spec.name} needed {r.escalation}')
        threads = [threading.Thread(target=stop, args=(c,)) for c in self.children]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        for c in self.children:
            for t in c.readers:
                t.join(timeout=2.0)
        return results

    def exit_code(self, codes: dict[str, int]) -> int:
        bad = {n: c for n, c in codes.items() if c != 0}
        for n, c in bad.items():
            self.log(f'{n} exit code {c}')
        return 0 if not bad else 1


def default_bag_path(scenario: str) -> pathlib.Path:
    """``bags/<scenario>_<YYYYmmdd_HHMMSS>.mcap`` next to config/ (the repository's bags/)."""
    stamp = datetime.datetime.now().strftime('%Y%m%d_%H%M%S')
    root = default_config_dir().parent
    return root / 'bags' / f'{scenario or "graph"}_{stamp}.mcap'


def launch(scenario: str | None = None, only: Sequence[str] = (), exclude: Sequence[str] = (),
           duration: float | None = None, record: bool = True, bag: str | None = None,
           launch_file: str | None = None, sigterm_timeout: float = 5.0) -> int:
    """The ``boom launch`` command; exit code."""
    cfg = load_launch_config(launch_file)
    scenario = scenario if scenario is not None else cfg.default_scenario
    scen_file = scenario_path(cfg.config_dir, scenario) if scenario else None
    nodes = select_nodes(cfg.nodes, only, exclude)
    launcher = Launcher(nodes, cfg.config_dir, scen_file, duration, sigterm_timeout)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda s, _f: launcher.request_shutdown(signal.Signals(s).name))
    recorder = None
    if record:
        from boom_tools.recorder import Recorder
        path = bag or str(default_bag_path(pathlib.Path(scenario).stem if scenario else ''))
        recorder = Recorder(path, topics=cfg.record_topics or None,  # subscribed before any node starts
                            expected=[t for n in nodes for t in n.publishes]).start()
        launcher.log(f'recording to {path}')
    codes = {}
    try:
        launcher.start()
        launcher.monitor()
    finally:
        codes = launcher.stop_all()
        if recorder is not None:
            launcher.log(recorder.stop().summary())
    return launcher.exit_code(codes)
