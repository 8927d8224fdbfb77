"""Trajectory sampling: what the controller pays every tick to read its setpoint.

``TcpTrajectory.state_at`` (quintic interval, exp map, right Jacobian and its rate: the geodesic
orientation's body rates) on a planned trajectory (spline through 8 nodes, time law, a 1.6 rad
geodesic, samples every 0.05 s), at 2000 times spread over its duration; next to it, in the same
run, the three SO(3) functions on one (3,) vector (their Python-float path) and on a (1, 3) stack
(the numpy path every call took before): the ratio is the figure that the load affects alike.

Run: .venv/bin/python benchmarks/bench_trajectory.py
"""
from __future__ import annotations

import itertools

import numpy as np
from benchutil import machine_line, report, time_calls
from boom_core.geometry.orientation import Geodesic, exp_so3, right_jacobian, right_jacobian_dot
from boom_core.planning.spline import BezierSpline
from boom_core.planning.tcp_trajectory import TcpTrajectory
from boom_core.planning.timing import TcpLimits, plan_time_law
from scipy.spatial.transform import Rotation


def planned_trajectory() -> TcpTrajectory:
    """A helix-like 3-d path with a 1.6 rad orientation change, timed and sampled at 0.05 s."""
    th = np.linspace(0.0, 1.5, 8)
    spline = BezierSpline.from_nodes(np.stack([2 * np.cos(th), 2 * np.sin(th), 0.4 * th], 1))
    geo = Geodesic.between(Rotation.from_rotvec([0.1, 0.2, 0.3]).as_matrix(),
                           Rotation.from_rotvec([1.5, -0.4, 0.8]).as_matrix())
    law = plan_time_law(spline, TcpLimits(0.8, 1.0, 0.6, 0.8), geo.angle, t0=2.0)
    return TcpTrajectory.from_plan(spline, law, geo, 0.05)


def main() -> None:
    print(machine_line())
    traj = planned_trajectory()
    times = itertools.cycle((traj.t0 + np.linspace(0.01, traj.duration - 0.01, 2000)).tolist())
    print(f'  trajectory: {traj.n} samples, {traj.duration:.2f} s')
    report('TcpTrajectory.state_at', time_calls(lambda: traj.state_at(next(times)), repeats=4000))
    rng = np.random.default_rng(3)
    phi, rate = rng.normal(size=3) * 0.3, rng.normal(size=3)
    stack, rates = phi[None], rate[None]
    for name, one, stacked in (
            ('exp_so3', lambda: exp_so3(phi), lambda: exp_so3(stack)),
            ('right_jacobian', lambda: right_jacobian(phi), lambda: right_jacobian(stack)),
            ('right_jacobian_dot', lambda: right_jacobian_dot(phi, rate), lambda: right_jacobian_dot(stack, rates))):
        a = report(f'{name}, one (3,) vector', time_calls(one))
        b = report(f'{name}, a (1, 3) stack', time_calls(stacked))
        print(f'  ratio one / stack p50: {a["p50"] / b["p50"]:.3f}')


if __name__ == '__main__':
    main()
