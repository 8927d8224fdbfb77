"""The paper scenario's closed loop on a graph run's recorded timing (not the lockstep's regular ticks).

Usage: .venv/bin/python tools/replay_timing.py [--timing FILE] [--duration S] [--shift S] [--unfiltered]

The timing file (default tests/data/fault12_timing.npz, from the fault-12 recording in which beta2
swung, docs/reliability.md) holds int32 arrays (n, 2) [us] ``cmd``, ``js``, ``prox``: the header stamp
of each /drive/command, /joint_states and /proximity message relative to the first command, and its
receipt delay (the recorder's log time minus the stamp). Simulation time is that time minus
``--shift`` (0.5 s: the recorded first trajectory started 0.7 s after the first command, the
simulated planner's 0.2 s after its start). The model of the graph: boom_core.simulation.recorded_timing.

Prints the largest |qd| / qd_max per joint, the statuses, and per 2 s the largest TCP error and
beta2's velocity amplitude in 12-25 Hz (its hydraulic mode unloaded). ``--unfiltered``: the drives
without the acceleration feedforward filter (``accel_feedforward_time`` 0, docs/drives.md).
"""
from __future__ import annotations

import argparse
import dataclasses
import pathlib

import numpy as np

from boom_core.plant.dynamic import DynamicPlant
from boom_core.plant.registry import make_plant
from boom_core.robot.model import JOINT_NAMES, load_model
from boom_core.simulation.lockstep import node_parameters
from boom_core.simulation.recorded_timing import mode_amplitude, replay_timing
from boom_core.world.scenario import load_scenario

ROOT = pathlib.Path(__file__).resolve().parents[1]
BETA2 = JOINT_NAMES.index('beta2')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--timing', type=pathlib.Path, default=ROOT / 'tests' / 'data' / 'fault12_timing.npz')
    ap.add_argument('--duration', type=float, default=30.0)
    ap.add_argument('--shift', type=float, default=0.5)
    ap.add_argument('--unfiltered', action='store_true')
    args = ap.parse_args(argv)
    model = load_model()
    plant = None
    if args.unfiltered:
        shipped = make_plant(node_parameters('hydraulic_drive_sim')['plant'], model, model.q_home)
        plant = DynamicPlant(model, dataclasses.replace(shipped.params, accel_feedforward_time=0.0), model.q_home)
    res = replay_timing(model, load_scenario('paper', model), np.load(args.timing), args.duration, args.shift, plant)
    print('max |qd| / qd_max:', ' '.join(f'{n} {r:.2f}' for n, r in zip(JOINT_NAMES, res.peak)))
    print('statuses (ticks):', res.statuses)
    t, e = res.errors[:, 0], res.errors[:, 1]
    tv = res.velocities[:, 0]
    for w0 in np.arange(0.0, min(args.duration, tv[-1]) - 1.0, 2.0):
        b, w = (tv >= w0) & (tv < w0 + 2.0), (t >= w0) & (t < w0 + 2.0)
        print(f'{w0:4.0f}-{w0 + 2:2.0f} s: TCP error max {1e3 * e[w].max() if w.any() else float("nan"):7.1f} mm, '
              f'beta2 12-25 Hz {mode_amplitude(tv[b], res.velocities[b, 1 + BETA2]):.4f} rad/s')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
