"""Issue 13's acceptance table: the README's demo (`boom demo`, paper scenario, the whole node graph)
several times on a quiet machine and several times next to a CPU hog busy-looping on one of the cores.

Run: .venv/bin/python benchmarks/bench_demo_acceptance.py [--runs N] [--only quiet|hog] [--keep DIR]

Each run is ``python -m boom_tools.demo`` in a fresh ROS domain with its own output directory; its
figures are the JSON summary ``boom report`` writes next to the recording (tracking against the
followed setpoint during the motion, collisions below the safety margin, goal reached) and the
controller's STALE_INPUT episodes counted in the recording's statuses. The hog is one child process
spinning in pure Python, pinned to the last core where the OS allows it. Bounds (issue 13): quiet
RMS <= 5 mm and max <= 20 mm, hog RMS <= 10 mm and max <= 40 mm, both collision free at the goal.
"Quiet" means nothing else of this script runs; other work on the machine is not controlled: the
machine line printed first says what the load average was.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import pathlib
import random
import subprocess
import sys
import tempfile
import time

from benchutil import machine_line

ROOT = pathlib.Path(__file__).resolve().parent.parent
BOUNDS = {'quiet': (5.0, 20.0), 'hog': (10.0, 40.0)}      # RMS, max [mm]


def _hog() -> None:
    try:
        os.sched_setaffinity(0, {max(os.sched_getaffinity(0))})
    except (AttributeError, OSError):
        pass
    while True:
        pass


def run_demo(out: pathlib.Path) -> dict:
    """One `boom demo` into ``out``; its summary JSON plus the wall time, the exit code and the count of
    the controller's STALE_INPUT episodes."""
    env = {**os.environ, 'ROS_DOMAIN_ID': str(random.randint(140, 200)),
           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, '-m', 'boom_tools.demo', '--output-dir', str(out)], env=env,
                       cwd=ROOT, capture_output=True, text=True, timeout=900)
    wall = time.monotonic() - t0
    found = sorted(out.glob('paper_*.json'))
    summary = json.loads(found[-1].read_text()) if found else {}
    stale = summary.get('statuses', {}).get('boom_controller', {}).get('STALE_INPUT', 0)
    return {**summary, 'exit': p.returncode, 'wall_s': wall, 'stale': stale,
            'passed': 'DEMO PASSED' in p.stdout}


def row(kind: str, i: int, r: dict) -> tuple[str, bool]:
    rms_b, max_b = BOUNDS[kind]
    rms, mx = 1e3 * r.get('tracking_rms_m', float('nan')), 1e3 * r.get('tracking_max_m', float('nan'))
    ok = (r.get('collision_samples', 1) == 0 and r.get('goal_reached', False) and rms <= rms_b and mx <= max_b)
    return (f'| {kind} {i} | {r.get("collision_samples", "-")} | {r.get("goal_reached", "-")} | {rms:.2f} | '
            f'{mx:.2f} | {r.get("orientation_tracking_max_deg", float("nan")):.3f} | '
            f'{r.get("duration_ratio", float("nan")):.3f} | {r.get("min_boom_clearance_m", float("nan")):.3f} | '
            f'{r["stale"]} | {r["wall_s"]:.0f} | {"PASS" if ok else "FAIL"} |'), ok


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=3, help='runs per condition [3]')
    ap.add_argument('--only', choices=('quiet', 'hog'), default=None)
    ap.add_argument('--keep', type=pathlib.Path, default=None,
                    help='keep each run\'s recording and summary under this directory (default: a temporary one)')
    a = ap.parse_args()
    print(machine_line(), f'load average {os.getloadavg()[0]:.1f}', flush=True)
    lines = ['| run | collisions | goal | RMS mm | max mm | orient. max deg | duration ratio | '
             'min clearance m | STALE_INPUT | wall s | verdict |', '|---|---|---|---|---|---|---|---|---|---|---|']
    all_ok = True
    with tempfile.TemporaryDirectory(prefix='boom_accept_') as scratch:
        tmp = a.keep if a.keep is not None else pathlib.Path(scratch)
        for kind in ('quiet', 'hog'):
            if a.only and kind != a.only:
                continue
            hog = multiprocessing.Process(target=_hog, daemon=True) if kind == 'hog' else None
            if hog is not None:
                hog.start()
            try:
                for i in range(1, a.runs + 1):
                    r = run_demo(pathlib.Path(tmp) / f'{kind}{i}')
                    line, ok = row(kind, i, r)
                    all_ok &= ok
                    lines.append(line)
                    print(line, f'(load {os.getloadavg()[0]:.1f})', flush=True)
            finally:
                if hog is not None:
                    hog.terminate()
                    hog.join()
    print('\n' + '\n'.join(lines))
    print(f'\nbounds: quiet RMS <= {BOUNDS["quiet"][0]} mm, max <= {BOUNDS["quiet"][1]} mm; '
          f'hog RMS <= {BOUNDS["hog"][0]} mm, max <= {BOUNDS["hog"][1]} mm; {"all PASS" if all_ok else "NOT all pass"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
