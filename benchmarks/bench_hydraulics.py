"""12-actuator electro-hydraulic drive model at 1 kHz: simulated seconds per wall second.

Three ways of integrating one simulated second (1000 fixed steps):
``advance(1 s)`` in one call, the node's pattern (250 calls of 4 ms, a fresh
command each), and the baseline measured in the same run: 1000 calls of
``step()`` (one frozen state per step). Goal: >= 50x real time for the node
pattern. Run: .venv/bin/python benchmarks/bench_hydraulics.py

The ``dynamic`` plant (rigid-body boom + two-chamber hydraulics + force control, 1 kHz) in the node's
pattern: 250 ``advance(4 ms)`` calls per simulated second, a fresh command with feedforward effort
each, measure() after each call; goal >= 5x real time (at most a fifth of a core).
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
from boom_core.control.inverse_dynamics import InverseDynamics
from boom_core.plant.registry import make_plant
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
    # dynamic plant: commands near home (a small motion with the inverse-dynamics feedforward)
    plant = make_plant('dynamic', model, model.q_home)
    inverse = InverseDynamics(model)
    near = [np.clip(model.q_home + 0.02 * span * np.sin(0.05 * k + np.arange(12)), model.q_min, model.q_max)
            for k in range(250)]
    dyn_cmds = [DriveCommand(q=q, qd=np.zeros(12), qdd=np.zeros(12),
                             effort=inverse.effort(q, np.zeros(12), np.zeros(12))) for q in near]

    def dynamic_node_pattern():
        plant.reset(model.q_home)
        for c in dyn_cmds:
            plant.advance(c, 0.004)
            plant.measure()

    res['dynamic_node_4ms'] = report('dynamic plant: advance(4 ms) + measure() x 250',
                                     time_calls(dynamic_node_pattern, 5, 1))
    dyn_rt = 1e6 / res['dynamic_node_4ms']['p50']
    print(f'dynamic plant real-time factor: median {dyn_rt:.1f}x (p99 wall -> '
          f'{1e6 / res["dynamic_node_4ms"]["p99"]:.1f}x); goal >= 5x: {"met" if dyn_rt >= 5 else "NOT met"}')
    return res


if __name__ == '__main__':
    main()
