"""12-actuator electro-hydraulic drive model at 1 kHz: simulated seconds per wall second.

Three ways of integrating one simulated second (1000 fixed steps):
``advance(1 s)`` in one call, the node's pattern (250 calls of 4 ms, a fresh
command each), and the baseline measured in the same run: 1000 calls of
``step()`` (one frozen state per step). Goal: >= 50x real time for the node
pattern. Run: .venv/bin/python benchmarks/bench_hydraulics.py

The ``dynamic`` plant: benchmarks/bench_dynamics.py.
"""
import numpy as np
from benchutil import machine_line, report, time_calls
from boom_core.plant.kinematic import (
    DriveCommand,
    advance,
    initial_state,
    load_drive_params,
    step,
)
from boom_core.robot.model import load_model

REPEATS = 40


def main() -> dict:
    model = load_model()
    params = load_drive_params(model=model)
    rng = np.random.default_rng(0)
    span = np.asarray(model.q_max) - model.q_min
    targets = model.q_min + rng.uniform(0.1, 0.9, size=(250, 12)) * span
    commands = [DriveCommand(q=t, qd=0.05 * rng.standard_normal(12), qdd=np.zeros(12)) for t in targets]
    state0 = initial_state(params, model.q_home)

    def one_call():
        advance(state0, commands[0], params, 1.0)

    def node_pattern():
        s = state0
        for c in commands:
            s = advance(s, c, params, 0.004)

    def per_step():
        s = state0
        c = commands[0]
        for _ in range(1000):
            s = step(s, c, params)

    print(machine_line())
    print('per simulated second (1000 steps of 1 ms, 12 actuators):')
    res = {'advance_1s': report('advance(1 s), one call', time_calls(one_call, REPEATS, 3)),
           'node_4ms': report('advance(4 ms) x 250 (node at 250 Hz)', time_calls(node_pattern, REPEATS, 3)),
           'step_x1000': report('baseline: step() x 1000', time_calls(per_step, REPEATS, 3))}
    base = res['step_x1000']['p50']
    for key, s in res.items():
        rt = 1e6 / s['p50']
        rt99 = 1e6 / s['p99']
        print(f'{key:<12s} real-time factor: median {rt:7.1f}x  (p99 wall -> {rt99:7.1f}x)  '
              f'speed-up vs step() x1000: {base / s["p50"]:5.2f}')
    node_rt = 1e6 / res['node_4ms']['p50']
    print(f'goal >= 50x real time (node pattern): {"met" if node_rt >= 50 else "NOT met"} ({node_rt:.0f}x)')
    return res


if __name__ == '__main__':
    main()
