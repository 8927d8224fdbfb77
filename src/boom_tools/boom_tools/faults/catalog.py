"""The faults (issue 13's numbering): each one injects its fault into a live graph and judges the recording.

A fault is a function ``(ctx) -> Result``; :data:`CATALOG` lists them in the order the suite runs them.
"""
from __future__ import annotations

import json
import math
import os
import pathlib
import signal
import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np

from boom_tools.faults import judge
from boom_tools.faults.graph import FaultNode, GraphRun, Random, Window

#: s after the controller starts tracking before a fault is injected (the boom is moving)
MID_MOTION = 8.0
#: controller statuses that hold the boom where it is (no trajectory, or braking on missing inputs)
HOLDING = ('HOLD', 'STALE_INPUT')
#: SCHED_FIFO priority of the runner's relays (below the nodes' loops at 50: transport, not control)
RELAY_PRIORITY = 40
#: s a faulted paper run may take until the task is finished (the scenario lasts 60 s)
FINISH_TIMEOUT = 150.0


@dataclass
class Result:
    fault: str
    expected: str
    observed: str
    passed: bool | None          # None: not run (the reason is in observed)


@dataclass
class Context:
    out_dir: pathlib.Path
    domain: int
    scenario_name: str = 'paper'

    def next_domain(self) -> int:
        self.domain = 30 + (self.domain - 29) % 10          # 30..39: this suite's range
        return self.domain


def _model():
    from boom_core.robot.model import load_model
    return load_model()


def _controller_values() -> dict:
    from boom_core.config.schema import node_values
    return node_values('boom_controller', 'boom_controller.yaml')


def _figs(figs: dict) -> str:
    return ', '.join(f'{k} {v}' for k, v in figs.items())


def _run(ctx: Context, name: str, inject, *, respawn=(), remaps=None, params=None,
         finish: bool = True, duration: float = 160.0, setup=None, finish_timeout: float = FINISH_TIMEOUT,
         command_topic: str = '/drive/command'):
    """Start a graph (and ``setup()``, the fault's node that must be there from the start, e.g. a
    relay), wait for motion, ``inject(graph)`` (returns what the judge needs), wait for the task to
    finish, stop; ``(recording, injected, finished, graph, fault node)``."""
    g = GraphRun(name, ctx.out_dir, ctx.next_domain(), ctx.scenario_name, respawn, remaps, params, duration).start()
    fn = None
    finished = False
    try:
        fn = setup() if setup else None
        if not g.wait_motion(90.0):
            raise RuntimeError(f'{name}: the controller never started tracking (log {g.log_path})')
        time.sleep(MID_MOTION)
        injected = inject(g)
        if finish:
            finished = g.wait_finished(finish_timeout)
    finally:
        g.stop_requested = time.time()     # the run ends here: closing a relay first cuts the graph's inputs
        if fn is not None:
            fn.close()
        g.stop()
    return judge.load(g.bag, ctx.scenario_name, command_topic, until=g.stop_requested), injected, finished, g, fn


# ------------------------------------------------------------------ 13: enforced security

def f13_security(ctx: Context) -> Result:
    """Every node executable of the launch file and the ROS commands of ``boom`` refuse to start."""
    from boom_tools.launch_file import read_launch_file
    from boom_tools.launcher import default_launch_file, node_command, scenario_arguments
    env = {**os.environ, 'ROS_SECURITY_ENABLE': 'true', 'ROS_SECURITY_STRATEGY': 'Enforce',
           'ROS_DOMAIN_ID': str(ctx.next_domain())}
    nodes = read_launch_file(default_launch_file()).evaluate({**scenario_arguments(ctx.scenario_name), 'view': 'true'})
    commands = {n.label: node_command(n) for n in nodes}
    boom = [sys.executable, '-m', 'boom_tools.cli']
    commands.update({'boom launch': boom + ['launch', '--duration', '5', '--no-record'],
                     'boom record': boom + ['record', '--duration', '5', '-o', str(ctx.out_dir / 'secure.mcap')]})
    refused, bad = 0, []
    for label, cmd in commands.items():
        try:
            p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=60)
            lines = [ln for ln in (p.stdout + p.stderr).splitlines() if ln.strip()]
            ok = p.returncode != 0 and len(lines) == 1 and 'DDS Security is compiled out' in lines[0]
        except subprocess.TimeoutExpired:
            ok, lines = False, ['still running after 60 s (ran open)']
        refused += ok
        if not ok:
            bad.append(f'{label}: {lines[:2]}')
    return Result('13 ROS_SECURITY_ENABLE=true, Enforce',
                  'every node and ROS command exits 1 with one clear line; nothing runs',
                  f'{refused}/{len(commands)} refused with one line' + (f'; NOT: {"; ".join(bad)}' if bad else ''),
                  not bad)


# ------------------------------------------------------------------ 1: controller frozen

def f1_controller_sigstop(ctx: Context) -> Result:
    model = _model()

    def inject(g):
        pid = g.pid('controller')
        t0 = time.time()
        os.kill(pid, signal.SIGSTOP)
        time.sleep(0.3)
        os.kill(pid, signal.SIGCONT)
        return t0
    rec, t0, finished, _, _ = _run(ctx, 'f01_controller_sigstop', inject)
    figs = judge.base_figures(rec)
    late = rec.status_times('/hydraulic_drive_sim/status', 'LATE', t0, t0 + 1.0) + \
        rec.status_times('/hydraulic_drive_sim/status', 'TIMEOUT', t0, t0 + 1.0)
    ratio, _ = judge.step_ratio(rec.cmd_stamp, rec.cmd_q, model.qd_max)
    ok = judge.base_ok(figs) and finished and bool(late) and ratio <= 1.2
    return Result('1 controller SIGSTOP 0.3 s / SIGCONT',
                  'drive LATE (brake, hold) during the freeze; command steps <= 1.2x velocity limit; '
                  'collision free, goal',
                  f'drive LATE/TIMEOUT {"after %.0f ms" % (1e3 * (min(late) - t0)) if late else "never"}; '
                  f'max command step {ratio:.2f}x; {_figs(figs)}', ok)


# ------------------------------------------------------------------ 2, 3: an input stream lost

def _stream_lost(ctx: Context, name: str, label: str, topic: str, msg_type, duration: float,
                 timeout_key: str) -> tuple[Result, dict]:
    raw = f'/faults{topic}_raw'
    window = Window()

    def setup():
        fn = FaultNode(fifo_priority=RELAY_PRIORITY)
        fn.relay(msg_type, raw, topic, window)
        return fn
    rec, t0, finished, _, _ = _run(ctx, name, lambda g: window.start(duration), remaps={label: [(topic, raw)]},
                                   setup=setup)
    cv = _controller_values()
    bound = cv[timeout_key] + 1.0 / cv['rate']
    stale = rec.status_times('/boom_controller/status', 'STALE_INPUT', t0, t0 + duration + 1.0)
    resumed = rec.status_times('/boom_controller/status', 'OK', t0 + duration)
    figs = judge.base_figures(rec)
    react = (min(stale) - t0) if stale else float('nan')
    # + 20 ms: the recorder's reception of the status (transport, its 10 ms take period)
    ok = judge.base_ok(figs) and finished and bool(stale) and react <= bound + 0.02 and bool(resumed)
    return (Result('', f'controller STALE_INPUT within {timeout_key} + 1 period = {1e3 * bound:.0f} ms '
                       '(+20 ms recording), resumes; collision free, goal',
                   f'STALE_INPUT after {1e3 * react:.0f} ms; resumed {"yes" if resumed else "no"}; {_figs(figs)}',
                   ok), figs)


def f2_joint_states_lost(ctx: Context) -> Result:
    from sensor_msgs.msg import JointState
    r, _ = _stream_lost(ctx, 'f02_joint_states_lost', 'drive', '/joint_states', JointState, 0.3,
                        'joint_state_timeout')
    r.fault = '2 /joint_states lost 0.3 s (relay)'
    return r


def f3_proximity_lost(ctx: Context) -> Result:
    from sensor_msgs.msg import PointCloud2
    r, _ = _stream_lost(ctx, 'f03_proximity_lost', 'proximity', '/proximity', PointCloud2, 0.5,
                        'proximity_timeout')
    r.fault = '3 /proximity lost 0.5 s (relay)'
    return r


# ------------------------------------------------------------------ 4, 5, 6: a node killed

def _kill(label: str):
    def inject(g):
        t0 = time.time()
        os.kill(g.pid(label), signal.SIGKILL)
        g.wait(lambda: g.starts(label) >= 2, 30.0)
        return t0
    return inject


def f4_planner_sigkill(ctx: Context) -> Result:
    rec, t0, finished, g, _ = _run(ctx, 'f04_planner_sigkill', _kill('planner'), respawn=('planner',))
    figs = judge.base_figures(rec)
    after = [s for t, s in rec.statuses.get('/planner/status', ()) if t > t0]
    done = bool(after) and after[-1].startswith('DONE')
    ok = judge.base_ok(figs) and finished and g.starts('planner') >= 2 and done and figs['max_mm'] <= 100.0
    return Result('4 planner SIGKILL mid-motion',
                  'respawned; the active trajectory finishes, then DONE or a plan from the measured state; '
                  'tracking max <= 100 mm (no setpoint jump); collision free, goal',
                  f'planner starts {g.starts("planner")}; last planner status {after[-1][:40] if after else "none"!r}; '
                  f'{_figs(figs)}', ok)


def f5_controller_sigkill(ctx: Context) -> Result:
    model = _model()
    rec, t0, finished, g, _ = _run(ctx, 'f05_controller_sigkill', _kill('controller'), respawn=('controller',))
    figs = judge.base_figures(rec)
    timeout = rec.status_times('/hydraulic_drive_sim/status', 'TIMEOUT', t0, t0 + 5.0)
    after = [s for t, s in rec.statuses.get('/boom_controller/status', ()) if t > t0 + 0.05]
    ratio, _ = judge.step_ratio(rec.cmd_stamp, rec.cmd_q, model.qd_max)
    # the respawned controller's first command against the joint state measured just before it
    k = int(np.searchsorted(rec.cmd_t, t0 + 0.2))
    j = int(np.searchsorted(rec.js_t, rec.cmd_t[k])) - 1 if k < len(rec.cmd_t) else -1
    first = float(np.max(np.abs(rec.cmd_q[k] - rec.js_q[j]))) if k < len(rec.cmd_t) and j >= 0 else float('nan')
    ok = (judge.base_ok(figs) and finished and bool(timeout) and bool(after) and after[0] in HOLDING
          and ratio <= 1.2 and first <= 0.005 and figs['max_mm'] <= 100.0)
    return Result('5 controller SIGKILL',
                  'drive TIMEOUT (holds); respawned controller starts holding (HOLD, or STALE_INPUT until its '
                  'inputs arrive) at the measured state (<= 5 mm | mrad); command steps <= 1.2x velocity limit; '
                  'the planner replans: tracking max <= 100 mm; collision free, goal',
                  f'drive TIMEOUT {"yes" if timeout else "no"}; controller starts {g.starts("controller")}, '
                  f'first status {after[0] if after else "none"}, first command {1e3 * first:.2f} mm|mrad from '
                  f'the measured state; max command step {ratio:.2f}x; {_figs(figs)}', ok)


def f6_drive_sigkill(ctx: Context) -> Result:
    state = ctx.out_dir / 'f06_drive.state'
    rec, t0, finished, g, _ = _run(ctx, 'f06_drive_sigkill', _kill('drive'), respawn=('drive',),
                                params={'drive': {'state_file': str(state)}})
    figs = judge.base_figures(rec)
    stale = rec.status_times('/boom_controller/status', 'STALE_INPUT', t0, t0 + 5.0)
    change, gap = judge.largest_change(rec.js_t, rec.js_q, t0 - 1.0, t0 + 10.0)
    ok = judge.base_ok(figs) and finished and bool(stale) and g.starts('drive') >= 2 and change <= 0.01
    return Result('6 drive SIGKILL',
                  'controller STALE_INPUT; respawned drive resumes where the boom was (|dq| <= 10 mm | mrad '
                  'across the gap); collision free, goal',
                  f'STALE_INPUT {"yes" if stale else "no"}; drive starts {g.starts("drive")}; joint states gap '
                  f'{gap:.2f} s, |dq| across it {1e3 * change:.2f} mm|mrad; {_figs(figs)}', ok)


# ------------------------------------------------------------------ 8: foreign plausible jumps

def f8_foreign_command_jumps(ctx: Context) -> Result:
    from boom_ros.joint_msgs import command_bytes
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory
    from boom_ros.joint_msgs import joint_state_from_msg
    model = _model()
    sent = {'n': 0}

    def inject(g):
        fn = FaultNode('foreign_commander')
        js = fn.latest(JointState, '/joint_states')
        pub = fn.publisher(JointTrajectory, '/drive/command')
        end = time.time() + 5.0
        k = 0
        while time.time() < end:
            if 'msg' in js:
                q = joint_state_from_msg(js['msg']).q.copy()
                i = k % 12
                q[i] += 1.0 if q[i] + 1.0 <= model.q_max[i] else -1.0     # 1 m | 1 rad, inside the limits
                pub.publish(command_bytes(time.time(), q, np.zeros(12), np.zeros(12)))
                sent['n'] += 1
                k += 1
            time.sleep(0.02)
        fn.close()
        return None
    rec, _, finished, _, _ = _run(ctx, 'f08_foreign_command_jumps', inject)
    figs = judge.base_figures(rec)
    refused = max((int(v) for _, v in rec.diag_values('/hydraulic_drive_sim', 'commands_implausible')), default=0)
    ratio, _ = judge.step_ratio(rec.js_stamp, rec.js_q, model.qd_max)
    ok = judge.base_ok(figs) and finished and refused > 0 and ratio <= 1.2
    return Result('8 foreign /drive/command jumps of 1 m / 1 rad (50 Hz, 5 s)',
                  'drive refuses them (commands_implausible in /diagnostics); joint-state steps <= 1.2x '
                  'velocity limit; collision free, goal',
                  f'sent {sent["n"]}, refused {refused} (the others overwritten by the controller\'s before the '
                  f'drive took them); max joint-state step {ratio:.2f}x; {_figs(figs)}', ok)


# ------------------------------------------------------------------ 10: random loss

def _loss(ctx: Context, p: float) -> Result:
    from sensor_msgs.msg import JointState, PointCloud2
    from trajectory_msgs.msg import JointTrajectory
    topics = {'drive': ('/joint_states', JointState), 'proximity': ('/proximity', PointCloud2),
              'controller': ('/drive/command', JointTrajectory)}

    def setup():
        fn = FaultNode(fifo_priority=RELAY_PRIORITY)
        for k, (topic, typ) in enumerate(topics.values()):
            fn.relay(typ, f'/faults{topic}_raw', topic, Random(p, seed=k))
        return fn
    rec, _, finished, _, fn = _run(ctx, f'f10_loss_{int(100 * p)}', lambda g: None, setup=setup, duration=200.0,
                                   remaps={label: [(topic, f'/faults{topic}_raw')] for label, (topic, _) in topics.items()},
                                   finish_timeout=180.0)
    figs = judge.base_figures(rec)
    stale = len(rec.status_times('/boom_controller/status', 'STALE_INPUT'))
    dur = rec.summary.duration_ratio if rec.summary else float('nan')
    counts = fn.counts
    lost = {t: f'{100 * d / max(1, d + n):.0f}%' for t, (n, d) in counts.items()}
    return Result(f'10 random loss {int(100 * p)} % on /joint_states, /proximity, /drive/command',
                  'collision free, goal',
                  f'lost {lost}; STALE_INPUT episodes {stale}; duration {dur:.2f}x optimal; {_figs(figs)}',
                  judge.base_ok(figs) and finished)


def f10_loss(ctx: Context) -> list[Result]:
    return [_loss(ctx, p) for p in (0.1, 0.3, 0.5)]


# ------------------------------------------------------------------ 11: recorder killed, disk full

def _count(path: pathlib.Path, topic: str, t0: float, t1: float) -> int:
    from mcap.reader import make_reader
    with open(path, 'rb') as fh:
        return sum(1 for _, ch, m in make_reader(fh).iter_messages(topics=[topic])
                   if t0 <= m.log_time * 1e-9 <= t1)


def _joint_stamps(path: pathlib.Path) -> dict[int, int]:
    """The /joint_states of a recording by their header stamp [ns] -> log time [ns] (the recorder's
    reception). The stamp names a message in every recording alike; log times are each recorder's
    own and differ by its intake lag (0.2-1 s seen between recorders on a busy machine)."""
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    out = {}
    with open(path, 'rb') as fh:
        for _, _, m in make_reader(fh).iter_messages(topics=['/joint_states']):
            h = deserialize_message(m.data, JointState).header.stamp
            out[h.sec * 1_000_000_000 + h.nanosec] = m.log_time
    return out


def _missing(ref: dict[int, int], got: dict[int, int], t0: float, t1: float) -> tuple[int, int]:
    """(/joint_states of ``ref`` stamped in [t0, t1] s that ``got`` lacks, how many ``ref`` has there)."""
    window = [k for k in ref if t0 * 1e9 <= k <= t1 * 1e9]
    return sum(1 for k in window if k not in got), len(window)


def _victim_figures(ref: dict[int, int], got: dict[int, int], t_signal: float) -> tuple[int, int, float, float]:
    """A victim recording ``got`` against the reference ``ref`` (:func:`_joint_stamps` both) up to a
    signal at ``t_signal`` [s, wall]: (missing, of how many, over how many s, its last message
    received how many s before the signal). The window runs from 1 s after the victim's first stamp
    (a loaded machine subscribes late), at most 10 s before the signal, to its last stamp."""
    t_first = max(t_signal - 10.0, min(got, default=math.inf) * 1e-9 + 1.0)
    t_last = max(got, default=0) * 1e-9
    lost, n = _missing(ref, got, t_first, t_last)
    return lost, n, t_last - t_first, t_signal - max(got.values(), default=0) * 1e-9


def f11_recorder(ctx: Context) -> list[Result]:
    from boom_tools.recorder import DEFAULT_FLUSH_PERIOD, salvage
    boom = [sys.executable, '-m', 'boom_tools.cli']
    tmpfs = ctx.out_dir / 'tmpfs'
    tmpfs.mkdir(exist_ok=True)
    mount = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=1m', 'tmpfs', str(tmpfs)],
                           capture_output=True, text=True)
    mount_error = '' if mount.returncode == 0 else (mount.stderr.strip() or f'exit {mount.returncode}')
    victims = {}

    def inject(g):
        names = ['kill', 'term'] + ([] if mount_error else ['full'])
        for n in names:
            out = (tmpfs / 'full.mcap') if n == 'full' else ctx.out_dir / f'f11_{n}.mcap'
            # only the judged topic: three more all-topic recorders next to the graph's starved each
            # other on two cores (intake 1-3 s behind, 0.5 s of /joint_states dropped by DDS)
            victims[n] = (out, subprocess.Popen(boom + ['record', '/joint_states:sensor_msgs/msg/JointState',
                                                        '-o', str(out)], stdout=subprocess.PIPE,
                                                stderr=subprocess.STDOUT, text=True))
        # recording: each victim has flushed its first chunk (a loaded machine starts Python slowly)
        g.wait(lambda: all(victims[n][0].exists() and victims[n][0].stat().st_size > 0 for n in ('kill', 'term')), 90.0)
        time.sleep(12.0)
        t = {}
        t['kill'] = time.time()
        victims['kill'][1].send_signal(signal.SIGKILL)
        t['term'] = time.time()
        victims['term'][1].send_signal(signal.SIGTERM)
        time.sleep(5.0)
        t['end'] = time.time()
        return t
    try:
        rec, t, _, g, _ = _run(ctx, 'f11_recorder', inject, finish=False, duration=60.0)
    finally:
        for _, p in victims.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        outputs = {n: p.communicate(timeout=30)[0] for n, (_, p) in victims.items()}
        for n, text in outputs.items():
            (ctx.out_dir / f'f11_{n}.log').write_text(text)
        if not mount_error:
            subprocess.run(['umount', str(tmpfs)], capture_output=True)
    ref = g.bag
    results = []
    # SIGKILL: salvage; the salvaged /joint_states lack none of the launcher's up to the last one
    # salvaged (by stamp), and that one was received within a flush period of the kill
    ref_stamps = _joint_stamps(ref)
    kill_out = victims['kill'][0]
    salvaged = kill_out.with_suffix('.salvaged.mcap')
    n_salv = salvage(kill_out, salvaged)
    lost, n, span, gap = _victim_figures(ref_stamps, _joint_stamps(salvaged), t['kill'])
    results.append(Result('11a recorder SIGKILL, boom salvage',
                          f'everything but the last flush period ({DEFAULT_FLUSH_PERIOD} s) recovered',
                          f'salvaged {n_salv} messages; of the launcher\'s {n} /joint_states stamped in the '
                          f'{max(0.0, span):.1f} s up to the last salvaged one, {lost} missing; that one '
                          f'received {gap:.2f} s before the kill',
                          span >= 2.0 and lost == 0 and gap <= DEFAULT_FLUSH_PERIOD + 0.2))
    # SIGTERM: the file lacks none of the launcher's /joint_states up to its last one, received at the signal
    term_out = victims['term'][0]
    lost, n, span, gap = _victim_figures(ref_stamps, _joint_stamps(term_out), t['term'])
    summary = outputs['term'].strip().splitlines()[-1][:80] if outputs['term'].strip() else '-'
    results.append(Result('11b recorder SIGTERM', 'indexed file, nothing lost until the signal',
                          f'of the launcher\'s {n} /joint_states stamped in the {max(0.0, span):.1f} s up '
                          f'to the last recorded one, {lost} missing; that one received {gap:.2f} s before the '
                          f'signal; summary: {summary}',
                          span >= 2.0 and lost == 0 and gap <= 0.1))
    if mount_error:
        results.append(Result('11c disk full (1 MiB tmpfs)', 'recorder reports it, the graph keeps running',
                              f'not run: mounting a tmpfs was refused ({mount_error})', None))
    else:
        said = 'recording stopped' in outputs.get('full', '') and 'No space left' in outputs.get('full', '')
        alive = _count(ref, '/joint_states', t['end'] - 5.0, t['end']) > 100
        results.append(Result('11c disk full (1 MiB tmpfs)', 'recorder reports it, the graph keeps running',
                              f'recorder said {"ENOSPC, recording stopped" if said else "nothing"}; /joint_states '
                              f'recorded by the launcher in the last 5 s: {"yes" if alive else "no"}',
                              said and alive))
    return results


# ------------------------------------------------------------------ 12: obstacle burst

def _tick_rate(rec: judge.Recording, t0: float, t1: float) -> float:
    """The planner's timer rate [Hz] over the /diagnostics reports (its ``ticks`` count) in [t0, t1 + 1 s]."""
    ticks = [(t, int(v)) for t, v in rec.diag_values('/boom_planner', 'ticks') if t0 <= t <= t1 + 1.0]
    return (ticks[-1][1] - ticks[0][1]) / (ticks[-1][0] - ticks[0][0]) if len(ticks) >= 2 else float('nan')


def f12_obstacle_burst(ctx: Context) -> Result:
    from boom_ros.node_utils import LATCHED_QOS
    from rclpy.serialization import serialize_message
    from visualization_msgs.msg import MarkerArray
    sent = {'n': 0}

    def inject(g):
        fn = FaultNode('obstacle_burst')
        latest = fn.latest(MarkerArray, '/obstacles', LATCHED_QOS)
        pub = fn.publisher(MarkerArray, '/obstacles', LATCHED_QOS)
        g.wait(lambda: 'msg' in latest, 10.0)
        time.sleep(5.0)
        msg = latest['msg']
        stamp = fn.node.get_clock().now().to_msg()
        for m in msg.markers:
            m.header.stamp = stamp
        data = serialize_message(msg)        # the current set, republished as it is (once serialized:
        t0 = time.time()                     # serializing each one would cap the rate at ~250/s)
        while time.time() < t0 + 5.0:
            target = t0 + sent['n'] / 1000.0
            now = time.time()
            if target > now:
                time.sleep(target - now)
            pub.publish(data)
            sent['n'] += 1
        t1 = time.time()
        fn.close()
        return t0, t1
    rec, (t0, t1), finished, _, _ = _run(ctx, 'f12_obstacle_burst', inject)
    figs = judge.base_figures(rec)
    rate = _tick_rate(rec, t0, t1)
    base = _tick_rate(rec, t0 - 10.0, t0)
    before = judge.period_p99(rec.cmd_stamp, t0 - 5.0, t0)
    during = judge.period_p99(rec.cmd_stamp, t0, t1)
    ok = judge.base_ok(figs) and finished and rate >= 19.0 and during <= 1.1 * before
    return Result('12 1000 obstacle updates/s for 5 s',
                  'planner >= 19 Hz (its 20 Hz timer, -5 %); controller period p99 <= 1.1x before; '
                  'collision free, goal',
                  f'sent {sent["n"]} in {t1 - t0:.1f} s; planner {rate:.1f} Hz (before {base:.1f} Hz); controller period p99 '
                  f'{1e3 * during:.2f} ms vs {1e3 * before:.2f} ms before ({during / before:.2f}x); {_figs(figs)}', ok)


# ------------------------------------------------------------------ 9: an obstacle inside the protective distance

def _link_clearances(path: pathlib.Path, model) -> tuple[np.ndarray, np.ndarray]:
    """The link capsule clearances the controller received: every recorded, not stale /proximity/links
    message -> (receive times (n,), clearances = distance - link radius (n, links))."""
    from boom_core.world.proximity import ProximityFlag
    from boom_ros.proximity_msgs import ProximityMsgError, proximity_from_msg
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import PointCloud2
    radii = np.asarray(model.link_radii)
    t, c = [], []
    with open(path, 'rb') as fh:
        for _, _, message in make_reader(fh).iter_messages(topics=['/proximity/links'], log_time_order=True):
            try:
                r = proximity_from_msg(deserialize_message(message.data, PointCloud2), len(radii))
            except ProximityMsgError:
                continue
            if not (r.flags & int(ProximityFlag.STALE_STATE)).any():
                t.append(message.log_time * 1e-9)
                c.append(r.distance - radii)
    return np.asarray(t), np.asarray(c).reshape(len(t), len(radii))


def zone_entry(t: np.ndarray, clearance: np.ndarray, distance: float, approach_speed: float) -> float:
    """The first time [s] at which some link capsule is closer than ``distance`` [m] and approaching
    faster than ``2 approach_speed`` [m/s] (clearance rate between consecutive messages): a state the
    protective stop must answer whatever its time-to-collision horizon; nan if never."""
    if len(t) < 2:
        return float('nan')
    rate = np.diff(clearance, axis=0) / np.maximum(np.diff(t), 1e-6)[:, None]
    inside = ((clearance[1:] < distance) & (rate < -2.0 * approach_speed)).any(axis=1)
    return float(t[1:][inside][0]) if inside.any() else float('nan')


#: [m] radius of fault 9's sphere; s it stays
F9_RADIUS, F9_STAY = 0.3, 8.0
#: the far sphere that opens fault 9's command channel before the real one is placed
F9_WARMUP_ID = 98
#: fault 9 places its sphere ahead of a brush moving at least this fast [m/s] (the slew runs at 0.5)
F9_MIN_SPEED = 0.3
#: [s] from the runner's placing to the sphere in the proximity node's world (the obstacle publisher's
#: command, its /obstacles, the proximity update: ~40 ms recorded on 2026-12-25) plus the search itself
F9_LANDING = 0.06
#: [s] a search slower than this (the first, which warms up; a starved runner) is not placed: the
#: next sample is searched again (~6 ms idle)
F9_SEARCH_BUDGET = 0.02
#: at most this many slow searches are discarded (a starved runner still places one)
F9_SLOW_SEARCHES = 10
#: [m] a landing this much beyond the stop zone d + T v still counts as inside it (the speed moves)
F9_ZONE_TOLERANCE = 0.01


def _sphere_clearance(capsules, centre, radius: float) -> float:
    """The smallest link capsule clearance [m] of a sphere at ``centre`` (``capsules``:
    ``Kinematics.link_capsules()``)."""
    from boom_core.world.distances import capsule_clearance
    from boom_core.world.obstacles import ObstacleSet, Pose, Sphere
    return float(capsule_clearance(*capsules, ObstacleSet([Sphere(id=99, pose=Pose(centre), radius=radius)])).minimum)


def _age(sample) -> float:
    """[s] since a joint sample's stamp (both wall time), within [0, 0.5]."""
    return min(0.5, max(0.0, time.time() - sample.stamp))


def sphere_ahead(model, q, qd, radius: float, distance: float, horizon: float, inside: float = 0.02,
                 min_speed: float = 0.05, lead: float = 0.0, kin=None):
    """(centre (3,) [m], TCP speed v [m/s]) of a sphere of ``radius`` on the TCP's line of motion whose
    smallest link capsule clearance is ``inside`` [m] less than the protective stop zone at that
    speed, :math:`d + T v` (``distance`` d, ``horizon`` T; to 3 mm), at the configuration the boom
    reaches ``lead`` s later, :math:`q + \\dot q\\,\\mathrm{lead}` (the sphere lands where the boom
    will be, not where the sample saw it: at 0.5 m/s each 0.1 s of delay is 5 cm); None if the TCP
    moves slower than ``min_speed`` [m/s].

    The distance along the line is searched in 5 cm steps from the TCP outwards to the first that
    clears the target, then bisected (~15 clearance evaluations, not one per 5 mm: the placing
    waits for the search, and the boom moves meanwhile). ``kin``: a
    :class:`~boom_core.robot.kinematics.Kinematics` to reuse."""
    from boom_core.robot.kinematics import Kinematics
    kin = kin or Kinematics(model)
    q = np.asarray(q, dtype=float) + np.asarray(qd, dtype=float) * float(lead)
    kin.update(q)
    p, v = kin.tcp_position(), kin.jacobian_tcp()[:3] @ qd
    speed = float(np.linalg.norm(v))
    if speed < min_speed:
        return None
    target = distance + horizon * speed - inside
    capsules = kin.link_capsules()

    def clears(d: float) -> bool:
        return _sphere_clearance(capsules, p + v / speed * d, radius) >= target

    below = radius
    for d in np.arange(radius, radius + 3.0, 0.05):
        if clears(d):
            above = float(d)
            break
        below = float(d)
    else:
        return None
    while above - below > 0.003:
        mid = 0.5 * (below + above)
        if clears(mid):
            above = mid
        else:
            below = mid
    return p + v / speed * above, speed


def f9_protective_stop(ctx: Context) -> Result:
    """During the paper's slew the runner makes a sphere appear ahead of the moving brush, inside the
    protective stop zone for the measured speed (d_stop + T v, less 2 cm), through the obstacle
    publisher's ``~/command`` (it edits the published set at once); it is removed F9_STAY s later.
    (The scenario protective_stop_appear does the same from its timeline for the lockstep
    simulation; on the graph the boom's position at a timeline time varies by seconds.)"""
    import json

    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from boom_ros.joint_msgs import joint_state_from_msg
    model = _model()
    cv = _controller_values()
    placed: dict = {}
    misses = {'slow': 0, 'late': False}

    def inject(g):
        from boom_ros.node_utils import LATCHED_QOS
        from boom_ros.obstacle_msgs import apply_marker_array
        from boom_core.robot.kinematics import Kinematics
        from boom_core.world.obstacles import ObstacleSet
        from visualization_msgs.msg import MarkerArray
        fn = FaultNode('sphere_dropper')
        try:
            latest = fn.latest(JointState, '/joint_states')
            published = fn.latest(MarkerArray, '/obstacles', LATCHED_QOS)
            pub = fn.publisher(String, '/obstacle_publisher/command', 10)

            def present(oid: int = 99) -> bool:
                msg = published.get('msg')
                return msg is not None and oid in apply_marker_array(ObstacleSet(), msg)[0]

            def add(oid: int, centre) -> String:
                return String(data=json.dumps({'op': 'add', 'id': oid, 'type': 'sphere', 'radius': F9_RADIUS,
                                               'position': [float(x) for x in centre]}))
            # the command channel first, with a far sphere (out of every sensor's range) re-sent until
            # /obstacles carries it: a command published as soon as the publisher counts a match may
            # still be lost (discovery is per direction), and a stale placing that lands late puts the
            # sphere into the boom (0.85 s late: 0.4 m of travel at 0.5 m/s)
            deadline = time.monotonic() + 20.0
            while not present(F9_WARMUP_ID) and time.monotonic() < deadline:
                if pub.get_subscription_count() >= 1:
                    pub.publish(add(F9_WARMUP_ID, (0.0, 0.0, -100.0)))
                time.sleep(0.05)
            # then placed once, from the newest joint state extrapolated to the landing: its age
            # (stamp to now, both wall time) + F9_LANDING (a search on a busy machine took 0.33 s
            # before it was cut to ~15 evaluations: the sphere landed 0.17 m too close, inside the
            # protective distance, where no stop can avoid contact)
            kin = Kinematics(model)
            while time.monotonic() < deadline:
                time.sleep(0.005)
                if 'msg' not in latest:
                    continue
                sample = joint_state_from_msg(latest['msg'])
                started = time.time()
                lead = _age(sample) + F9_LANDING
                got = sphere_ahead(model, sample.q, sample.qd, F9_RADIUS, cv['protective_stop_distance'],
                                   cv['protective_stop_time'], min_speed=F9_MIN_SPEED, lead=lead, kin=kin)
                if got is not None and time.time() - started > F9_SEARCH_BUDGET and misses['slow'] < F9_SLOW_SEARCHES:
                    misses['slow'] += 1     # a slow search (the first one warms up): again from a newer sample
                    continue                # (past F9_SLOW_SEARCHES placed anyway: the landing check judges it)
                if got is not None:
                    centre, speed = got
                    pub.publish(add(99, centre))
                    placed.update(centre=centre, speed=speed, t=time.time(), lead=lead)
                    break
            arrive_by = time.monotonic() + 1.0
            arrived = False
            while placed and not (arrived := present()) and time.monotonic() < arrive_by:
                time.sleep(0.005)
            if arrived:     # where the boom is when the sphere appears in /obstacles: the newest sample moved on by its age
                sample = joint_state_from_msg(latest['msg'])
                kin.update(sample.q + sample.qd * _age(sample))
                placed['landed'] = _sphere_clearance(kin.link_capsules(), placed['centre'], F9_RADIUS)
            pub.publish(String(data=json.dumps({'op': 'remove', 'id': F9_WARMUP_ID})))
            if placed and not arrived:
                placed.clear()
                misses['late'] = True
            time.sleep(F9_STAY)
            pub.publish(String(data=json.dumps({'op': 'remove', 'id': 99})))
            time.sleep(0.5)
        finally:
            fn.close()
    rec, _, finished, _, _ = _run(ctx, 'f09_protective_stop', inject)
    figs = judge.base_figures(rec)
    t, clearance = _link_clearances(rec.path if not rec.salvaged else rec.path.with_suffix('.salvaged.mcap'), model)
    since = t >= placed['t'] if placed else np.zeros(len(t), dtype=bool)     # the sphere's entries, not earlier ones
    entry = zone_entry(t[since], clearance[since], cv['protective_stop_distance'], cv['approach_speed_min'])
    stops = rec.status_times('/boom_controller/status', 'PROTECTIVE_STOP')
    bound = 1.0 / cv['rate'] + 0.02        # + 20 ms: the recorder's reception (transport, its take period)
    after = [ts for ts in stops if placed and ts >= placed['t']]
    lag = (min(after) - entry) if after and np.isfinite(entry) else float('nan')
    # in time: no later than one period after a capsule entered the protective distance while
    # approaching, or before any did (the time-to-collision term stops earlier; then none enters)
    in_time = bool(after) and (not np.isfinite(entry) or min(after) <= entry + bound)
    closest = float(clearance.min()) if clearance.size else float('nan')
    # a sphere that landed inside the protective distance tests no stop (nothing can avoid contact then)
    zone = cv['protective_stop_distance'] + cv['protective_stop_time'] * placed.get('speed', 0.0)
    landed = placed.get('landed', float('nan'))
    inside_distance, outside_zone = landed < cv['protective_stop_distance'], landed > zone + F9_ZONE_TOLERANCE
    landed_ok = np.isfinite(landed) and not inside_distance and not outside_zone
    ok = bool(placed) and landed_ok and bool(figs.get('goal')) and finished and in_time and closest > 0.0
    if not placed:
        when = ('the sphere was never placed: ' + ('it did not appear on /obstacles within 1 s of its placing'
                if misses['late'] else f'no moving TCP seen in 20 s ({misses["slow"]} searches slower than '
                f'{1e3 * F9_SEARCH_BUDGET:.0f} ms discarded)'))
    elif not np.isfinite(entry):
        first = f'{1e3 * (min(after) - placed["t"]):.0f} ms after placing' if after else 'never after placing'
        when = (f'placed at {placed["speed"]:.2f} m/s; PROTECTIVE_STOP {first}; no link capsule inside the '
                'protective distance while approaching (the stop came first)')
    else:
        when = (f'placed at {placed["speed"]:.2f} m/s; a capsule inside the protective distance while approaching '
                f'{1e3 * (entry - placed["t"]):.0f} ms after placing, PROTECTIVE_STOP {1e3 * lag:+.0f} ms from that')
    if placed:
        missed = ('; inside the protective distance: the placing missed' if inside_distance else
                  '; outside the stop zone: the placing missed' if outside_zone else '')
        when += (f'; landed at capsule clearance {landed:.3f} m (zone {zone:.3f} m, state extrapolated '
                 f'{1e3 * placed["lead"]:.0f} ms, {misses["slow"]} slow searches discarded{missed})')
    return Result('9 obstacle appears inside the protective distance (live, ahead of the moving brush)',
                  f'PROTECTIVE_STOP no later than 1 period + 20 ms recording = {1e3 * bound:.0f} ms after a link '
                  f'capsule is closer than protective_stop_distance {cv["protective_stop_distance"]} m while '
                  'approaching (/proximity/links as recorded), or before any is; no capsule contact (the sphere appears within '
                  'the safety margin by construction: collisions are counted, not judged); the sphere lands in the stop '
                  'zone and outside the protective distance (else the placing missed); goal reached once the sphere '
                  'has gone',
                  f'PROTECTIVE_STOP {f"in {len(stops)} status messages" if stops else "never"}; {when}; closest capsule '
                  f'clearance {closest:.3f} m; finished {"yes" if finished else "no"}; {_figs(figs)}', ok)


# ------------------------------------------------------------------ 7: malformed input everywhere

#: hypothesis examples per topic (8 topics), each published REPEAT times (drawing one costs ~10-50 ms here)
MALFORMED_EXAMPLES = 150
REPEAT = 2


def _exits(g: GraphRun) -> list[str]:
    """Nodes that exited while the graph ran (before the launcher's shutdown)."""
    import re
    out = g.output().split('[launch] shutting down')[0]
    return re.findall(r'\[launch\] (\S+) exited with code (-?\d+)', out)


def f7_malformed(ctx: Context) -> Result:
    from trajectory_msgs.msg import JointTrajectory

    model = _model()
    raw = '/faults/drive/command_raw'     # the controller's commands, told apart from the foreign ones
    sent: dict = {}

    def setup():
        fn = FaultNode(fifo_priority=RELAY_PRIORITY)
        fn.relay(JointTrajectory, raw, '/drive/command', lambda: False)
        return fn

    def inject(g):
        # the foreign node in its own process (boom_tools.faults.malformed: drawing examples would hold
        # this process's GIL against the relay above)
        p = subprocess.run([sys.executable, '-m', 'boom_tools.faults.malformed', '--examples',
                            str(MALFORMED_EXAMPLES), '--repeat', str(REPEAT)],
                           capture_output=True, text=True, timeout=900, env=os.environ.copy())
        if p.returncode != 0:
            raise RuntimeError(f'the malformed publisher failed ({p.returncode}): {p.stderr[-2000:]}')
        sent.update(json.loads(p.stdout.strip().splitlines()[-1]))
    rec, _, finished, g, _ = _run(ctx, 'f07_malformed', inject, setup=setup,
                                  remaps={'controller': [('/drive/command', raw)]}, command_topic=raw)
    figs = judge.base_figures(rec)
    exits = _exits(g)
    refused: dict = {}
    for _, name, values in rec.diagnostics:
        n = sum(int(v) for k, v in values.items() if ('refused' in k or 'implausible' in k) and v.lstrip('-').isdigit())
        refused[name] = max(refused.get(name, 0), n)
    total = sum(n for n, _ in sent.values())
    finite = judge.in_limits(rec, model.q_min, model.q_max)
    ok = (judge.base_ok(figs) and finished and not exits and finite
          and all(refused.get(n, 0) > 0 for n in ('/boom_controller', '/hydraulic_drive_sim', '/boom_planner')))
    return Result('7 malformed input on every subscribed topic (hypothesis, foreign node)',
                  'no node exits; refusals counted in /diagnostics (controller, drive, planner); every '
                  'controller command finite and in the limits; collision free, goal',
                  f'{total} messages ({MALFORMED_EXAMPLES} drawn per topic, each sent {REPEAT}x) on {len(sent)} '
                  f'topics ({sum(b for _, b in sent.values())} more refused by '
                  f'rclpy); node exits {exits or "none"}; refused per node {refused}; commands finite and in '
                  f'limits: {"yes" if finite else "NO"} ({len(rec.cmd_t)}); {_figs(figs)}', ok)


#: (id, function) in the order the suite runs them; ``make faults ARGS='--only 1,13'`` selects
CATALOG = (
    ('13', f13_security),
    ('1', f1_controller_sigstop),
    ('2', f2_joint_states_lost),
    ('3', f3_proximity_lost),
    ('4', f4_planner_sigkill),
    ('5', f5_controller_sigkill),
    ('6', f6_drive_sigkill),
    ('8', f8_foreign_command_jumps),
    ('10', f10_loss),
    ('11', f11_recorder),
    ('12', f12_obstacle_burst),
    ('9', f9_protective_stop),
    ('7', f7_malformed),
)
