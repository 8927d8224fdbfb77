"""``make faults``: run the fault catalog against the live graph, print the table, write docs/reliability.md.

    python -m boom_tools.faults.runner [--only 1,13] [--out bags/faults] [--doc docs/reliability.md]

Each fault starts its own graph (``boom launch`` of the paper scenario, recorded) in a ROS domain
of 30-39, injects the fault, judges the recording (:mod:`boom_tools.faults.catalog`). Exit code 0
only if every fault that ran passed.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import platform
import sys
import time
import traceback

from boom_tools.faults.catalog import CATALOG, Context, Result



def verdict(r: Result) -> str:
    return 'not run' if r.passed is None else ('PASS' if r.passed else 'FAIL')


def table(results: list[Result]) -> str:
    lines = ['| fault | expected | observed | verdict |', '|---|---|---|---|']
    for r in results:
        cells = [c.replace('|', '/').replace('\n', ' ') for c in (r.fault, r.expected, r.observed)]
        lines.append(f'| {cells[0]} | {cells[1]} | {cells[2]} | {verdict(r)} |')
    return '\n'.join(lines)


def document(results: list[Result], command: str, started: str, minutes: float) -> str:
    load = ' '.join(f'{x:.1f}' for x in os.getloadavg())
    return f'''# Reliability: the fault suite

`make faults` (`python -m boom_tools.faults.runner`, not part of `make test`) injects each fault
into the live node graph of the paper scenario (`boom launch`, one process per node, recorded to
MCAP), judges the recording with the metrics of `boom report` (collisions below the safety margin,
goal reached, TCP tracking) plus the streams the fault concerns (statuses, commands, joint states,
/diagnostics counters), and writes this file. How each fault is injected and judged:
`src/boom_tools/boom_tools/faults/catalog.py`; recordings and launcher logs in `bags/faults/`.

- Nodes killed with SIGKILL run with `respawn` instead of `on_exit: shutdown` (a copy of the launch
  file, `bags/faults/<fault>.launch.yaml`); the drive of fault 6 keeps its state in a `state_file`.
- Lost and lossy topics: the publisher is remapped to `/faults/<topic>_raw`, a relay in the runner
  forwards it to the real topic and drops what the fault says.
- "command step": the largest change between consecutive /drive/command set points relative to the
  velocity limit in their stamp difference (1.0 = a joint at its limit; a jump is far above).

What the nodes do about these faults (each with its focused test):

- enforced DDS security: every node (`boom_ros.node_utils.run_node`) and `boom launch/record/replay/view/demo`
  refuse to start with one line (`security_refusal`; tests/test_node_utils.py);
- a killed node: the launcher keeps its shared-memory segments until the graph stops (removed at
  once, the live peers were cut off the respawned process; tests/test_launcher.py);
- a restarted planner lets the controller finish the trajectory it follows, then reports DONE at the
  goal or plans from the measured state; it replans when a restarted controller holds without its
  plan (`resume_decision`; tests/test_planner_node.py);
- a restarted controller refuses a first trajectory that does not start within `max_start_offset`
  of the measured TCP (its predecessor's latched plan) and holds (tests/test_controller_node_plan.py);
- the drive can keep its state in a memory-mapped `state_file` that a respawned drive resumes from
  (`boom_core.plant.persist`; tests/test_state_file.py);
- the recorder stops a file the OS refuses (ENOSPC) with one message and goes on (tests/test_mcap.py);
- the planner applies the `/obstacles` arrays queued since its last tick at once
  (`coalesce_marker_arrays`; tests/test_obstacle_msgs.py);
- foreign /drive/command set points farther from the last accepted command than the actuators can
  move in the time since are dropped and counted (`boom_ros.plausibility`, `commands_implausible`);
- the controller counts a malformed message and keeps the last valid one ageing (no brake per
  refused message: garbage interleaved with the real stream neither brakes nor moves the boom;
  tests/test_controller_node.py);
- a path tolerance stop starts its brake from the measured state (a drive that did not follow does
  not lurch to commands up to max_lead ahead when it works again), the planner plans again from the
  measured state once the boom is at rest (at most 3 times per task, then UNREACHABLE), and the
  controller follows that plan at once (tests/test_controller_node_plan.py, tests/test_planner_node.py);
- fault 7's foreign node is its own process (drawing hypothesis examples in the runner held the GIL
  against the runner's command relay: the drive timed out on commands delayed by more than 100 ms).

Run `{command}` at {started} UTC, {minutes:.0f} min, {platform.node()}, {os.cpu_count()} cores, load
average at the end {load} (other sessions share the machine: timing figures are noisy).

{table(results)}
'''


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--only', default='', help='comma-separated fault ids (default: all)')
    ap.add_argument('--out', default='bags/faults', help='recordings and logs [bags/faults]')
    ap.add_argument('--doc', default='docs/reliability.md', help="the document written ('' : none)")
    a = ap.parse_args(argv)
    only = {x.strip() for x in a.only.split(',') if x.strip()}
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    ctx = Context(pathlib.Path(a.out).resolve(), 29)
    ctx.out_dir.mkdir(parents=True, exist_ok=True)
    started = time.strftime('%Y-%m-%d %H:%M', time.gmtime())
    t_start = time.monotonic()
    results: list[Result] = []
    for fid, fn in CATALOG:
        if only and fid not in only:
            continue
        print(f'=== fault {fid}: {fn.__name__}', flush=True)
        t = time.monotonic()
        try:
            got = fn(ctx)
        except Exception as exc:   # noqa: BLE001 - a fault whose run broke is a FAIL row, the suite goes on
            traceback.print_exc()
            got = Result(f'{fid} {fn.__name__}', '-', f'the run broke: {type(exc).__name__}: {exc}', False)
        for r in got if isinstance(got, list) else [got]:
            results.append(r)
            print(f'  {verdict(r)}: {r.fault}: {r.observed} ({time.monotonic() - t:.0f} s)', flush=True)
    print(table(results))
    command = 'make faults' + (f" ARGS='--only {a.only}'" if only else '')
    if a.doc:
        pathlib.Path(a.doc).write_text(document(results, command, started, (time.monotonic() - t_start) / 60))
        print(f'wrote {a.doc}')
    return 0 if all(r.passed is not False for r in results) else 1


if __name__ == '__main__':
    sys.exit(main())
