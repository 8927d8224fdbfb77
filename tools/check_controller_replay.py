"""Replay recorded controller inputs into today's controller and rerun the scenarios' lockstep runs.

Usage: .venv/bin/python tools/check_controller_replay.py [--recordings DIR] [--no-lockstep] [scenario ...]

The recordings (issue 12 baseline, made on main before the refactor by record_controller_io.py) are
``DIR/<scenario>.pkl``: a pickled list of ``('step', (t, q, qd, setpoint, sensors, dt), out)``, one per
``Controller.step`` call of the scenario's lockstep run, with ``setpoint`` None or
``('sp', [p, R, v, a, omega, omega_dot])``, ``sensors`` None or ``('sd', {distance, vector, obstacle_id,
flags})`` and ``out`` a dict of status (ControlStatus name), q, qd, qdd (the command), min_distance and
task_scale; and ``DIR/<scenario>_summary.json``, the RunSummary of that run.

1. Every recorded step is fed in order into one Controller with the parameters of
   config/boom_controller.yaml (schema + params file, as the lockstep and the node use them) but
   the recording's TCP PD gains (``RECORDED_GAINS``; both steps); each
   output is compared with the recorded one: status equal, q/qd/qdd/task_scale/min_distance within
   ``--tol`` (default 1e-9). Steps that differ are listed (first ones, with the largest deviation).
2. Unless ``--no-lockstep``: the scenario's lockstep run (kinematic plant, default_sim_setup) is rerun
   and its RunSummary compared with the recorded one: lengths [m] within 1e-5 (0.01 mm), times [s]
   within 1e-3, angles [deg] within 1e-3 (NaN, e.g. the duration of a goal never reached, equals
   NaN), counts and texts equal.

Exit code 0 when everything agrees, 1 otherwise. A tool (slow: the five lockstep runs take minutes),
not a test; tests/test_controller_replay.py replays a short recorded prefix.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import pathlib
import pickle
import sys
import time

import numpy as np
from boom_core.control.controller import Controller
from boom_core.control.params import ControllerParams
from boom_core.geometry.tcp_state import TcpState
from boom_core.robot.kinematics import Kinematics
from boom_core.robot.model import load_model
from boom_core.simulation.lockstep import default_sim_setup, goal_pose, node_parameters, run_scenario
from boom_core.simulation.metrics import summarize
from boom_core.world.proximity import SensorDistances
from boom_core.world.scenario import load_scenario

SCENARIOS = ('paper', 'power_line', 'sudden_obstacle', 'tree_facade', 'goal_in_obstacle')
#: summary fields compared with a tolerance (unit -> tolerance); all others must be equal
_LENGTH_TOL, _TIME_TOL, _ANGLE_TOL = 1e-5, 1e-3, 1e-3


def recorded_inputs(entry) -> tuple:
    """(q, qd, setpoint, sensors, dt) of one recorded step as today's controller takes them."""
    _, (_t, q, qd, sp, sd, dt), _ = entry
    setpoint = None if sp is None else TcpState(_t, *sp[1])
    sensors = None if sd is None else SensorDistances(**sd[1])
    return q, qd, setpoint, sensors, dt


def deviation(out, rec: dict) -> float:
    """Largest absolute difference of the command, task scale and min distance (inf: status or
    min_distance presence differs)."""
    if out.status.name != rec['status'] or (out.min_distance is None) != (rec['min_distance'] is None):
        return float('inf')
    dev = max(float(np.abs(out.q_cmd - rec['q']).max()), float(np.abs(out.qd_cmd - rec['qd']).max()),
              float(np.abs(out.qdd_cmd - rec['qdd']).max()), abs(out.task_scale - rec['task_scale']))
    if out.min_distance is not None:
        dev = max(dev, abs(out.min_distance - rec['min_distance']))
    return dev


#: the TCP PD gains the recording was made with (the defaults then, no rest blend; now 16 / 8 blended to 4 / 4 at rest)
RECORDED_GAINS = {'kp': [4.0] * 6, 'kd': [4.0] * 6, 'rest_gain_fraction': 1.0}


def controller_params() -> ControllerParams:
    """Today's parameters with the recording's PD gains."""
    values = node_parameters('boom_controller')
    return ControllerParams.from_dict({k: values[k] for k in ControllerParams.names()} | RECORDED_GAINS)


def replay(model, records: list, tol: float) -> dict:
    """Feed every step into one controller; {'steps', 'worst', 'bad': [(index, deviation), ...]}."""
    ctrl = Controller(model, controller_params())
    worst, bad = 0.0, []
    for k, entry in enumerate(records):
        out = ctrl.step(*recorded_inputs(entry))
        dev = deviation(out, entry[2])
        worst = max(worst, dev)
        if not dev <= tol:
            bad.append((k, dev, out.status.name, entry[2]['status']))
    return {'steps': len(records), 'worst': worst, 'bad': bad}


def _tolerance(key: str) -> float | None:
    if key.endswith('_m') or key.endswith('_mps'):
        return _LENGTH_TOL
    if key.endswith('_s'):
        return _TIME_TOL
    if key.endswith('_deg'):
        return _ANGLE_TOL
    if key == 'duration_ratio':
        return 1e-4
    return None


def compare_summary(now: dict, before: dict) -> list[str]:
    """The summary fields that differ beyond their tolerance (text lines)."""
    problems = []
    for key, old in before.items():
        new = now.get(key)
        tol = _tolerance(key)
        if tol is not None and isinstance(old, (int, float)) and isinstance(new, (int, float)) \
                and not isinstance(old, bool):
            if not (abs(new - old) <= tol or (math.isnan(new) and math.isnan(old))):
                problems.append(f'{key}: {new!r} vs recorded {old!r} (tolerance {tol})')
        elif new != old:
            problems.append(f'{key}: {new!r} vs recorded {old!r}')
    return problems


def lockstep_summary(model, name: str) -> dict:
    scenario = load_scenario(name, model)
    setup = default_sim_setup(model)
    setup['controller_params'] = controller_params()
    result = run_scenario(model, scenario, **setup)
    gp, gr = goal_pose(model, scenario, Kinematics(model))
    s = summarize(model, result.log, gp, gr, scenario.safety_margin, allowed_contacts=scenario.allowed_contacts)
    return {k: (v if isinstance(v, (int, float, str, bool, type(None))) else str(v))
            for k, v in dataclasses.asdict(s).items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('scenarios', nargs='*', default=list(SCENARIOS))
    ap.add_argument('--recordings', default='/work/baseline', help='directory of <scenario>.pkl (default %(default)s)')
    ap.add_argument('--tol', type=float, default=1e-9)
    ap.add_argument('--no-lockstep', action='store_true', help='replay only')
    args = ap.parse_args(argv)
    model = load_model()
    root = pathlib.Path(args.recordings)
    ok = True
    for name in args.scenarios:
        t0 = time.perf_counter()
        with open(root / f'{name}.pkl', 'rb') as fh:
            records = pickle.load(fh)
        res = replay(model, records, args.tol)
        line = (f'{name}: replay {res["steps"]} steps, largest deviation {res["worst"]:.3g}, '
                f'{len(res["bad"])} beyond {args.tol:g}')
        print(line + f' ({time.perf_counter() - t0:.0f} s)', flush=True)
        for k, dev, now, then in res['bad'][:20]:
            print(f'    step {k}: deviation {dev:.3g}, status {now} (recorded {then})')
        ok &= not res['bad']
        if args.no_lockstep:
            continue
        t0 = time.perf_counter()
        with open(root / f'{name}_summary.json', encoding='utf-8') as fh:
            before = json.load(fh)
        problems = compare_summary(lockstep_summary(model, name), before)
        print(f'{name}: lockstep summary {"equal" if not problems else "DIFFERS"} '
              f'(lengths within {_LENGTH_TOL} m, times within {_TIME_TOL} s; '
              f'{time.perf_counter() - t0:.0f} s)', flush=True)
        for p in problems:
            print(f'    {p}')
        ok &= not problems
    print('OK: the controller and the lockstep runs behave as recorded' if ok else 'FAILED')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
