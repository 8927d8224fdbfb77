"""Time law (boom_core.planning.timing) next to TOPP-RA on the same problem, measured in the same run.

Path: interpolating spline through 50 nodes of a helix-like curve scaled to 10 m, with a geodesic
rotation of 2 rad. Both solve the SAME problem: per-axis box limits on linear velocity and
acceleration (TOPP-RA JointVelocityConstraint / JointAccelerationConstraint on the 3-d position),
plus the orientation angle beta(mu) = dbeta mu as a 4th coordinate with the angular limits.
Figures: compute time (build an evaluable law / TOPP-RA compute_trajectory) median and p99, and
duration ratio against TOPP-RA with 1001 grid points. Goals: compute <= 0.5x TOPP-RA(101),
duration <= 1.01x TOPP-RA(1001).

Run: .venv/bin/python benchmarks/bench_timing.py
"""
from __future__ import annotations

import logging

import numpy as np
from benchutil import machine_line, report, time_calls
from boom_core.planning.spline import BezierSpline
from boom_core.planning.timing import LimitMode, TcpLimits, plan_time_law


def toppra_duration_and_solver(spline: BezierSpline, angle: float, limits: TcpLimits, n_grid: int):
    """(duration [s], solve()) of TOPP-RA with per-axis box limits on [r(mu), dbeta mu]."""
    import toppra
    import toppra.algorithm as algo
    from toppra import constraint
    from toppra.interpolator import AbstractGeometricPath

    logging.getLogger('toppra').setLevel(logging.ERROR)

    class _Path(AbstractGeometricPath):
        def __call__(self, s, order=0):
            s = np.asarray(s, dtype=float)
            beta = {0: angle * s, 1: np.full_like(s, angle)}.get(order, np.zeros_like(s))
            return np.concatenate([spline.evaluate(s, order), beta[..., None]], axis=-1)

        @property
        def dof(self):
            return 4

        @property
        def path_interval(self):
            return np.array([0.0, 1.0])

    vlim = np.array([[-limits.vel, limits.vel]] * 3 + [[-limits.ang_vel, limits.ang_vel]])
    alim = np.array([[-limits.acc, limits.acc]] * 3 + [[-limits.ang_acc, limits.ang_acc]])
    path = _Path()
    toppra.setup_logging('ERROR')

    def solve():
        inst = algo.TOPPRA([constraint.JointVelocityConstraint(vlim), constraint.JointAccelerationConstraint(alim)],
                           path, gridpoints=np.linspace(0.0, 1.0, n_grid), parametrizer='ParametrizeConstAccel')
        return inst.compute_trajectory(0.0, 0.0)

    return float(solve().duration), solve


def benchmark_path(m: int = 50, length: float = 10.0) -> BezierSpline:
    """Interpolating spline through m nodes of a rising spiral, scaled to ``length`` [m]."""
    th = np.linspace(0.0, 1.5 * np.pi, m)
    nodes = np.stack([2.0 * np.cos(th), 2.0 * np.sin(th) + 0.3 * np.sin(3 * th), 0.3 * th], axis=1)
    scale = length / float(BezierSpline.from_nodes(nodes).arc_length(1.0))
    return BezierSpline.from_nodes(nodes * scale)


def main() -> dict:
    spline = benchmark_path()
    angle = 2.0
    limits = TcpLimits(vel=1.0, acc=2.0, ang_vel=0.5, ang_acc=1.0, velocity_mode=LimitMode.BOX)
    print(machine_line())
    print(f'path: {spline.n_segments + 1} nodes, {float(spline.arc_length(1.0)):.2f} m, rotation {angle} rad; '
          f'box limits v {limits.vel} m/s, a {limits.acc} m/s^2, w {limits.ang_vel} rad/s, '
          f'wdot {limits.ang_acc} rad/s^2')
    d_ref, _ = toppra_duration_and_solver(spline, angle, limits, 1001)
    d_101, solve_101 = toppra_duration_and_solver(spline, angle, limits, 101)
    ref = report('TOPP-RA(101) compute_trajectory', time_calls(solve_101, 200, 10))
    out = {'toppra101': ref}
    for n_sub in (2, 4):
        law = plan_time_law(spline, limits, angle, intervals_per_segment=n_sub)
        st = report(f'plan_time_law, {n_sub} intervals/segment ({law.u.size} intervals)',
                    time_calls(lambda n=n_sub: plan_time_law(spline, limits, angle, intervals_per_segment=n),
                               500, 20))
        print(f'   compute ratio vs TOPP-RA(101): p50 {st["p50"] / ref["p50"]:.3f}  (goal <= 0.5)')
        print(f'   duration {law.duration:.4f} s; TOPP-RA(1001) {d_ref:.4f} s, TOPP-RA(101) {d_101:.4f} s; '
              f'ratio vs TOPP-RA(1001) {law.duration / d_ref:.5f}  (goal <= 1.01)')
        out[f'law{n_sub}'] = dict(st, duration_ratio=law.duration / d_ref)
    return out


if __name__ == '__main__':
    main()
