"""The drives' position-integral gain against the stability bound of the linear drive model (docs/drives.md).

Run: .venv/bin/python benchmarks/drive_gains.py
Per actuator at home: the hydraulic natural frequency w_h = sqrt(k_h / m) for 0, 500 and 600 kg at the
tool (m the diagonal of M_q), the force-loop bandwidth A = k_h k_f (k_f of the rated payload), the
largest stable integral gain of the characteristic polynomial

    tau s^5 + s^4 + (A + tau w_h^2) s^3 + w_h^2 s^2 + w_h^2 k_p s + w_h^2 k_i = 0

(one actuator on its reflected inertia: m q'' = F, F' = k_h (v - q'), spool tau v' = w - v,
w = k_p e + k_i int e - k_f F), the k_i of config/drives.yaml and its margin, and the integral gain
k_p / T_L that the drives' low-passed load estimate (T_L = LOAD_ESTIMATE_TIME) amounts to when it is
the force reference. The rule of docs/drives.md: k_i = 0.3 min(k_p^2 / 4, k_i max / 4).
"""
import sys

import numpy as np

import benchutil  # noqa: F401  (puts src/* on the path)
from boom_core.plant.dynamic import LOAD_ESTIMATE_TIME, DynamicPlant
from boom_core.plant.hydraulics import hydraulic_stiffness, load_hydraulic_params
from boom_core.robot.dynamics import RigidBodyDynamics
from boom_core.robot.model import Payload, load_model


def stable(tau, a, b, kp, ki) -> bool:
    return bool(np.all(np.roots([tau, 1.0, a + tau * b, b, b * kp, b * ki]).real < 0.0))


def ki_bound(tau, a, b, kp) -> float:
    """Largest k_i >= 0 with every root in the left half plane (bisection; 0 if k_p alone is unstable)."""
    if not stable(tau, a, b, kp, 1e-9):
        return 0.0
    lo, hi = 0.0, 1.0
    while stable(tau, a, b, kp, hi):
        lo, hi = hi, 2.0 * hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(tau, a, b, kp, mid) else (lo, mid)
    return lo


def main(argv):
    model = load_model()
    p = load_hydraulic_params(model=model)
    kf = DynamicPlant(model, p, model.q_home).kf
    kh = hydraulic_stiffness(p, model.q_home)
    dyn = RigidBodyDynamics(model, Payload(0.0, model.tcp_offset))
    rows = {}
    for mass in (0.0, 500.0, 600.0):
        dyn.set_payload(Payload(mass, model.tcp_offset))
        rows[mass] = kh / np.diag(dyn.mass_matrix(model.q_home))
    print(f'{"":6s} {"w_h 0":>7s} {"w_h 500":>7s} {"w_h 600":>7s} {"A":>7s} {"kp":>5s} {"ki max":>7s} '
          f'{"ki":>6s} {"margin":>6s} {"rule":>6s} {"kp/T_L":>6s} {"LPF ok":>6s}')
    for i, name in enumerate(p.names):
        a = kh[i] * kf[i]
        tau, kp = p.spool_tau[i], p.kp[i]
        bound = min(ki_bound(tau, a, rows[m][i], kp) for m in rows)
        lpf = kp / LOAD_ESTIMATE_TIME
        rule = 0.075 * min(kp * kp, bound)
        print(f'{name:6s} {np.sqrt(rows[0.0][i]):7.1f} {np.sqrt(rows[500.0][i]):7.1f} {np.sqrt(rows[600.0][i]):7.1f} '
              f'{a:7.1f} {kp:5.1f} {bound:7.2f} {p.ki[i]:6.2f} {bound / max(p.ki[i], 1e-12):6.1f} {rule:6.2f} {lpf:6.1f} '
              f'{str(lpf < bound):>6s}')


if __name__ == '__main__':
    main(sys.argv[1:])
