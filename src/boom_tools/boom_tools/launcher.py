"""``boom launch``: start the graph of a ROS 2 launch file as OS processes, prefix their output, stop them together.

The launch file (default ``share/boom_bringup/launch/boom.launch.yaml``, the one
``ros2 launch boom_bringup boom.launch.yaml`` runs) is read by
:mod:`boom_tools.launch_file`. Semantics of ros2 launch: every node is its own
process, started as launch_ros starts it (``args``, ``--ros-args``, node name,
params files and values in order, remaps). A node with ``respawn: 'true'`` that
exits is started again with the same command after ``respawn_delay`` s (at most
``respawn_max_retries`` times, -1 = always) while the graph runs; a node with
``on_exit: shutdown`` (required) that exits by itself ends the graph. On
SIGINT/SIGTERM of the launcher, or after ``duration`` s, every node gets
SIGINT, then SIGTERM after ``sigterm_timeout`` s, then SIGKILL after
``sigkill_timeout`` s (the node's own ``sigterm_timeout`` / ``sigkill_timeout``
attributes win). Shared memory of killed nodes is cleaned up: at once when a required node died
(the graph stops), else when the graph stops (live peers still use it: removed at once, a
respawned planner and every participant started later received nothing). The exit code is
0 only if every node's last process exited with 0 (a node that died and was
respawned does not count against it).

The recorder (``--no-record`` disables it) starts before the nodes and
subscribes at once to the topics that config/boom_recorder.yaml declares for the
launched nodes (``publishes.<node name>``), so the recording holds their first messages.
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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import yaml
from boom_core.config.paths import default_config_dir

from boom_tools.launch_file import (
    LaunchFileError,
    NodeSpec,
    ParamFile,
    parse_launch_arguments,
    read_launch_file,
)
from boom_tools.process import (
    mapped_shm_segments,
    remove_shm_segments,
    resolve_executable,
    stop_process,
)
from boom_tools.topics import TopicSpec, parse_topic

LaunchConfigError = LaunchFileError  # the launcher's errors are the launch file's
#: the recorder's config in the config directory (boom_core.robot.model.default_config_dir)
RECORDER_CONFIG = 'boom_recorder.yaml'
#: (package, executable) of the Foxglove relay that --view adds (the launch file's `view` argument)
VIEW_EXECUTABLE = ('boom_tools', 'boom_view')


def default_launch_file() -> pathlib.Path:
    """``<share of boom_bringup>/launch/boom.launch.yaml`` from the ament index (what ros2 launch runs)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    try:
        return pathlib.Path(get_package_share_directory('boom_bringup')) / 'launch' / 'boom.launch.yaml'
    except PackageNotFoundError as exc:
        raise LaunchFileError('package boom_bringup is not in the ament index (AMENT_PREFIX_PATH='
                              f'{os.environ.get("AMENT_PREFIX_PATH", "")!r}): pass --launch-file') from exc


def _recorder_params(path: str | os.PathLike | None) -> tuple[pathlib.Path, dict]:
    path = pathlib.Path(path) if path else default_config_dir() / RECORDER_CONFIG
    try:
        doc = yaml.safe_load(path.read_text(encoding='utf-8')) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise LaunchFileError(f'recorder config {path}: {exc}') from exc
    return path, (doc.get('boom_recorder') or {}).get('ros__parameters') or {}


def recorder_exclude(path: str | os.PathLike | None = None) -> tuple[str, ...]:
    """``exclude`` of the recorder config: topics never recorded."""
    path, params = _recorder_params(path)
    exclude = params.get('exclude', [])
    if not isinstance(exclude, list) or not all(isinstance(t, str) and t.startswith('/') for t in exclude):
        raise LaunchFileError(f'{path}: boom_recorder.ros__parameters.exclude: expected a list of topic names, '
                              f'got {exclude!r}')
    return tuple(exclude)


def recorder_declarations(path: str | os.PathLike | None = None) -> dict[str, tuple[TopicSpec, ...]]:
    """``publishes`` of the recorder config: node name -> the topics it publishes (:class:`TopicSpec`)."""
    path, params = _recorder_params(path)
    section = params.get('publishes') or {}
    if not isinstance(section, dict):
        raise LaunchFileError(f'{path}: boom_recorder.ros__parameters.publishes: expected a mapping node -> list')
    out = {}
    for node, topics in section.items():
        specs = []
        for text in topics or ():
            try:
                name, spec = parse_topic(text)
            except ValueError as exc:
                raise LaunchFileError(f'{path}: publishes.{node}: {exc}') from exc
            if spec is None:
                raise LaunchFileError(f'{path}: publishes.{node}: {name!r}: expected NAME:TYPE[:QOS]')
            specs.append(spec)
        out[str(node)] = tuple(specs)
    return out


def select_nodes(nodes: Sequence[NodeSpec], only: Sequence[str] = (),
                 exclude: Sequence[str] = ()) -> list[NodeSpec]:
    """Nodes labelled in ``only`` (all when empty) minus ``exclude``; unknown labels raise."""
    known = {n.label for n in nodes}
    unknown = (set(only) | set(exclude)) - known
    if unknown:
        raise LaunchFileError(f'unknown node name(s) {sorted(unknown)}; known: {sorted(known)}')
    return [n for n in nodes if (not only or n.label in only) and n.label not in exclude]


def scenario_arguments(scenario: str) -> dict[str, str]:
    """``--scenario NAME|PATH`` as launch arguments: a YAML path sets ``scenario_file`` (and ``scenario``
    to its stem), a name sets ``scenario``."""
    p = pathlib.Path(scenario)
    if p.suffix in ('.yaml', '.yml') and p.is_file():
        return {'scenario': p.stem, 'scenario_file': str(p.resolve())}
    return {'scenario': scenario}


def check_files(nodes: Sequence[NodeSpec], values: Mapping[str, str]) -> None:
    """Refuse a launch whose params files or scenario file do not exist (named in the error)."""
    for n in nodes:
        for p in n.params:
            if isinstance(p, ParamFile) and not pathlib.Path(p.path).is_file():
                raise LaunchFileError(f'{n.label}: params file {p.path} does not exist')
    for n in nodes:
        for p in n.params:
            if not isinstance(p, ParamFile) and p.name in ('scenario', 'scenario_file', 'timeline_file') \
                    and isinstance(p.value, str) and p.value and not pathlib.Path(p.value).is_file():
                raise LaunchFileError(f'scenario {values.get("scenario", "")!r}: no file {p.value} '
                                      f'({n.label}.{p.name})')


def node_command(spec: NodeSpec) -> list[str]:
    """Executable (ament index, else the working tree) plus the node's arguments as launch_ros builds them."""
    return resolve_executable(spec.package, spec.executable) + spec.ros_command_tail()


@dataclass
class Child:
    """One launched node: its current process and its history."""

    spec: NodeSpec
    cmd: list[str]
    proc: subprocess.Popen | None = None
    readers: list = field(default_factory=list)
    starts: int = 0  # processes started so far (1 + respawns)
    respawn_at: float | None = None  # monotonic time of the pending respawn
    done: bool = False  # exited and will not be respawned
    segments: set = field(default_factory=set)  # Fast DDS shm the current process maps (refreshed)


class Launcher:
    """Run a set of nodes until a required one exits, a signal, or ``duration`` s; respawn as declared."""

    def __init__(self, nodes: Sequence[NodeSpec], duration: float | None = None,
                 sigterm_timeout: float = 5.0, sigkill_timeout: float = 5.0, out=None):
        self.nodes = list(nodes)
        self.duration = duration
        self.sigterm_timeout = sigterm_timeout
        self.sigkill_timeout = sigkill_timeout
        self.out = out or sys.stdout
        self.children: list[Child] = []
        self.shutdown_event = threading.Event()
        self.reason = ''
        self._print_lock = threading.Lock()
        self._stale: list[tuple[str, set, int]] = []   # (label, shm segments, pid) of killed processes
        self._width = max((len(n.label) for n in self.nodes), default=1)

    def log(self, text: str) -> None:
        with self._print_lock:
            print(f'[launch] {text}', file=self.out, flush=True)

    def request_shutdown(self, reason: str) -> None:
        if not self.shutdown_event.is_set():
            self.reason = reason
            self.shutdown_event.set()

    def _pump(self, name: str, stream) -> None:
        for raw in iter(stream.readline, b''):
            line = raw.decode('utf-8', errors='replace').rstrip('\n')
            with self._print_lock:
                print(f'[{name:<{self._width}}] {line}', file=self.out, flush=True)
        stream.close()

    def start(self) -> None:
        """Resolve every command (fail before any start), then start every node."""
        self.children = [Child(s, node_command(s)) for s in self.nodes]
        for child in self.children:
            self._spawn(child)

    def _spawn(self, child: Child) -> None:
        env = {**os.environ, 'PYTHONUNBUFFERED': '1', **dict(child.spec.env)}
        child.proc = subprocess.Popen(child.cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL, env=env, start_new_session=True)
        child.starts += 1
        child.respawn_at = None
        child.segments = set()
        t = threading.Thread(target=self._pump, args=(child.spec.label, child.proc.stdout), daemon=True)
        t.start()
        child.readers.append(t)
        what = 'started' if child.starts == 1 else f'respawned (start {child.starts})'
        self.log(f'{what} {child.spec.label} (pid {child.proc.pid}): {" ".join(child.cmd)}')

    def _track_segments(self, rescan: bool) -> None:
        """Remember each node's shm segments (for nodes killed from outside): every poll until its data
        segment (not only port segments) is mapped, then on every rescan."""
        for c in self.children:
            seen = any('_port' not in s for s in c.segments)
            if c.proc is not None and c.proc.poll() is None and (rescan or not seen):
                c.segments = mapped_shm_segments(c.proc.pid) or c.segments
                if not seen and any('_port' not in s for s in c.segments):
                    self.log(f'{c.spec.label}: tracking {len(c.segments)} shared-memory segments')

    def _on_exit(self, c: Child, code: int) -> None:
        """A node's process exited while the graph runs: clean up, then respawn, shut down or note it."""
        self.log(f'{c.spec.label} exited with code {code}')
        spec = c.spec
        if code < 0 and c.segments:
            if spec.required:          # the graph stops now
                removed = remove_shm_segments(c.segments, c.proc.pid)
                self.log(f'{c.spec.label}: removed {len(removed)} stale shared-memory files')
            else:
                # the graph goes on: removing them now cut the live peers off a respawned process (a
                # respawned planner received no /obstacles at all); they go when the graph stops
                self._stale.append((spec.label, set(c.segments), c.proc.pid))
                self.log(f'{c.spec.label}: its {len(c.segments)} shared-memory segments are removed when the graph stops')
        if spec.respawn and (spec.respawn_max_retries < 0 or c.starts <= spec.respawn_max_retries):
            c.respawn_at = time.monotonic() + spec.respawn_delay
            self.log(f'{spec.label}: respawning in {spec.respawn_delay:g} s')
            return
        c.done = True
        if spec.required:
            self.request_shutdown(f'required node {spec.label} exited ({code})')

    def monitor(self) -> None:
        """Block until a shutdown is requested (signal, required node exit, duration); respawn meanwhile."""
        t_end = time.monotonic() + self.duration if self.duration else None
        next_scan = time.monotonic() + 2.0
        while not self.shutdown_event.wait(0.1):
            now = time.monotonic()
            self._track_segments(now >= next_scan)
            if now >= next_scan:
                next_scan = now + 2.0
            for c in self.children:
                if c.done:
                    continue
                if c.respawn_at is not None:
                    if now >= c.respawn_at:
                        self._spawn(c)
                    continue
                code = c.proc.poll()
                if code is not None:
                    self._on_exit(c, code)
            if t_end is not None and time.monotonic() >= t_end:
                self.request_shutdown(f'duration {self.duration} s reached')

    def stop_all(self) -> dict[str, int]:
        """SIGINT -> SIGTERM -> SIGKILL escalation on every node in parallel; ``{label: exit code}`` of
        each node's last process."""
        self.log(f'shutting down: {self.reason or "requested"}')
        results = {}

        def stop(c: Child) -> None:
            term = c.spec.sigterm_timeout if c.spec.sigterm_timeout is not None else self.sigterm_timeout
            kill = c.spec.sigkill_timeout if c.spec.sigkill_timeout is not None else self.sigkill_timeout
            r = stop_process(c.proc, term, kill)
            results[c.spec.label] = r.returncode
            if r.escalation in ('SIGTERM', 'SIGKILL'):
                self.log(f'{c.spec.label} needed {r.escalation}')
        threads = [threading.Thread(target=stop, args=(c,)) for c in self.children if c.proc is not None]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        for c in self.children:
            for t in c.readers:
                t.join(timeout=2.0)
        for label, segments, pid in self._stale:
            removed = remove_shm_segments(segments, pid)
            self.log(f'{label}: removed {len(removed)} stale shared-memory files')
        return results

    def exit_code(self, codes: dict[str, int]) -> int:
        bad = {n: c for n, c in codes.items() if c != 0}
        for n, c in bad.items():
            self.log(f'{n} exit code {c}')
        return 0 if not bad else 1


def default_bag_path(scenario: str) -> pathlib.Path:
    """``bags/<scenario>_<YYYYmmdd_HHMMSS>.mcap`` next to the config directory (the repository's bags/)."""
    stamp = datetime.datetime.now().strftime('%Y%m%d_%H%M%S')
    return default_config_dir().parent / 'bags' / f'{scenario or "graph"}_{stamp}.mcap'


def launch(scenario: str | None = None, only: Sequence[str] = (), exclude: Sequence[str] = (),
           duration: float | None = None, record: bool = True, bag: str | None = None,
           launch_file: str | None = None, sigterm_timeout: float = 5.0,
           arguments: Mapping[str, str] | None = None, view: bool = False,
           recorder_config: str | None = None) -> int:
    """The ``boom launch`` command; exit code. ``arguments``: launch arguments (``NAME:=VALUE``);
    ``scenario`` and ``view`` set the ``scenario`` / ``scenario_file`` and ``view`` arguments;
    ``recorder_config``: the recorder's declarations (default config/boom_recorder.yaml)."""
    description = read_launch_file(launch_file or default_launch_file())
    values = dict(arguments or {})
    if scenario:
        values.update(scenario_arguments(scenario))
    if view:
        values['view'] = 'true'
    evaluated = description.evaluate(values)
    if view and only:   # --view starts the relay whatever --only selects
        only = [*only, *(n.label for n in evaluated if (n.package, n.executable) == VIEW_EXECUTABLE)]
    nodes = select_nodes(evaluated, only, exclude)
    check_files(nodes, values)
    launcher = Launcher(nodes, duration, sigterm_timeout)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda s, _f: launcher.request_shutdown(signal.Signals(s).name))
    recorder = None
    if record:
        from boom_tools.recorder import Recorder
        declared = recorder_declarations(recorder_config)
        name = values.get('scenario') or next((a.default for a in description.arguments if a.name == 'scenario'), '')
        path = bag or str(default_bag_path(name or ''))
        recorder = Recorder(path, exclude=recorder_exclude(recorder_config),
                            expected=[t for n in nodes for t in declared.get(n.name, ())]).start()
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


def main_arguments(items: Sequence[str]) -> dict[str, str]:
    """Positional ``NAME:=VALUE`` launch arguments of ``boom launch`` (LaunchFileError if malformed)."""
    try:
        return parse_launch_arguments(items)
    except ValueError as exc:
        raise LaunchFileError(str(exc)) from exc
