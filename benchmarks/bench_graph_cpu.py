"""CPU the whole demo graph uses: every node, the recorder and the demo's monitor, per process.

Run: .venv/bin/python benchmarks/bench_graph_cpu.py [--duration S] [--window A B] [--runs N]

Starts ``boom demo --scenario paper --duration S`` (every node of config/launch.yaml at the rates of
the shipped params files, the launcher's recorder, the demo's live monitor) in a fresh ROS domain and
reads utime + stime of every process of its tree from /proc every 0.5 s. The figure of a process is
its CPU time between A and B s after the start (the graph is up by A; the report the demo draws
after S is outside the window) divided by B - A: percent of one core. Goal: total <= 100 %.
Other work on the machine does not enter the figures (they are CPU times, not load), but it makes
the nodes' own work slower (cache, frequency) and brakes on stale inputs change what they do.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import random
import subprocess
import sys
import tempfile
import time

from benchutil import machine_line

ROOT = pathlib.Path(__file__).resolve().parent.parent
TICK = os.sysconf('SC_CLK_TCK')
LABELS = (('hydraulic_drive_sim', 'drive'), ('proximity_sensor_sim', 'proximity'),
          ('boom_controller_node', 'controller'), ('boom_planner_node', 'planner'),
          ('obstacle_publisher', 'obstacles'), ('joy_teleop', 'joy'), ('cli launch', 'launcher + recorder'),
          ('boom_tools.demo', 'demo + monitor'))


def _procs() -> dict[int, tuple[int, float, str]]:
    """{pid: (ppid, cpu seconds, cmdline)} of every readable process."""
    out = {}
    for d in os.listdir('/proc'):
        if not d.isdigit():
            continue
        try:
            with open(f'/proc/{d}/stat') as f:
                stat = f.read()
            with open(f'/proc/{d}/cmdline') as f:
                cmd = f.read().replace('\0', ' ')
        except OSError:
            continue
        r = stat.rsplit(')', 1)[1].split()
        out[int(d)] = (int(r[1]), (int(r[11]) + int(r[12])) / TICK, cmd)
    return out


def _tree(procs, root: int) -> dict[int, tuple[float, str]]:
    def under(pid):
        while pid in procs and pid > 1:
            if pid == root:
                return True
            pid = procs[pid][0]
        return False
    return {pid: (cpu, cmd) for pid, (_, cpu, cmd) in procs.items() if under(pid)}


def label(cmd: str) -> str:
    for key, name in LABELS:
        if key in cmd:
            return name
    return cmd[:60]


def measure(duration: float, window: tuple[float, float]) -> dict[str, float]:
    """{process label: percent of one core} over ``window`` of one demo run."""
    env = {**os.environ, 'ROS_DOMAIN_ID': str(random.randint(100, 200)),
           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    out_dir = tempfile.mkdtemp(prefix='bench_graph_')
    proc = subprocess.Popen([sys.executable, '-m', 'boom_tools.demo', '--scenario', 'paper', '--duration',
                             str(duration), '--output-dir', out_dir], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.monotonic()
    first = last = None
    try:
        while proc.poll() is None:
            t = time.monotonic() - t0
            if first is None and t >= window[0]:
                first = _tree(_procs(), proc.pid)
            if first is not None and t <= window[1]:
                last = (_tree(_procs(), proc.pid), t)
            if t > window[1]:
                break
            time.sleep(0.5)
    finally:
        proc.wait(timeout=duration + 120)
    if first is None or last is None:
        raise RuntimeError('the demo ended before the measurement window')
    snap, t_end = last
    span = t_end - window[0]
    shares: dict[str, float] = {}
    for pid, (cpu, cmd) in snap.items():
        if pid in first:
            shares[label(cmd)] = shares.get(label(cmd), 0.0) + 100.0 * (cpu - first[pid][0]) / span
    return shares


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=45.0)
    ap.add_argument('--window', type=float, nargs=2, default=(10.0, 40.0))
    ap.add_argument('--runs', type=int, default=1)
    a = ap.parse_args(argv)
    print(machine_line())
    runs = [measure(a.duration, tuple(a.window)) for _ in range(a.runs)]
    names = sorted({k for r in runs for k in r}, key=lambda k: -max(r.get(k, 0.0) for r in runs))
    print(f'CPU per process, % of one core, {a.window[0]:.0f}-{a.window[1]:.0f} s of `boom demo --scenario paper`:')
    for k in names:
        print(f'  {k:<24s}' + ''.join(f'{r.get(k, 0.0):7.1f}' for r in runs))
    totals = [sum(r.values()) for r in runs]
    print(f'  {"total":<24s}' + ''.join(f'{t:7.1f}' for t in totals) + '   (goal <= 100)')
    return {'runs': runs, 'totals': totals}


if __name__ == '__main__':
    main(sys.argv[1:])
