"""Latency across the processes: an obstacle appears next to the boom -> the first drive command that reacts.

Run: .venv/bin/python benchmarks/bench_obstacle_latency.py [--trials N]  (ROS_DOMAIN_ID: kept when set, else random)

Starts the drive, the proximity sensors and the controller (``boom launch --only drive,proximity,controller
--no-record``, the shipped params files; no planner: the controller holds the boom at its start) in a fresh ROS
domain. Each trial publishes on /obstacles (latched, as the obstacle publisher does) a sphere 0.35 m from
the surface of a sensor's link (at the configuration of the first /joint_states: the drive starts at the
launch file's scenario start), alternately next to arm3 and arm4 (the latency starts at ``publish``: the
MarkerArray is built before), and waits for the first
/drive/command stamped after the publication whose acceleration differs from the hold's (|qdd| > 1e-3
in some axis: the repulsion of paper eq. 4 acts); then it clears the obstacles and waits until the
commands are back at rest. Latency = reception of that command here - the publication (both this
process's clock); the command's own stamp (the controller's step time) is reported too. p50 and p99
over the trials. Goal: p99 <= 8 ms.

``--split`` also subscribes /proximity here and reports where the latency goes: publication -> the
first /proximity that shows the sphere (a sensor distance below ``SEEN``) received here, and that
reception -> the reacting command's stamp; and the largest gap between two /proximity received
here. The extra subscription is receive work of this process, which is part of the headline
figure: compare headline figures of runs without it.

``--rt N`` receives here as the drive does: this process's spinning thread at SCHED_FIFO N and its
middleware threads at N - 1 (:mod:`boom_ros.node_utils`); without it this is a normal-priority
process, whose own wake-ups are part of the "received" figure on a loaded machine.

The five largest delays are printed with their trial numbers and the controller statuses
(/boom_controller/status, latched, on change + 10 Hz) received from the publication to the reaction
(a brake at rest, e.g. STALE_INPUT, commands qdd ~ 0 and hides the repulsion).
"""
from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import time

import numpy as np
from benchutil import machine_line, report

THRESHOLD = 1e-3          # [per s^2] |qdd| above the hold's
GAP = 0.35                # [m] sphere surface to link surface
RADIUS = 0.3              # [m] sphere radius
SEEN = 1.5                # [m] a /proximity distance below this shows the sphere (nothing else is near)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--trials', type=int, default=60)
    ap.add_argument('--split', action='store_true', help='also time the /proximity that shows the sphere')
    ap.add_argument('--rt', type=int, default=0, help='SCHED_FIFO priority of this receiver (0: normal)')
    a = ap.parse_args(argv)
    print(machine_line())
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(100, 200)))   # a set one is kept (shared machines)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    import rclpy
    from boom_core.robot.kinematics import Kinematics
    from boom_core.robot.model import load_model
    from boom_core.world.obstacles import Pose, Sphere
    from boom_ros.joint_msgs import command_from_bytes, joint_state_from_bytes
    from boom_ros.node_utils import LATCHED_QOS
    from boom_ros.obstacle_msgs import obstacles_to_marker_array
    from rclpy.experimental import EventsExecutor
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from trajectory_msgs.msg import JointTrajectory
    from visualization_msgs.msg import MarkerArray

    model = load_model()
    kin = Kinematics(model)
    names = list(model.sensor_names)
    sensors = [names.index('arm3_b'), names.index('arm4_b')]
    radius = {s.name: float(model.link_radii[list(model.link_names).index(s.link)]) for s in model.sensors}
    launch = subprocess.Popen([sys.executable, '-m', 'boom_tools.cli', 'launch', '--only',
                               'drive,proximity,controller', '--no-record'],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = rclpy.create_node('bench_obstacle_latency')
    pub = node.create_publisher(MarkerArray, '/obstacles', LATCHED_QOS)
    got: list[tuple[float, float, float]] = []   # (receive time, stamp, max |qdd|)

    def on_command(data: bytes) -> None:
        s = command_from_bytes(data)
        got.append((time.time(), s.stamp, float(np.max(np.abs(s.qdd)))))

    node.create_subscription(JointTrajectory, '/drive/command', on_command, 100, raw=True)
    statuses: list[tuple[float, str]] = []       # (receive time, controller status)

    def on_status(msg: String) -> None:
        if not statuses or statuses[-1][1] != msg.data:
            statuses.append((time.time(), msg.data))
    node.create_subscription(String, '/boom_controller/status', on_status, LATCHED_QOS)
    measured: list = []          # the boom's configuration: the drive starts at the launch file's scenario start

    def on_state(data: bytes) -> None:
        if not measured:
            measured.append(joint_state_from_bytes(data).q)
    # only the first is needed: destroyed once it came, so that this process's own receive work (part of
    # the measured latency) is the /drive/command stream alone
    state_sub = node.create_subscription(JointState, '/joint_states', on_state, 10, raw=True)
    seen: list[float] = []       # receive times of /proximity readings that show the sphere (--split)
    arrivals: list[float] = []   # receive times of every /proximity (--split)
    if a.split:
        from boom_ros.proximity_msgs import proximity_from_bytes
        from sensor_msgs.msg import PointCloud2

        def on_proximity(data: bytes) -> None:
            arrivals.append(time.time())
            if float(np.min(proximity_from_bytes(data, len(names)).distance)) < SEEN:
                seen.append(time.time())
        node.create_subscription(PointCloud2, '/proximity', on_proximity, 100, raw=True)
    ex = EventsExecutor()
    ex.add_node(node)
    if a.rt > 0:
        import threading

        from boom_ros.node_utils import middleware_threads_fifo, set_fifo_priority
        refused = set_fifo_priority(a.rt)
        if refused:
            raise SystemExit(f'--rt {a.rt}: {refused}')
        print(f'receiving at SCHED_FIFO {a.rt}, {middleware_threads_fifo(a.rt - 1, {threading.get_native_id()})} '
              'middleware threads at one below')

    def spin_until(cond, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.005)
            if cond():
                return True
        return False

    def at_rest() -> bool:
        recent = [g for g in got if g[0] > time.time() - 0.3]
        return len(recent) > 50 and max(g[2] for g in recent) < THRESHOLD

    lat, lat_stamp, missed, trial, during = [], [], 0, [], []
    to_proximity, proximity_to_stamp = [], []
    try:
        if not spin_until(lambda: len(got) > 200 and at_rest() and measured, 60.0):
            raise RuntimeError('the controller does not command a resting boom')
        node.destroy_subscription(state_sub)
        kin.update(measured[0])
        points = kin.sensor_points()
        for k in range(a.trials):
            i = sensors[k % 2]
            up = np.array([0.0, 0.0, 1.0])
            centre = points[i] + up * (radius[names[i]] + GAP + RADIUS)
            sphere = Sphere(id=1, pose=Pose.from_orientation(centre, [0, 0, 0, 1]), radius=RADIUS)
            msg = obstacles_to_marker_array([sphere], node.get_clock().now().to_msg())   # built before the clock starts
            got.clear()
            seen.clear()
            t_pub = time.time()
            pub.publish(msg)
            if spin_until(lambda t=t_pub: any(g[1] >= t and g[2] > THRESHOLD for g in got), 1.0):
                first = next(g for g in got if g[1] >= t_pub and g[2] > THRESHOLD)
                lat.append(first[0] - t_pub)
                trial.append(k)
                before = [st for t, st in statuses if t <= t_pub][-1:]
                during.append(before + [st for t, st in statuses if t_pub < t <= first[0]])
                lat_stamp.append(first[1] - t_pub)
                if seen:
                    to_proximity.append(seen[0] - t_pub)
                    proximity_to_stamp.append(first[1] - seen[0])
            else:
                missed += 1
            pub.publish(obstacles_to_marker_array([], node.get_clock().now().to_msg()))
            got.clear()
            spin_until(at_rest, 20.0)
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        launch.send_signal(2)
        launch.wait(timeout=30)
    print(f'{len(lat)} trials reacted, {missed} did not within 1 s')
    r = report('obstacle published -> first reacting /drive/command received', np.array(lat))
    report('obstacle published -> stamp of that command (controller step)', np.array(lat_stamp))
    if a.split and to_proximity:
        print(f'{len(to_proximity)} trials with the sphere seen on /proximity here')
        report('obstacle published -> first /proximity showing it received here', np.array(to_proximity))
        report('that /proximity received here -> stamp of the reacting command', np.array(proximity_to_stamp))
        gaps = np.diff(arrivals)
        print(f'/proximity received here: {len(arrivals)}, largest gap {1e3 * gaps.max():.1f} ms, '
              f'{int(np.sum(gaps > 0.05))} gaps > 50 ms')
    slowest = sorted(range(len(lat)), key=lambda i: lat[i])[-5:]
    print(f'largest (trial: ms): {", ".join(f"{trial[i]}: {1e3 * lat[i]:.1f}" for i in slowest)}')
    for i in slowest:
        print(f'  trial {trial[i]}: controller status at the publication -> the reaction: {" -> ".join(during[i])}')
    print(f'goal p99 <= 8 ms: p99 {r["p99"] / 1000:.2f} ms')
    return r


if __name__ == '__main__':
    main(sys.argv[1:])
