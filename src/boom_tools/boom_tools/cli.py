"""``boom``: the project's command line (launch, run, record, salvage, replay, report, view, urdf, demo).

Stand-ins for ``ros2 launch``, ``ros2 run`` and ``ros2 bag`` built on rclpy,
ament_index_python and mcap, and a Foxglove bridge; see docs/tools.md.

``boom`` knows its own prefix: when ``AMENT_PREFIX_PATH`` is unset and the
interpreter's prefix (the venv of ``make install``) holds the ament index of
boom_tools, it uses that prefix, so ``.venv/bin/boom ...`` works without
extra environment; otherwise it says in one sentence what to set.
"""
from __future__ import annotations

import argparse
import importlib
import os
import pathlib
import signal
import sys
import threading


def _csv(text: str) -> list[str]:
    return [t for t in (x.strip() for x in text.split(',')) if t]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='boom', description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest='command', required=True)

    la = sub.add_parser('launch', help='start the node graph of a ROS 2 launch file (boom_bringup boom.launch.yaml) '
                                       'and record it')
    la.add_argument('arguments', nargs='*', metavar='NAME:=VALUE', help='launch arguments, as for ros2 launch')
    la.add_argument('--scenario', help='scenario name (config/scenarios/<NAME>.yaml) or a YAML path')
    la.add_argument('--view', action='store_true', help='also start the Foxglove relay (boom view, view:=true)')
    la.add_argument('--no-record', action='store_true', help='do not record an MCAP file')
    la.add_argument('-o', '--output', help='bag path (default bags/<scenario>_<timestamp>.mcap)')
    la.add_argument('--only', type=_csv, default=[], help='comma-separated node names (exec_name) to start')
    la.add_argument('--exclude', type=_csv, default=[], help='comma-separated node names (exec_name) to skip')
    la.add_argument('--duration', type=float, help='stop everything after S seconds')
    la.add_argument('--launch-file', help='launch file (default share/boom_bringup/launch/boom.launch.yaml)')
    la.add_argument('--sigterm-timeout', type=float, default=5.0,
                    help='s between SIGINT and SIGTERM (SIGKILL after as long again)')
    la.add_argument('--recorder-config', help="the recorder's topic declarations (default config/boom_recorder.yaml)")

    ru = sub.add_parser('run', help='run an executable of a package (ament index)')
    ru.add_argument('package')
    ru.add_argument('executable')
    ru.add_argument('args', nargs=argparse.REMAINDER, help='arguments, e.g. --ros-args -p x:=1')

    rec = sub.add_parser('record', help='record topics to MCAP until SIGINT/SIGTERM')
    rec.add_argument('topics', nargs='*', metavar='TOPIC[:TYPE[:QOS]]',
                     help='topics to record (default: all); with a type (pkg/msg/Name) and QoS '
                          '(depth, default 10, or latched) subscribed at once instead of on discovery')
    rec.add_argument('-a', '--all', action='store_true', help='record every topic (default)')
    rec.add_argument('-o', '--output', help='MCAP file (default bags/record_<timestamp>.mcap)')
    rec.add_argument('--duration', type=float, help='stop after S seconds')
    rec.add_argument('--chunk-size', type=int, default=256 * 1024, help='chunk size limit [bytes]')
    rec.add_argument('--flush-period', type=float, default=0.5,
                     help='close the open chunk at least this often [s] (crash-loss bound)')

    sa = sub.add_parser('salvage', help='recover a truncated MCAP file (recorder was killed)')
    sa.add_argument('input')
    sa.add_argument('-o', '--output', help='default <input>.salvaged.mcap')

    rp = sub.add_parser('replay', help='republish an MCAP recording with its timing')
    rp.add_argument('file')
    rp.add_argument('--rate', type=float, default=1.0, help='time scale (2 = twice as fast)')
    rp.add_argument('--loop', action='store_true')
    rp.add_argument('--topics', nargs='+', default=[], help='only these topics')
    rp.add_argument('--exclude', nargs='+', default=[], help='not these topics')
    rp.add_argument('--start-offset', type=float, default=0.0, help='skip the first S seconds')
    rp.add_argument('--clock', action='store_true', help='publish /clock with the recorded time')
    rp.add_argument('--clock-rate', type=float, default=40.0, help='/clock rate between messages [Hz]')
    rp.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                    help='wait (<= 10 s) until every topic has N subscribers before starting')

    ur = sub.add_parser('urdf', help='print the URDF generated from config/boom.yaml')
    ur.add_argument('-o', '--output', help='write it to this file instead')
    ur.add_argument('--robot-file', help='robot description YAML (default config/boom.yaml)')

    for name, helptext in PASS_THROUGH.items():
        sp = sub.add_parser(name, help=helptext, add_help=False)
        sp.add_argument('args', nargs=argparse.REMAINDER)
    return p


def _wait_for_signal(duration: float | None) -> None:
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    done.wait(duration)


def cmd_launch(a) -> int:
    from boom_tools.launcher import LaunchConfigError, launch, main_arguments
    try:
        return launch(a.scenario, a.only, a.exclude, a.duration, not a.no_record, a.output,
                      a.launch_file, a.sigterm_timeout, main_arguments(a.arguments), a.view,
                      a.recorder_config)
    except (LaunchConfigError, LookupError) as exc:
        print(f'boom launch: {exc}', file=sys.stderr)
        return 2


def cmd_run(a) -> int:
    from boom_tools.process import resolve_executable
    try:
        cmd = resolve_executable(a.package, a.executable)
    except LookupError as exc:
        print(f'boom run: {exc}', file=sys.stderr)
        return 2
    sys.stdout.flush()
    os.execv(cmd[0], cmd + list(a.args))
    return 0  # pragma: no cover - exec does not return


def cmd_record(a) -> int:
    from boom_tools.launcher import default_bag_path
    from boom_tools.recorder import Recorder
    from boom_tools.topics import parse_topic
    try:
        parsed = [parse_topic(t) for t in a.topics]
    except ValueError as exc:
        print(f'boom record: {exc}', file=sys.stderr)
        return 2
    names = [name for name, _ in parsed]
    path = a.output or str(default_bag_path('record'))
    rec = Recorder(path, topics=None if a.all else names, chunk_size=a.chunk_size,
                   flush_period=a.flush_period, expected=[s for _, s in parsed if s]).start()
    print(f'recording {"all topics" if a.all or not names else names} to {path}', flush=True)
    try:
        _wait_for_signal(a.duration)
    finally:
        stats = rec.stop()
    print(stats.summary(), flush=True)
    return 0


def cmd_salvage(a) -> int:
    from boom_tools.recorder import salvage
    out = a.output or a.input.removesuffix('.mcap') + '.salvaged.mcap'
    n = salvage(a.input, out)
    print(f'salvaged {n} messages to {out}')
    return 0


def cmd_replay(a) -> int:
    from boom_tools.replay import Replayer, ReplayOptions
    try:
        opts = ReplayOptions(a.rate, a.loop, tuple(a.topics), tuple(a.exclude), a.start_offset,
                             a.clock, a.clock_rate, a.wait_for_subscribers)
    except ValueError as exc:
        print(f'boom replay: {exc}', file=sys.stderr)
        return 2
    r = Replayer(a.file, opts)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: r.stop_event.set())
    n = r.run()
    print(f'replayed {n} messages from {a.file}', flush=True)
    return 0


def cmd_urdf(a) -> int:
    from boom_core.robot.model import ModelError, load_model
    from boom_core.robot.urdf import urdf_from_model
    try:
        text = urdf_from_model(load_model(a.robot_file))
    except ModelError as exc:
        print(f'boom urdf: {exc}', file=sys.stderr)
        return 2
    if a.output:
        pathlib.Path(a.output).write_text(text, encoding='utf-8')
    else:
        sys.stdout.write(text)
    return 0


def _lazy(module: str):
    def run(a) -> int:
        return importlib.import_module(module).main(a.args)
    return run


#: subcommands whose module parses its own arguments (everything after the name is passed, -h too)
PASS_THROUGH = {'report': 'analyse a recording; --foxglove writes a Foxglove-ready copy',
                'view': 'live 3-D view: Foxglove WebSocket relay of the graph (port 8765)',
                'demo': 'run the demo scenario'}
COMMANDS = {'launch': cmd_launch, 'run': cmd_run, 'record': cmd_record, 'salvage': cmd_salvage,
            'replay': cmd_replay, 'urdf': cmd_urdf, **{k: _lazy(f'boom_tools.{k}') for k in PASS_THROUGH}}

#: subcommands that join the ROS graph (refused under enforced DDS security: boom_ros.node_utils.security_refusal)
ROS_COMMANDS = ('launch', 'record', 'replay', 'view', 'demo')


def ros_environment_problem(environ=None, prefix: str | None = None) -> str:
    """Set ``AMENT_PREFIX_PATH`` to the interpreter's prefix when it is unset and that prefix holds the
    ament index of boom_tools (a ``make install`` venv); '' when the environment is usable, else the
    one sentence that says what to do (``environ``: default ``os.environ``; ``prefix``: ``sys.prefix``)."""
    environ = os.environ if environ is None else environ
    prefix = sys.prefix if prefix is None else prefix
    if environ.get('AMENT_PREFIX_PATH'):
        return ''
    if (pathlib.Path(prefix) / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'boom_tools').is_file():
        environ['AMENT_PREFIX_PATH'] = prefix
        return ''
    return (f'boom: AMENT_PREFIX_PATH is not set and {prefix} holds no ament index of boom_tools; '
            'run `source install/setup.bash` of a colcon workspace, or use .venv/bin/boom after `make install`')


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``boom`` console script; returns the exit code."""
    argv = sys.argv[1:] if argv is None else argv
    problem = ros_environment_problem()
    if problem:
        print(problem, file=sys.stderr)
        return 2
    if argv and argv[0] in ROS_COMMANDS:
        from boom_ros.node_utils import security_refusal
        refusal = security_refusal()
        if refusal:
            print(f'boom {argv[0]}: {refusal}', file=sys.stderr)
            return 1
    if argv and argv[0] in PASS_THROUGH:  # pass everything through, including -h
        return importlib.import_module(f'boom_tools.{argv[0]}').main(argv[1:])
    a = _parser().parse_args(argv)
    return COMMANDS[a.command](a)


if __name__ == '__main__':
    sys.exit(main())
