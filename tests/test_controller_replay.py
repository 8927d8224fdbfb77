"""The controller gives the recorded outputs on recorded inputs: the first 400 steps (start-up hold,
then tracking) of the paper scenario's lockstep run, recorded on main before the control law was
split into units (tests/data/paper_controller_prefix.npz, an excerpt of the recording that
tools/check_controller_replay.py replays in full). The recording's TCP PD gains were kp 4, kd 4 (the
defaults then, without rest gains; now 16 / 8, blended to 4 / 4 at rest): the replay sets them, every
other parameter is today's."""
import pathlib

import numpy as np
from boom_core.control import Controller, ControllerParams
from boom_core.config.schema import node_values
from boom_core.geometry.tcp_state import TcpState
from boom_core.world.proximity import SensorDistances

DATA = pathlib.Path(__file__).resolve().parent / 'data' / 'paper_controller_prefix.npz'
ROOT = pathlib.Path(__file__).resolve().parents[1]
RECORDED_GAINS = {'kp': [4.0] * 6, 'kd': [4.0] * 6, 'rest_gain_fraction': 1.0}


def test_the_recorded_steps_give_the_recorded_commands(model):
    rec = np.load(DATA)
    values = node_values('boom_controller', ROOT / 'config' / 'boom_controller.yaml')
    recorded = {k: values[k] for k in ControllerParams.names()} | RECORDED_GAINS
    ctrl = Controller(model, ControllerParams.from_dict(recorded))
    n = len(rec['t'])
    worst = 0.0
    for k in range(n):
        sp = rec['setpoint'][k]
        setpoint = TcpState(float(rec['t'][k]), sp[0:3], sp[3:12].reshape(3, 3), sp[12:15], sp[15:18], sp[18:21],
                            sp[21:24]) if rec['has_setpoint'][k] else None
        sensors = SensorDistances(rec['distance'][k], rec['vector'][k], rec['obstacle_id'][k], rec['flags'][k])
        out = ctrl.step(rec['q'][k], rec['qd'][k], setpoint, sensors, float(rec['dt'][k]))
        assert out.status.name == rec['status'][k], k
        for got, want in ((out.q_cmd, rec['q_cmd'][k]), (out.qd_cmd, rec['qd_cmd'][k]), (out.qdd_cmd, rec['qdd_cmd'][k])):
            worst = max(worst, float(np.abs(got - want).max()))
        worst = max(worst, abs(out.task_scale - rec['task_scale'][k]), abs(out.min_distance - rec['min_distance'][k]))
    assert set(rec['status']) == {'HOLD', 'OK'} and n == 400
    assert worst <= 1e-9, worst
