"""The ``dynamic`` plant's real-time factor in the drive node's pattern, and the controller step with
the inverse-dynamics feedforward against the step without it (same run).

Run: .venv/bin/python benchmarks/bench_dynamics.py [plant] [controller]

* plant: one simulated second as the drive node integrates it - ``rate`` (the drive schema's, 250 Hz)
  calls of ``advance(1 / rate)`` + ``measure()``, each with a fresh command (a smooth motion of all
  12 actuators about home with its inverse-dynamics effort, 500 kg at the tool); the shipped
  ``mechanics_refresh`` (config/drives.yaml) and, as the same-run baseline, the mechanics at every
  step (``mechanics_refresh: 1``). Goal: >= 5x real time (at most a fifth of a core);
* controller: ``Controller.step`` on the inputs of bench_controller (a moving setpoint, a sphere
  near the boom) with and without ``InverseDynamics.effort`` of its command, in alternating blocks
  (the shared machine's load drifts); the ratio of the medians.
"""
from __future__ import annotations

import dataclasses
import math
import sys
import time

import numpy as np
from bench_controller import DT, controller_inputs
from benchutil import machine_line, report, time_calls
from boom_core.config.schema import load_schema
from boom_core.control.controller import Controller
from boom_core.control.inverse_dynamics import InverseDynamics
from boom_core.plant.base import DriveCommand
from boom_core.plant.dynamic import DynamicPlant
from boom_core.plant.hydraulics import load_hydraulic_params
from boom_core.robot.model import Payload, load_model


def bench_plant(model) -> dict:
    rate = float(load_schema('hydraulic_drive_sim').default('rate'))
    period = 1.0 / rate
    payload = Payload(500.0, model.tcp_offset)
    inverse = InverseDynamics(model, payload)
    amp = 0.05 * (np.asarray(model.q_max) - model.q_min)
    commands = []
    for k in range(int(round(rate))):
        t, w = k * period, 2.0 * math.pi * 0.5
        q = model.q_home + amp * (1.0 - math.cos(w * t)) / 2.0
        qd = amp * w * math.sin(w * t) / 2.0
        qdd = amp * w * w * math.cos(w * t) / 2.0
        commands.append(DriveCommand(q, qd, qdd, inverse.effort(q, qd, qdd)))
    params = load_hydraulic_params(model=model)
    res = {}
    for label, p in (('shipped', params), ('every_step', dataclasses.replace(params, mechanics_refresh=1))):
        plant = DynamicPlant(model, p, model.q_home, payload=payload)

        def one_second(plant=plant):
            plant.reset(model.q_home)
            for c in commands:
                plant.advance(c, period)
                plant.measure()

        res[label] = report(f'dynamic plant, mechanics_refresh {p.mechanics_refresh}: '
                            f'{len(commands)} x (advance({period * 1e3:g} ms) + measure())',
                            time_calls(one_second, 15, 1))
        # CPU time of this process per simulated second: the core fraction the drive node needs,
        # less sensitive to the shared machine's load than the wall time
        cpu0 = time.process_time()
        for _ in range(5):
            one_second()
        res[label]['cpu_s'] = (time.process_time() - cpu0) / 5
    for label, s in res.items():
        print(f'{label:<11s} real-time factor: median {1e6 / s["p50"]:5.1f}x (p99 wall -> {1e6 / s["p99"]:5.1f}x); '
              f'CPU {s["cpu_s"] * 1e3:.0f} ms per simulated s = {1.0 / s["cpu_s"]:.1f}x real time on one core')
    rt = 1e6 / res['shipped']['p50']
    print(f'speed-up of the shipped refresh over every step: {res["every_step"]["p50"] / res["shipped"]["p50"]:.2f}x')
    cpu_rt = 1.0 / res['shipped']['cpu_s']
    print(f'goal >= 5x real time (<= 0.2 core): wall {"met" if rt >= 5 else "NOT met"} ({rt:.1f}x), '
          f'CPU time {"met" if cpu_rt >= 5 else "NOT met"} ({cpu_rt:.1f}x, {1.0 / cpu_rt:.2f} core)')
    return res


def bench_inverse_dynamics(model, blocks: int = 6, per_block: int = 1000) -> dict:
    inputs = controller_inputs(model)
    inverse = InverseDynamics(model, Payload(500.0, model.tcp_offset))
    ctrl = Controller(model)
    i = [0]

    def without():
        k = i[0] = (i[0] + 1) % len(inputs)
        q, qd, sp, sensors = inputs[k]
        return ctrl.step(q, qd, sp, sensors, DT)

    def with_id():
        out = without()
        return inverse.effort(out.q_cmd, out.qd_cmd, out.qdd_cmd)

    samples = {'without': [], 'with': []}
    for _ in range(blocks):
        samples['without'].append(time_calls(without, per_block))
        samples['with'].append(time_calls(with_id, per_block))
    res = {k: report(f'controller step {k} inverse dynamics', np.concatenate(v)) for k, v in samples.items()}
    print(f'same-run ratio (with / without, medians): {res["with"]["p50"] / res["without"]["p50"]:.3f}')
    return res


def main(argv) -> dict:
    model = load_model()
    print(machine_line())
    out = {}
    if not argv or 'plant' in argv:
        out['plant'] = bench_plant(model)
    if not argv or 'controller' in argv:
        out['controller'] = bench_inverse_dynamics(model)
    return out


if __name__ == '__main__':
    main(sys.argv[1:])
