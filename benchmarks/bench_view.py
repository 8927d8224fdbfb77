"""CPU of the live Foxglove relay (``boom view``) on the running paper graph, against the graph's own CPU.

Starts ``boom launch --scenario paper --view view_port:=0 --no-record`` and samples the CPU time
(utime + stime of /proc/<pid>/stat) of every launched process over three windows of WINDOW s each:
1. no Foxglove client connected (the relay only watches the graph);
2. a WebSocket client subscribed to the topics of the layout foxglove/boom_layout.json (what the
   3D panel, the plots and the statuses show: frames, scene, metrics, markers, band, statuses);
3. a client subscribed to every advertised channel (every graph topic relayed, incl. the 500 Hz
   /drive/command and the 250 Hz /joint_states), reading everything.
Prints, per window, the relay's CPU [% of one core] and the sum over the graph's nodes in the same
window (same-run ratio). Usage: ``python benchmarks/bench_view.py [WINDOW_S]``.
"""
from __future__ import annotations

import asyncio
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time

import benchutil  # noqa: F401  (puts src/ on sys.path)

CLK = os.sysconf('SC_CLK_TCK')


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process [s] (0 when it is gone)."""
    try:
        with open(f'/proc/{pid}/stat', encoding='ascii') as f:
            fields = f.read().rsplit(')', 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / CLK


def window(pids: dict[str, int], seconds: float) -> dict[str, float]:
    """CPU [% of one core] of each process over ``seconds``."""
    before = {n: cpu_seconds(p) for n, p in pids.items()}
    t0 = time.monotonic()
    time.sleep(seconds)
    dt = time.monotonic() - t0
    return {n: 100.0 * (cpu_seconds(p) - before[n]) / dt for n, p in pids.items()}


async def subscribe_all(port: int, stop: threading.Event, counts: dict, only=None) -> None:
    import websockets
    async with websockets.connect(f'ws://127.0.0.1:{port}', subprotocols=['foxglove.sdk.v1'], max_size=None) as ws:
        channels, subscribed = {}, set()
        while not stop.is_set():
            try:
                frame = await asyncio.wait_for(ws.recv(), 0.2)
            except TimeoutError:
                frame = None
            if isinstance(frame, str):
                op = json.loads(frame)
                if op['op'] == 'advertise':
                    channels.update({c['id']: c['topic'] for c in op['channels']})
            elif isinstance(frame, bytes):
                counts['messages'] = counts.get('messages', 0) + 1
                counts['bytes'] = counts.get('bytes', 0) + len(frame)
            new = [cid for cid, topic in channels.items() if cid not in subscribed and (only is None or topic in only)]
            if new:
                await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                    {'id': cid, 'channelId': cid} for cid in new]}))
                subscribed |= set(new)
        counts['channels'] = len(subscribed)


def main(seconds: float = 20.0) -> int:
    proc = subprocess.Popen([sys.executable, '-m', 'boom_tools.cli', 'launch', '--scenario', 'paper', '--view',
                             'view_port:=0', '--no-record', '--duration', str(3 * seconds + 60)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    pids, port, lines = {}, None, []
    t_end = time.monotonic() + 60
    while time.monotonic() < t_end and (port is None or len(pids) < 8):
        line = proc.stdout.readline()
        lines.append(line)
        if m := re.search(r'started (\w+) \(pid (\d+)\)', line):
            pids[m.group(1)] = int(m.group(2))
        if m := re.search(r'Foxglove WebSocket on ws://127\.0\.0\.1:(\d+)', line):
            port = int(m.group(1))
    threading.Thread(target=lambda: [None for _ in proc.stdout], daemon=True).start()   # drain
    if port is None:
        print(''.join(lines[-20:]))
        return 1
    time.sleep(10.0)            # the graph is up and the motion runs
    idle = window(pids, seconds)
    from boom_tools.layout import LAYOUT_TOPICS
    results = [('no client', idle, {})]
    for name, only in (('client on the layout topics', set(LAYOUT_TOPICS)), ('client on every channel', None)):
        stop, counts = threading.Event(), {}
        client = threading.Thread(target=lambda s=stop, c=counts, o=only: asyncio.run(subscribe_all(port, s, c, o)),
                                  daemon=True)
        client.start()
        time.sleep(3.0)             # subscriptions made
        results.append((name, window(pids, seconds), counts))
        stop.set()
        client.join(10)
    proc.send_signal(signal.SIGINT)
    proc.wait(60)
    for name, w, counts in results:
        graph = sum(v for k, v in w.items() if k != 'view')
        print(f'relay CPU, {name:<28s} {w["view"]:6.1f} % of one core   graph nodes {graph:6.1f} %   '
              f'(relay / graph {w["view"] / graph:.3f})   client: {counts.get("channels", 0)} channels, '
              f'{counts.get("messages", 0) / seconds:.0f} messages/s, {counts.get("bytes", 0) / seconds / 1e3:.0f} kB/s')
        print('  per node [%]: ' + ', '.join(f'{k} {v:.1f}' for k, v in w.items()))
    return 0


if __name__ == '__main__':
    sys.exit(main(*[float(a) for a in sys.argv[1:]]))
