"""Where the controller node's 500 Hz tick goes: its own calls timed inside bench_controller's node loop.

Run: .venv/bin/python benchmarks/profile_controller_tick.py [rate]

Wraps ``Controller.step``, ``InverseDynamics.effort``, ``command_bytes``, ``Publisher.publish`` and
the node's ``_take_inputs``, ``_inputs``, ``_now``, ``_publish_slow`` and ``_step`` (the whole tick
but the lock) with a ``perf_counter`` pair each, then runs :func:`bench_controller.bench_node` (the
node holding, inputs kept fresh: every tick runs the full step and publishes). Prints p50 and mean
per call. The wrappers add ~1 us per call; read the figures as shares of ``_step``. Inside the loop
a call costs more than in a tight loop (command_bytes 9 us tight, ~25 us here): between two ticks
other threads and processes run and the caches are cold.
"""
from __future__ import annotations

import sys
import time
from collections import defaultdict

import bench_controller
import boom_controller_node.controller_node as node_mod
import numpy as np
from boom_core.control.controller import Controller
from boom_core.control.inverse_dynamics import InverseDynamics
from boom_core.robot.model import load_model
from rclpy.publisher import Publisher

TIMES: dict[str, list[float]] = defaultdict(list)


def _timed(owner, name: str) -> None:
    inner = getattr(owner, name)

    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        out = inner(*args, **kwargs)
        TIMES[name].append(time.perf_counter() - t0)
        return out
    setattr(owner, name, wrapper)


def main(argv=()) -> dict:
    rate = float(argv[0]) if argv else 500.0
    _timed(Controller, 'step')
    _timed(InverseDynamics, 'effort')
    _timed(node_mod, 'command_bytes')
    _timed(Publisher, 'publish')
    for name in ('_take_inputs', '_inputs', '_now', '_publish_slow', '_step'):
        _timed(node_mod.ControllerNode, name)
    print(bench_controller.machine_line())
    bench_controller.bench_node(load_model(), rate)
    out = {}
    for name, values in sorted(TIMES.items(), key=lambda kv: -np.median(kv[1])):
        v = np.array(values) * 1e6
        out[name] = float(np.median(v))
        print(f'{name:16s} calls {len(v):6d}   p50 {np.median(v):7.1f} us   mean {v.mean():7.1f} us')
    return out


if __name__ == '__main__':
    main(sys.argv[1:])
