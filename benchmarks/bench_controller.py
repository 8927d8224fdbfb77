"""One full controller step vs Pink's solve_ik; the node's 500 Hz loop period vs a bare rclpy timer.

Run: .venv/bin/python benchmarks/bench_controller.py [--no-node]

* controller step: ``Controller.step`` = input validation, kinematics update (FK, J_tcp, Jdot qd),
  the 16 sensor Jacobians (a sphere keeps several sensors inside d0), the link capsules' closest
  points of the same sphere (/proximity/links: their Jacobian rows, the protective stop's intended
  motion), eq. 3 KKT, all p terms, joint-limit box and SNS, path tolerances, integration - on a
  moving setpoint, states along a closed loop;
* baseline (same run, same 12-joint pinocchio model from build_pinocchio_model): Pink 4.4
  ``configuration.update(q)`` + ``pink.solve_ik(configuration, [FrameTask(tcp), PostureTask], dt,
  solver='daqp')``. qpsolvers 4.13 passes ``primal_start`` which daqp 0.7.2 does not accept: a shim
  drops that keyword (no other change to the call);
* bare eq. 3 (this design's floor): kinematics update, PD task, one KKT solve, integration only;
* node loop: the period between consecutive ``_tick`` calls of ``ControllerNode`` (its loop thread,
  inputs kept fresh, so every tick runs the full step and publishes) next to a bare rclpy timer at
  the same rate, both in this process with run_node's executor (EventsExecutor, spin_once 0.1 s), in
  alternating blocks (the shared machine's load drifts over seconds); also the duration of one tick.
  At 500 Hz (the shipped rate; goal tick p50 <= 300 us) and at 1 kHz with normal scheduling and with
  the loop thread at SCHED_FIFO 50 (goal: loop period p99 <= 1.1x the bare timer's).
"""
from __future__ import annotations

import gc
import sys
import time
from dataclasses import replace

import numpy as np
from benchutil import machine_line, report, time_calls
from boom_core.control.controller import Controller
from boom_core.control.task import tcp_error
from boom_core.geometry.tcp_state import TcpState
from boom_core.robot.kinematics import TCP_FRAME, Kinematics, build_pinocchio_model
from boom_core.robot.model import load_model
from boom_core.geometry.orientation import exp_so3
from boom_core.world.obstacles import ObstacleSet, Pose, Sphere
from boom_core.world.proximity import ProximityWorld, SensorDistances
from boom_core.control.redundancy import kkt_factor, weighting_diagonal

DT = 0.002


def sphere_sensors(points, centre, radius):
    diff = points - centre
    dist = np.linalg.norm(diff, axis=1)
    d = dist - radius
    return SensorDistances(d, -diff / dist[:, None] * d[:, None], np.zeros(len(d), dtype=int),
                           np.zeros(len(d), dtype=int))


def sphere_world(model, centre, radius):
    """The link capsules' closest points (/proximity/links) of the same sphere, as the proximity node
    computes them (:meth:`ProximityWorld.link_distances`)."""
    return ProximityWorld(ObstacleSet([Sphere(id=1, radius=radius, pose=Pose(np.asarray(centre, dtype=float)))]),
                          link_names=model.link_names)


def controller_inputs(model, n=512, with_links=False):
    """n (q, qd, setpoint, sensors) tuples along a closed loop tracking a moving setpoint
    (``with_links``: plus the link capsules' closest points, as the nodes run it)."""
    kin = Kinematics(model)
    ctrl = Controller(model)
    q, qd = np.array(model.q_home), np.zeros(12)
    kin.update(q)
    p0, r0 = kin.tcp_position(), kin.tcp_rotation()
    centre = kin.sensor_points()[7] + np.array([0.0, 0.0, 1.8])
    world = sphere_world(model, centre, 0.5)
    out = []
    for i in range(n):
        t = i * DT
        w = 0.5
        sp = TcpState(t, p0 + 0.3 * np.array([np.sin(w * t), 1 - np.cos(w * t), 0.0]),
                         exp_so3(np.array([0.0, 0.0, 0.1 * np.sin(w * t)])) @ r0,
                         0.3 * w * np.array([np.cos(w * t), np.sin(w * t), 0.0]),
                         0.3 * w * w * np.array([-np.sin(w * t), np.cos(w * t), 0.0]),
                         np.array([0.0, 0.0, 0.1 * w * np.cos(w * t)]),
                         np.array([0.0, 0.0, -0.1 * w * w * np.sin(w * t)]))
        kin.update(q)
        sensors = sphere_sensors(kin.sensor_points(), centre, 0.5)
        links = world.link_distances(*kin.link_capsules(), 2.0)
        out.append((q, qd, sp, sensors, links) if with_links else (q, qd, sp, sensors))
        res = ctrl.step(q, qd, sp, sensors, DT, links)
        q, qd = res.q_cmd, res.qd_cmd
    return out


def bench_step(model) -> dict:
    inputs = controller_inputs(model, with_links=True)
    ctrl = Controller(model)
    near = []
    i = [0]

    def step():
        k = i[0] = (i[0] + 1) % len(inputs)
        q, qd, sp, sensors, links = inputs[k]
        near.append(len(ctrl.step(q, qd, sp, sensors, DT, links).info.get('near_sensors', ())))

    samples = time_calls(step, 5000)
    print(f'  sensors inside d0 per step: median {np.median(near):.0f} of {len(model.sensors)}, '
          f'link capsules with a point inside the reach: median '
          f'{np.median([int(np.sum(x[4].distance - model.link_radii < 2.0)) for x in inputs]):.0f} of {len(model.link_names)}')
    return report('controller step (boom_core.control.controller)', samples)


def bench_bare_eq3(model) -> dict:
    """Lower bound of this design: only the bare eq. 3 on the same inputs - kinematics update, PD task
    from the pose error, one KKT factorisation + solve (p = 0), Euler integration; no validation,
    sensors, p terms, limits, status or diagnostics (library functions, no controller)."""
    inputs = controller_inputs(model)
    kin = Kinematics(model)
    p_diag = weighting_diagonal(model.qdd_max)
    p_inv, p0, kp, kd = 1.0 / p_diag, np.zeros(12), np.full(6, 4.0), np.full(6, 4.0)
    i = [0]

    def step():
        k = i[0] = (i[0] + 1) % len(inputs)
        q, qd, sp, _ = inputs[k]
        kin.update(q, qd)
        jac, bias = kin.tcp_jacobian_and_bias()
        err = tcp_error(sp.p, sp.R, kin.tcp_position(), kin.tcp_rotation())
        task = sp.twist_rate + kp * err + kd * (sp.twist - jac @ qd)
        qdd = kkt_factor(p_diag, jac, 0.2, 0.1, p_inv=p_inv).solve(p0, task - bias)[0]
        return q + qd * DT, qd + qdd * DT

    return report('bare eq. 3 (kinematics + PD + KKT + integrate)', time_calls(step, 5000))


def _daqp_shim():
    """qpsolvers 4.13 calls daqp.solve(..., primal_start=...), which daqp 0.7.2 rejects."""
    import daqp
    import qpsolvers.solvers.daqp_ as backend

    class _Daqp:
        solve = staticmethod(lambda *a, primal_start=None, **k: daqp.solve(*a, **k))
    backend.daqp = _Daqp()


def bench_pink(model) -> dict:
    import pink
    from pink.tasks import FrameTask, PostureTask
    _daqp_shim()
    kin = Kinematics(model)
    pm = build_pinocchio_model(model)
    rng = np.random.default_rng(0)
    qs = [kin.joint_angles(model.q_home + rng.uniform(-0.02, 0.02, 12)) for _ in range(256)]
    conf = pink.Configuration(pm, pm.createData(), qs[0])
    frame = FrameTask(TCP_FRAME, position_cost=1.0, orientation_cost=1.0)
    posture = PostureTask(cost=1e-3)
    frame.set_target_from_configuration(conf)
    posture.set_target(qs[0])
    tasks = [frame, posture]
    i = [0]

    def solve():
        k = i[0] = (i[0] + 1) % len(qs)
        conf.update(qs[k])
        pink.solve_ik(conf, tasks, DT, solver='daqp')

    return report('Pink solve_ik (FrameTask+PostureTask, daqp)', time_calls(solve, 5000))


def _timer_periods(node_factory, n: int) -> np.ndarray:
    """Periods [s] between the first n+1 calls of the node's recorded callback (its loop thread, when it
    has one, runs as run_node runs it: started once the node is in the executor)."""
    from rclpy.experimental import EventsExecutor
    node, stamps = node_factory()
    ex = EventsExecutor()
    ex.add_node(node)
    for loop in getattr(node, 'loops', ()):
        loop.start()
    try:
        while len(stamps) < n + 1:
            ex.spin_once(timeout_sec=0.1)
    finally:
        for loop in getattr(node, 'loops', ()):
            loop.stop()
        ex.remove_node(node)
        node.destroy_node()
        ex.shutdown()
    return np.diff(np.array(stamps[:n + 1]))


def bench_node(model, rate: float = 500.0, n: int = 2500, blocks: int = 5, rt_priority: int = 0) -> tuple:
    """Bare rclpy timer and controller node at ``rate`` alternately, ``blocks`` blocks of n / blocks
    periods each (pooled), so that both see the same background load of the shared machine; the
    node's loop thread at SCHED_FIFO ``rt_priority`` (0: normal scheduling). Returns (bare, node, tick)."""
    import rclpy
    from boom_controller_node.controller_node import ControllerNode
    from boom_ros.proximity_msgs import proximity_from_msg, proximity_to_msg
    from rclpy.node import Node

    rclpy.init(args=['bench', '--ros-args', '-p', f'rate:={rate}', '-p', f'rt_priority:={rt_priority}'])
    sys.setswitchinterval(0.0005)        # as run_node does for a node with a loop thread
    kin = Kinematics(model)
    kin.update(model.q_home)
    centre = kin.sensor_points()[7] + [0, 0, 1.8]
    reading = proximity_from_msg(proximity_to_msg(
        0.0, kin.sensor_points(), sphere_sensors(kin.sensor_points(), centre, 0.5)))
    links = sphere_world(model, centre, 0.5).link_distances(*kin.link_capsules(), 2.0)
    link_reading = proximity_from_msg(proximity_to_msg(0.0, links.points, links))
    link_data = replace(link_reading.sensor_distances(), points=link_reading.points)

    class RecordedNode(ControllerNode):
        """Records each tick and keeps the inputs fresh, so every tick runs the full step."""

        def __init__(self):
            self.stamps = []
            super().__init__()

        def _tick(self):
            t0 = time.perf_counter()
            self.stamps.append(t0)
            now = self._now()
            self.joint = (now, model.q_home, np.zeros(12))
            self.prox = (now, reading)
            self.links = (now, link_data)
            super()._tick()
            tick_s.append(time.perf_counter() - t0)

    def controller_node():
        node = RecordedNode()
        gc.freeze()                     # as the node's main() does
        return node, node.stamps

    def bare_node():
        node = Node('bare_timer')
        stamps = []
        node.create_timer(1.0 / rate, lambda: stamps.append(time.perf_counter()))
        return node, stamps

    tick_s, bare_s, ctl_s = [], [], []
    try:
        for _ in range(blocks):
            bare_s.append(_timer_periods(bare_node, n // blocks))
            ctl_s.append(_timer_periods(controller_node, n // blocks))
    finally:
        rclpy.try_shutdown()
    rt = f', SCHED_FIFO {rt_priority}' if rt_priority else ''
    tick = report(f'controller node at {rate:.0f} Hz{rt}: one _tick (inputs, step, publish)', np.array(tick_s))
    bare = report(f'bare rclpy timer at {rate:.0f} Hz: period', np.concatenate(bare_s))
    ctl = report(f'controller node loop at {rate:.0f} Hz{rt}: period', np.concatenate(ctl_s))
    print(f'ratio node loop period / bare timer at {rate:.0f} Hz{rt}: p50 {ctl["p50"] / bare["p50"]:.3f}  '
          f'p99 {ctl["p99"] / bare["p99"]:.3f}   (goal p99 <= 1.1 at 1 kHz)')
    return bare, ctl, tick


def main(argv=()) -> dict:
    model = load_model()
    print(machine_line())
    step = bench_step(model)
    floor = bench_bare_eq3(model)
    pink = bench_pink(model)
    print(f'ratio controller step / Pink solve_ik: p50 {step["p50"] / pink["p50"]:.2f}  '
          f'p99 {step["p99"] / pink["p99"]:.2f}   (goal <= 0.8)')
    print(f'ratio bare eq. 3 / Pink solve_ik: p50 {floor["p50"] / pink["p50"]:.2f}')
    out = {'step': step, 'bare_eq3': floor, 'pink': pink}
    if '--no-node' not in argv:
        bare, ctl, tick = bench_node(model, 500.0)
        print(f'controller tick p50 at 500 Hz: {tick["p50"]:.0f} us   (goal <= 300 us)')
        out.update(bare=bare, node=ctl, tick=tick)
        for prio in (0, 50):
            bare, ctl, tick = bench_node(model, 1000.0, n=5000, rt_priority=prio)
            out[f'1kHz_rt{prio}'] = {'bare': bare, 'node': ctl, 'tick': tick}
    return out


if __name__ == '__main__':
    main(sys.argv[1:])
