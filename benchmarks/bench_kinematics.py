"""One kinematics update: FK + J_tcp + every sensor-point Jacobian + both Jdot*qd.

Run: .venv/bin/python benchmarks/bench_kinematics.py
"""
import numpy as np
from benchutil import machine_line, report, time_calls

from boom_core.robot.kinematics import Kinematics
from boom_core.robot.model import load_model


def main() -> dict:
    model = load_model()
    kin = Kinematics(model)
    rng = np.random.default_rng(0)
    qs = rng.uniform(model.q_min + 0.01, model.q_max - 0.01, size=(256, 12))
    qds = rng.uniform(-model.qd_max, model.qd_max, size=(256, 12))
    offset = np.array([1.0, 0.0, 0.0])
    i = [0]

    def step():
        k = i[0] = (i[0] + 1) % 256
        kin.update(qs[k], qds[k])
        kin.tcp_position()
        kin.tcp_rotation()
        kin.jacobian_tcp()
        kin.sensor_jacobians()
        kin.bias_tcp()
        kin.point_bias('arm3', offset)

    def fk_only():
        k = i[0] = (i[0] + 1) % 256
        kin.update(qs[k], qds[k])

    print(machine_line())
    print(f'{len(model.sensors)} sensors')
    full = report('kinematics update (FK+J_tcp+sensor J+biases)', time_calls(step, 5000))
    fk = report('  of which update() (pinocchio FK+J+bias)', time_calls(fk_only, 5000))
    return {'full': full, 'update': fk}


if __name__ == '__main__':
    main()
