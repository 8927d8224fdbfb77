"""``boom demo``: the main job - the whole node graph on a scenario, recorded and reported.

1. ``boom launch --scenario NAME --duration D -o bags/NAME_<time>.mcap`` starts every
   node as its own process and records every topic to MCAP; once the task is finished (the planner
   DONE or BLOCKED and the controller at rest at the end of its trajectory for a few seconds, or the
   planner UNREACHABLE and the controller holding for as long; and the scenario's obstacle timeline
   played out) the graph is stopped, D (twice the scenario's duration) only bounds a run that never
   finishes;
2. a monitor node in this process prints live progress once a second: time,
   planner phase, controller status, whole-boom clearance, TCP distance to the goal. It reuses what
   the nodes publish at low rates (the statuses, /obstacles, the measured joint positions ``q`` in the
   controller's 1 Hz /diagnostics) instead of decoding /joint_states at 250 Hz;
3. when the launch ends, ``boom report`` analyses the recording: the summary
   (goal reached, min boom clearance, tracking RMS/max, orientation error,
   duration against the time-optimal duration) and the PNG of Fig. 6-8.

``--sim`` also runs the deterministic lockstep simulation of the same scenario
first (no ROS; same functions as the nodes) and reports it the same way.
``--describe`` only prints the robot model and the TCP pose at home.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import sys
import threading
import time

import numpy as np
from boom_core.robot.kinematics import Kinematics
from boom_core.config.paths import default_config_dir
from boom_core.robot.model import JOINT_NAMES, load_model
from scipy.spatial.transform import Rotation


def describe_model(path: str | None = None) -> str:
    """A human-readable summary of the model and its home TCP pose."""
    model = load_model(path)
    kin = Kinematics(model)
    kin.update(model.q_home)
    lines = [f'model {model.name} ({model.source})',
             f'{"coordinate":<8s} {"min":>8s} {"max":>8s} {"vel":>6s} {"acc":>6s} {"home":>8s}']
    for i, name in enumerate(JOINT_NAMES):
        lines.append(f'{name:<8s} {model.q_min[i]:8.3f} {model.q_max[i]:8.3f} {model.qd_max[i]:6.2f} '
                     f'{model.qdd_max[i]:6.2f} {model.q_home[i]:8.3f}')
    lines.append(f'links: {", ".join(model.link_names)}')
    lines.append(f'sensors: {len(model.sensors)} ({", ".join(model.sensor_names)})')
    p = kin.tcp_position()
    rpy = Rotation.from_matrix(kin.tcp_rotation()).as_euler('xyz', degrees=True)
    lines.append(f'TCP at home: position [m] {np.array2string(p, precision=3)}, '
                 f'roll/pitch/yaw [deg] {np.array2string(rpy, precision=2)}')
    sv = np.linalg.svd(kin.jacobian_tcp(), compute_uv=False)
    lines.append(f'J_tcp singular values at home: {np.array2string(sv, precision=3)}')
    return '\n'.join(lines)


class Monitor:
    """An rclpy node in a private context that prints live progress (module doc, step 2)."""

    def __init__(self, model, scenario, goal_p):
        import rclpy
        from boom_core.world.obstacles import ObstacleSet
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from boom_ros.node_utils import LATCHED_QOS
        from diagnostic_msgs.msg import DiagnosticArray
        from std_msgs.msg import String
        from visualization_msgs.msg import MarkerArray
        self.model, self.scenario, self.goal_p = model, scenario, goal_p
        self.kin = Kinematics(model)
        self.ctx = Context()
        rclpy.init(context=self.ctx, args=[])
        self.node = rclpy.create_node('boom_demo_monitor', context=self.ctx)
        self.q = None
        self.world = ObstacleSet()
        self.status = {'controller': '-', 'planner': '-'}
        self._controller_since = time.monotonic()   # when the controller status took its current value
        from boom_core.world.scenario import change_times, obstacles_at
        #: the obstacles once the scenario's timeline has played out, and since when they are seen
        self.final_world = obstacles_at(scenario, max(change_times(scenario), default=0.0) + 1.0)
        self._final_since: float | None = None
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 10)
        self.node.create_subscription(String, '/boom_controller/status', self._on_controller_status, 10)
        self.node.create_subscription(String, '/planner/status',
                                      lambda m: self.status.__setitem__('planner', m.data), LATCHED_QOS)
        self.node.create_subscription(MarkerArray, '/obstacles', self._on_obstacles, LATCHED_QOS)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while not self.stop.is_set() and self.ctx.ok():
            self.executor.spin_once(timeout_sec=0.1)

    def _on_controller_status(self, msg):
        if msg.data != self.status['controller']:
            self.status['controller'] = msg.data
            self._controller_since = time.monotonic()

    def task_finished(self, settle: float) -> bool:
        """The task is over: the planner reports DONE (it does once the controller has finished the
        trajectory at the goal) or BLOCKED, and the controller has reported TRAJECTORY_DONE (at rest at
        the end of the goal or stop trajectory) without interruption for ``settle`` s; or the planner
        reports UNREACHABLE (nothing is planned) and the controller has held the start pose (HOLD) for
        ``settle`` s."""
        planner, controller = self.status['planner'], self.status['controller']
        done = (planner.startswith(('DONE', 'BLOCKED')) and controller == 'TRAJECTORY_DONE') or \
            (planner.startswith('UNREACHABLE') and controller == 'HOLD')
        return done and time.monotonic() - self._controller_since >= settle

    def _on_diagnostics(self, msg):
        """The measured joint positions of the controller's diagnostics (``q``: 12 numbers, eq. 1 order)."""
        for status in msg.status:
            if status.name != '/boom_controller':
                continue
            for kv in status.values:
                if kv.key == 'q':
                    try:
                        q = np.array([float(v) for v in kv.value.split()])
                    except ValueError:
                        return
                    if q.shape == (12,) and np.all(np.isfinite(q)):
                        self.q = q

    def _on_obstacles(self, msg):
        from boom_ros.obstacle_msgs import apply_marker_array
        self.world, _ = apply_marker_array(self.world, msg)
        final = self.final_world
        if self._final_since is None and set(self.world.ids) == set(final.ids) and all(
                np.allclose(self.world.get(i).pose.position, final.get(i).pose.position, atol=1e-6)
                for i in final.ids):
            self._final_since = time.monotonic()

    def timeline_over(self, settle: float) -> bool:
        """The obstacles have been those at the end of the scenario's timeline for ``settle`` s (the
        publisher starts its timeline only once its subscribers are there: wall time since the launch
        does not tell)."""
        return self._final_since is not None and time.monotonic() - self._final_since >= settle

    def line(self, t: float) -> str:
        from boom_core.world.distances import capsule_clearance
        if self.q is None:
            return f't={t:6.1f} s  waiting for /joint_states ...'
        self.kin.update(self.q)
        seg, radii = self.kin.link_capsules()
        clr = capsule_clearance(seg, radii, self.world).minimum if len(self.world) else float('inf')
        d_goal = float(np.linalg.norm(self.kin.tcp_position() - self.goal_p))
        return (f't={t:6.1f} s  planner {self.status["planner"]:<10s} controller {self.status["controller"]:<26s} '
                f'min clearance {clr:6.3f} m  TCP to goal {d_goal:7.3f} m')

    def close(self):
        import rclpy
        self.stop.set()
        self.thread.join(timeout=2.0)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


#: s the controller must stay done before the demo stops the graph (the TCP settles at the goal)
SETTLE = 3.0


def run_graph(scenario_name: str, duration: float, bag: pathlib.Path) -> tuple[int, str]:
    """Launch the graph with live progress until the task is finished (:meth:`Monitor.task_finished`)
    and the scenario's obstacle timeline has played out (:meth:`Monitor.timeline_over`: a hold task
    is finished at once, but the obstacles it dodges come later), then stop it as Ctrl-C would (SIGINT to the launcher);
    ``duration`` [s] bounds the run (a loaded machine makes it longer than the motion: brakes on
    stale inputs stop the trajectory clock). Returns the launch exit code and the planner's last
    status."""
    from boom_core.world.scenario import load_scenario
    from boom_core.simulation.lockstep import goal_pose
    model = load_model()
    scenario = load_scenario(scenario_name, model)
    goal_p, _ = goal_pose(model, scenario)
    cmd = [sys.executable, '-m', 'boom_tools.cli', 'launch', '--scenario', scenario_name,
           '--duration', f'{duration}', '-o', str(bag)]
    print('$ ' + ' '.join(cmd[2:]), flush=True)
    proc = subprocess.Popen(cmd)
    monitor = Monitor(model, scenario, goal_p)
    t0 = time.monotonic()
    try:
        while proc.poll() is None:
            time.sleep(1.0)
            print(monitor.line(time.monotonic() - t0), flush=True)
            if monitor.task_finished(SETTLE) and monitor.timeline_over(SETTLE):
                print(f'task finished ({monitor.status["planner"]}); stopping the graph', flush=True)
                proc.send_signal(2)
                proc.wait(timeout=60)
    except KeyboardInterrupt:
        proc.send_signal(2)
        proc.wait(timeout=30)
    finally:
        planner_status = monitor.status['planner']
        monitor.close()
    return proc.returncode, planner_status


def run_sim(scenario_name: str, out_dir: pathlib.Path) -> dict:
    """Lockstep simulation of the scenario with the nodes' parameters; report it."""
    from boom_core.simulation.metrics import summarize
    from boom_core.world.scenario import load_scenario
    from boom_core.simulation.lockstep import default_sim_setup, goal_pose, run_scenario

    from boom_tools.report import draw_report, format_summary
    model = load_model()
    scenario = load_scenario(scenario_name, model)
    setup = default_sim_setup(model)
    result = run_scenario(model, scenario, **setup,
                          progress=lambda t, s: print(f'[sim] t={t:5.1f} s  {s}', flush=True)
                          if int(t) % 10 == 0 else None)
    gp, gr = goal_pose(model, scenario)
    summary = summarize(model, result.log, gp, gr, scenario.safety_margin, allowed_contacts=scenario.allowed_contacts)
    print(format_summary(summary))
    print(f'[sim] {result.simulated_s:.1f} s simulated in {result.wall_time_s:.1f} s wall '
          f'({result.simulated_s / result.wall_time_s:.1f}x real time)')
    png = draw_report(model, result.log, scenario, summary, out_dir / f'{scenario_name}_sim.png',
                      title=f'lockstep simulation, scenario {scenario_name}')
    print(f'[sim] report: {png}')
    return summary.as_dict()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='boom demo', description=__doc__.splitlines()[0])
    parser.add_argument('--scenario', default='paper', help='scenario name (config/scenarios) [paper]')
    parser.add_argument('--duration', type=float, default=None,
                        help='longest run time [s]; the graph stops earlier once the task is finished '
                             '(default: twice the scenario duration)')
    parser.add_argument('--output-dir', default='bags', help='where the MCAP, PNG and JSON go [bags]')
    parser.add_argument('--sim', action='store_true', help='also run the lockstep simulation first')
    parser.add_argument('--describe', action='store_true', help='only print the model and the home TCP pose')
    args = parser.parse_args(argv)
    if args.describe:
        print(describe_model())
        return 0
    from boom_core.world.scenario import load_scenario

    from boom_tools import report
    model = load_model()
    scenario = load_scenario(args.scenario, model)
    out_dir = pathlib.Path(args.output_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    print(describe_model())
    print(f'\nscenario {scenario.name}: {scenario.description}\nconfig: {default_config_dir()}\n', flush=True)
    if args.sim:
        run_sim(scenario.name, out_dir)
    stamp = time.strftime('%Y%m%d_%H%M%S')
    bag = out_dir / f'{scenario.name}_{stamp}.mcap'
    rc, planner_status = run_graph(scenario.name, args.duration or 2.0 * scenario.duration, bag)
    print(f'launch exit code {rc}; planner status {planner_status!r}; recording {bag}', flush=True)
    if not bag.exists():
        print('no recording was written', file=sys.stderr)
        return 1
    code = report.main([str(bag), '--scenario', scenario.name, '-o', str(bag.with_suffix('.png')),
                        '--json', str(bag.with_suffix('.json'))])
    summary = json.loads(bag.with_suffix('.json').read_text()) if code == 0 else {}
    ok = rc == 0 and code == 0 and summary.get('collision_samples', 1) == 0 and \
        summary.get('goal_reached', False) == scenario.reach_goal and \
        (scenario.planner_status is None or planner_status.startswith(f'{scenario.planner_status}:'))
    print('DEMO ' + ('PASSED' if ok else 'FAILED: see the summary above'), flush=True)
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
