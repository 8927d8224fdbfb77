"""Same-run cost of ``Controller.step``: this tree's against the single-module controller of an older
commit, on the inputs of bench_controller.py, in alternating blocks.

Run: .venv/bin/python benchmarks/compare_controller_step.py [--rev 3dc392d] [--blocks 30] [--hold]

``--rev``: a commit with the controller in ``boom_core/control/controller.py`` + ``redundancy.py``
(8edcc67 .. 3dc392d: the law before it was split into units); both files are read with ``git show``
into a temporary directory and imported beside this tree's boom_core. Both controllers get the
parameters of config/boom_controller.yaml (this tree's schema + params file) and the same inputs;
their outputs are compared first (largest difference printed). ``--hold``: no setpoint (the node
benchmark's case) instead of the moving setpoint. Prints p50/p90/p99 of each and the p50 ratio.
"""
from __future__ import annotations

import argparse
import gc
import importlib
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np
from bench_controller import DT, controller_inputs
from boom_core.control.controller import Controller
from boom_core.control.params import ControllerParams
from boom_core.robot.model import load_model

ROOT = pathlib.Path(__file__).resolve().parents[1]


def old_controller(rev: str, where: pathlib.Path):
    """The controller module of ``rev`` (its redundancy module beside it)."""
    for name in ('controller', 'redundancy'):
        text = subprocess.check_output(['git', 'show', f'{rev}:src/boom_core/boom_core/control/{name}.py'],
                                       cwd=ROOT, text=True)
        text = text.replace('from boom_core.control.redundancy import', 'from old_redundancy import')
        (where / f'old_{name}.py').write_text(text)
    sys.path.insert(0, str(where))
    return importlib.import_module('old_controller')


def block(step, inputs, n: int = 500) -> np.ndarray:
    out = np.empty(n)
    for k in range(n):
        args = inputs[k % len(inputs)]
        t0 = time.perf_counter()
        step(*args)
        out[k] = time.perf_counter() - t0
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--rev', default='3dc392d')
    ap.add_argument('--blocks', type=int, default=30)
    ap.add_argument('--hold', action='store_true')
    args = ap.parse_args(argv)
    model = load_model()
    inputs = controller_inputs(model)
    if args.hold:
        inputs = [(q, qd, None, s) for q, qd, _, s in inputs]
    with tempfile.TemporaryDirectory() as tmp:
        old = old_controller(args.rev, pathlib.Path(tmp))
        params = ControllerParams.defaults()
        now_ctrl, old_ctrl = Controller(model, params), old.Controller(model, old.ControllerParams.from_dict(params.to_dict()))
        old_inputs = [(0.0, q, qd, None if sp is None else old.TcpSetpoint(sp.p, sp.R, sp.v, sp.a, sp.omega, sp.omega_dot),
                       s, DT) for q, qd, sp, s in inputs]
        now_inputs = [(q, qd, sp, s, DT) for q, qd, sp, s in inputs]
        dev = 0.0
        for a_args, b_args in zip(now_inputs, old_inputs):
            a, b = now_ctrl.step(*a_args), old_ctrl.step(*b_args)
            assert a.status.name == b.status.name
            dev = max(dev, float(np.abs(a.q_cmd - b.q_cmd).max()), float(np.abs(a.qdd_cmd - b.qdd_cmd).max()))
        print(f'inputs: {"holding (no setpoint)" if args.hold else "tracking a moving setpoint"}; '
              f'largest output difference {dev:.3g}')
        gc.collect()
        gc.freeze()
        res = {'old': [], 'now': []}
        runs = (('old', old_ctrl.step, old_inputs), ('now', now_ctrl.step, now_inputs))
        for rep in range(args.blocks):
            for name, step, ins in (runs if rep % 2 == 0 else runs[::-1]):
                res[name].append(block(step, ins))
    for name, label in (('old', f'{args.rev} step'), ('now', 'this tree step')):
        a = np.concatenate(res[name]) * 1e6
        print(f'{label:18s} p50 {np.percentile(a, 50):7.1f} us  p90 {np.percentile(a, 90):7.1f} us  '
              f'p99 {np.percentile(a, 99):7.1f} us  (n={a.size})')
    o, n = (np.concatenate(res[k]) for k in ('old', 'now'))
    ratios = [np.percentile(b, 50) / np.percentile(a, 50) for a, b in zip(res['old'], res['now'])]
    print(f'ratio this tree / {args.rev}: p50 {np.percentile(n, 50) / np.percentile(o, 50):.3f}; '
          f'median of the {len(ratios)} block ratios {np.median(ratios):.3f}')


if __name__ == '__main__':
    main()
